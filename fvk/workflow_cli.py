"""``fvk merge``, ``fvk fit``, ``fvk plot``: the sweep's steps, called by the Snakemake rules."""

from __future__ import annotations

import os
import sys


def _fail(cmd, msg):
    print(f"fvk {cmd}: error: {msg}", file=sys.stderr, flush=True)
    return 2


def _exists(cmd, paths):
    for p in paths:
        if not os.path.exists(p):
            return _fail(cmd, f"no such file: {p}")
    return None


def cmd_merge(args):
    from .io import write_dataset
    from .sweep import merge_runs

    bad = _exists("merge", args.runs)
    if bad:
        return bad
    try:
        ds, enc = merge_runs(args.runs)
    except ValueError as e:
        return _fail("merge", str(e))
    write_dataset(ds, args.out, enc)
    return 0


def cmd_fit(args):
    import xarray as xr

    from .io import write_dataset
    from .sweep import fit_sweep

    bad = _exists("fit", [args.merged] + args.theory)
    if bad:
        return bad
    theory = {}
    for p in args.theory:
        with xr.open_dataset(p) as th:
            theory[float(th.attrs["g"])] = th.load()
    with xr.open_dataset(args.merged) as m:
        try:
            ds, enc = fit_sweep(m.load(), theory)
        except ValueError as e:
            return _fail("fit", str(e))
    write_dataset(ds, args.out, enc)
    return 0


def cmd_plot(args):
    import xarray as xr

    from .io import write_text
    from .plots import make_figures, summary

    bad = _exists("plot", [args.merged, args.fits])
    if bad:
        return bad
    with xr.open_dataset(args.merged) as m, xr.open_dataset(args.fits) as f:
        make_figures(m.load(), f.load(), args.outdir)
        text = summary(f)
    print(text)
    if args.summary:
        write_text(args.summary, text + "\n")
    return 0


def add_commands(sub):
    p = sub.add_parser("merge", help="merge per-run files into S(g, seed, n, t)")
    p.add_argument("runs", nargs="+", metavar="RUN.nc")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_merge)
    p = sub.add_parser("fit", help="decay-rate fits of a merged sweep against SCE theory")
    p.add_argument("--merged", required=True)
    p.add_argument("--theory", nargs="+", required=True, metavar="THEORY.nc")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_fit)
    p = sub.add_parser("plot", help="the paper's figures from merged and fitted data")
    p.add_argument("--merged", required=True)
    p.add_argument("--fits", required=True)
    p.add_argument("--outdir", required=True)
    p.add_argument("--summary", help="also write the printed summary to this file")
    p.set_defaults(func=cmd_plot)
