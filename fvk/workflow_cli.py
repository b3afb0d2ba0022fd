"""``fvk merge``, ``fvk fit``, ``fvk plot``: the sweep's steps, called by the Snakemake rules."""

from __future__ import annotations

import math
import os
import sys


def _fail(cmd, msg, code=2):
    print(f"fvk {cmd}: error: {msg}", file=sys.stderr, flush=True)
    return code


def _guard(cmd, body):
    """Run ``body()``; bad paths, unreadable or mismatched inputs and a full disk end in one line."""
    from .io import NoSpace, PathError

    try:
        return body()
    except PathError as e:
        return _fail(cmd, str(e))
    except NoSpace as e:
        return _fail(cmd, f"{e.strerror} (ENOSPC)", 5)
    except ValueError as e:
        return _fail(cmd, str(e))


def _outputs(cmd_inputs: dict, outputs: dict):
    """Check the outputs can be written and no path names the same file as another."""
    from .io import check_distinct, check_target

    for opt, p in outputs.items():
        if p is not None:
            check_target(p, opt)
    check_distinct({**outputs, **cmd_inputs})


def cmd_merge(args):
    from .io import write_dataset
    from .sweep import merge_runs

    def body():
        _outputs({f"RUN.nc ({p})": p for p in args.runs}, {"--out": args.out})
        ds, enc = merge_runs(args.runs)
        write_dataset(ds, args.out, enc)
        return 0
    return _guard("merge", body)


def check_theory_matches(merged, theory: dict, paths: dict) -> None:
    """Each theory file must be for the sweep's lattice: same K, cutoff and effective n_max."""
    K = int(merged.attrs["K"])
    cutoff = str(merged.attrs.get("cutoff", "square"))
    n_max = float(merged.attrs.get("n_max_lattice", K * math.sqrt(2)))
    for g, th in theory.items():
        a = th.attrs
        got = (int(a.get("K", -1)), str(a.get("cutoff")), float(a.get("n_max", math.nan)))
        if got[0] != K or got[1] != cutoff or not math.isclose(got[2], n_max, rel_tol=1e-9):
            raise ValueError(f"--theory: {paths[g]} is for K = {got[0]}, cutoff {got[1]}, n_max = {got[2]:.6g}; "
                             f"the sweep has K = {K}, cutoff {cutoff}, n_max = {n_max:.6g}")


def cmd_fit(args):
    from .io import open_input, write_dataset
    from .sweep import fit_sweep

    def body():
        _outputs({"--merged": args.merged, **{f"--theory ({p})": p for p in args.theory}}, {"--out": args.out})
        theory, paths = {}, {}
        for p in args.theory:
            with open_input(p, "--theory", "theory") as th:
                g = float(th.attrs["g"])
                if g in theory:
                    raise ValueError(f"--theory: {p} and {paths[g]} are both for g = {g:g}")
                theory[g], paths[g] = th.load(), p
        with open_input(args.merged, "--merged", "sweep: merged") as m:
            merged = m.load()
        check_theory_matches(merged, theory, paths)
        ds, enc = fit_sweep(merged, theory)
        write_dataset(ds, args.out, enc)
        return 0
    return _guard("fit", body)


def cmd_plot(args):
    from .io import PathError, open_input, write_text
    from .plots import make_figures, summary

    def body():
        if os.path.exists(args.outdir) and not os.path.isdir(args.outdir):
            raise PathError(f"--outdir: {args.outdir} exists and is not a folder")
        try:
            os.makedirs(args.outdir, exist_ok=True)
        except OSError as e:
            raise PathError(f"--outdir: cannot make {args.outdir}: {e.strerror}") from None
        _outputs({"--merged": args.merged, "--fits": args.fits}, {"--summary": args.summary})
        with open_input(args.merged, "--merged", "sweep: merged") as m, \
                open_input(args.fits, "--fits", "sweep: decay-rate fits") as f:
            merged, fits = m.load(), f.load()
        if int(merged.attrs["K"]) != int(fits.attrs["K"]) or \
                list(merged.g.values) != list(fits.g.values):
            raise ValueError(f"--fits: {args.fits} (K = {fits.attrs['K']}, g = {list(fits.g.values)}) does not "
                             f"belong to --merged {args.merged} (K = {merged.attrs['K']}, g = {list(merged.g.values)})")
        make_figures(merged, fits, args.outdir)
        text = summary(fits)
        print(text)
        if args.summary:
            write_text(args.summary, text + "\n")
        return 0
    return _guard("plot", body)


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
