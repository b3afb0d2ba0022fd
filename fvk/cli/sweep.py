"""``fvk merge``, ``fvk fit``, ``fvk plot``: the sweep's steps, called by the Snakemake rules."""

from __future__ import annotations

import math
import os
import sys

from fvk.cli import _fail, add_files_option, add_force, add_out_option
from fvk.sweep.layout import FITS_KIND, sweep_paths


def _guard(cmd, body):
    """Run ``body()``; bad paths, unreadable or mismatched inputs and a full disk end in one line."""
    from fvk.io import NoSpace, PathError

    try:
        return body()
    except PathError as e:
        return _fail(cmd, str(e))
    except NoSpace as e:
        return _fail(cmd, f"{e.strerror} (ENOSPC)", 5)
    except ValueError as e:
        return _fail(cmd, str(e))


def _outputs(cmd_inputs: dict, outputs: dict, force: bool = False):
    """Check the outputs can be written, exist only with ``force``, and no path names the same file as another."""
    from fvk.io import check_distinct, check_target, refuse_existing

    check_distinct({**outputs, **cmd_inputs})
    for opt, p in outputs.items():
        if p is not None:
            check_target(p, opt)
            refuse_existing(p, opt, force)


def _open_merged(path, option):
    """A sweep's merged file (one-line errors); a published shells file (fvk publish: only the fits' estimate per
    seed) is refused, also one published before it had its own title."""
    from fvk.io import PathError, open_input

    ds = open_input(path, option, "sweep: merged")
    if "dropped_by_publish" in ds.attrs:
        ds.close()
        raise PathError(f"{option}: {path} is a published file (fvk publish dropped "
                        f"{ds.attrs['dropped_by_publish']}): give the sweep's own merged file")
    return ds


def cmd_merge(args):
    from fvk.io import write_dataset
    from fvk.sweep.merge import merge_runs

    runs = args.runs                            # the positional form resolved too (fvk.cli.resolve_deprecated)

    def body():
        _outputs({f"--runs ({p})": p for p in runs}, {"--out": args.out}, args.force)
        ds, enc = merge_runs(runs)
        write_dataset(ds, args.out, enc)
        print(f"fvk merge: wrote {args.out} ({ds.sizes['g']} g x {ds.sizes['seed']} seeds, {len(runs)} runs)")
        return 0
    return _guard("merge", body)


def cmd_slim(args):
    from fvk.io import open_input, write_dataset
    from fvk.estimators import slim_run

    def body():
        _outputs({"--run": args.run}, {"--out": args.out}, args.force)
        with open_input(args.run, "--run", "run") as ds:
            out, enc = slim_run(ds.load())
        write_dataset(out, args.out, enc)
        print(f"fvk slim: wrote {args.out}")
        return 0
    return _guard("slim", body)


def check_theory_matches(merged, theory: dict, paths: dict) -> None:
    """Each theory file must be for the sweep's lattice: same K, cutoff and effective n_max."""
    K = int(merged.attrs["K"])
    cutoff = str(merged.attrs.get("cutoff", "square"))
    n_max = float(merged.attrs["n_max"])
    for g, th in theory.items():
        a = th.attrs
        got = (int(a.get("K", -1)), str(a.get("cutoff")), float(a.get("n_max", math.nan)))
        if got[0] != K or got[1] != cutoff or not math.isclose(got[2], n_max, rel_tol=1e-9):
            raise ValueError(f"--theory: {paths[g]} is for K = {got[0]}, cutoff {got[1]}, n_max = {got[2]:.6g}; "
                             f"the sweep has K = {K}, cutoff {cutoff}, n_max = {n_max:.6g}")


def cmd_fit(args):
    from fvk.io import open_input, write_dataset
    from fvk.sweep.fit import fit_sweep, fit_warnings
    from fvk.sweep.publish import open_published, published_inputs

    def body():
        ins = {"--merged": args.merged} if args.merged else \
            {f"--published ({f})": f for f in published_inputs(args.published)}
        ins.update({f"--theory ({p})": p for p in args.theory})
        if args.dt_bias:
            ins["--dt-bias"] = args.dt_bias
        _outputs(ins, {"--out": args.out}, args.force)
        theory, paths = {}, {}
        for p in args.theory:
            with open_input(p, "--theory", "theory") as th:
                g = float(th.attrs["g"])
                if g in theory:
                    raise ValueError(f"--theory: {p} and {paths[g]} are both for g = {g:g}")
                theory[g], paths[g] = th.load(), p
        if args.merged:
            with _open_merged(args.merged, "--merged") as m:
                merged = m.load()
        else:
            merged = open_published(args.published)
        check_theory_matches(merged, theory, paths)
        pair = None
        if args.dt_bias:
            with open_input(args.dt_bias, "--dt-bias", "study: dt pair") as f:
                pair = f.load()
        ds, enc = fit_sweep(merged, theory, dt_bias=pair)
        write_dataset(ds, args.out, enc)
        for w in fit_warnings(ds):
            print(f"fvk fit: warning: {w}", file=sys.stderr)
        print(f"fvk fit: wrote {args.out}")
        return 0
    return _guard("fit", body)


def cmd_plot(args):
    from fvk.io import PathError, open_input, write_text
    from fvk.sweep.plots import FIGURES, make_figures, select_g, summary

    outdir = args.out                           # or the deprecated --outdir (fvk.cli.resolve_deprecated)

    def body():
        with _open_merged(args.merged, "--merged") as m, \
                open_input(args.fits, "--fits", FITS_KIND) as f:
            merged, fits = m.load(), f.load()
        if int(merged.attrs["K"]) != int(fits.attrs["K"]) or \
                list(merged.g.values) != list(fits.g.values):
            raise ValueError(f"--fits: {args.fits} (K = {fits.attrs['K']}, g = {list(fits.g.values)}) does not "
                             f"belong to --merged {args.merged} (K = {merged.attrs['K']}, g = {list(merged.g.values)})")
        if os.path.exists(outdir) and not os.path.isdir(outdir):
            raise PathError(f"--out: {outdir} exists and is not a folder")
        # the inputs are sound: now the outputs, each checked (the folder made and probed) before any is written
        if args.g:
            select_g(merged, fits, args.g)          # a g the sweep lacks: refused before anything is made
        _outputs({"--merged": args.merged, "--fits": args.fits},
                 {"--summary": args.summary, **{f"--out ({name})": os.path.join(outdir, f"{name}.{args.format}")
                                                for name in FIGURES}}, args.force)
        made = make_figures(merged, fits, outdir, g=args.g, fmt=args.format)
        text = summary(fits)
        print(text)
        if args.summary:
            write_text(args.summary, text + "\n")
        print(f"fvk plot: wrote {len(made)} figures to {outdir}" + (f" and {args.summary}" if args.summary else ""),
              file=sys.stderr)
        return 0
    return _guard("plot", body)


def _sweep_grid(cfg: dict):
    from fvk.sweep import g_name

    from fvk.sweep.layout import sweep_g, sweep_seeds

    gs = sweep_g(cfg.get("g_values", cfg.get("g", [])))
    return [g_name(g) for g in gs], sweep_seeds(cfg.get("seeds", 1)), cfg.get("results", "results")


def cmd_status(args):
    """Runs done / running / stopped / not started of a sweep, the running jobs' steps and the sweep's ETA;
    ``--repair`` moves unreadable run files aside (the sweep refuses them) so the sweep re-makes them."""
    from fvk.run.config import ConfigError
    from fvk.run.configfile import load_yaml_options
    from fvk.sweep.status import hms, repair_runs, run_state, sweep_eta, unreadable_runs

    try:
        cfg = {}
        for f in args.configfile:
            cfg.update(load_yaml_options(f, "--configfile"))
    except ConfigError as e:
        return _fail("status", str(e))
    if args.results:
        cfg["results"] = args.results
    try:
        gs, seeds, results = _sweep_grid(cfg)
    except ValueError as e:
        return _fail("status", str(e))
    if os.path.exists(results) and not os.path.isdir(results):
        return _fail("status", f"--results: {results} is not a folder (a sweep's results folder holds runs/, "
                               "merged/, fits/, ...)")
    keep = cfg.get("keep_runs")
    if args.repair:
        for path, dest in zip(bad := unreadable_runs(results, keep, gs, seeds), repair_runs(bad)):
            print(f"fvk status: {path} is not a readable run file: moved to {dest} (the sweep re-makes it)")
    states = [run_state(results, keep, g, s) for g in gs for s in seeds]
    count = {k: sum(st.state == k for st in states) for k in ("done", "running", "stopped", "not started")}
    print(f"sweep under {results}: {count['done']}/{len(states)} runs done, {count['running']} running, "
          f"{count['stopped']} stopped, {count['not started']} not started")
    for st in states:
        if st.state in ("running", "stopped"):
            print(f"  {st.line()}")
    if count["not started"] and args.verbose:
        print("  not started: " + ", ".join(st.name for st in states if st.state == "not started"))
    eta = sweep_eta(states)
    if eta is not None:
        jobs = "1 running job's" if count["running"] == 1 else f"{count['running']} running jobs'"
        print(f"sweep ETA {hms(eta)} (the steps left, at the {jobs} rate)")
    paths = sweep_paths(results)
    print(f"merged: {'yes' if os.path.exists(paths['merged']) else 'no'}; fits: "
          f"{'yes' if os.path.exists(paths['fits']) else 'no'}")
    return 0


def cmd_publish(args):
    """The compact outputs of a finished sweep into ``--out`` (fvk.sweep.publish), every path checked first."""
    import shutil

    from fvk.io import atomic_write, encoding, open_input, write_dataset, write_text
    from fvk.sweep.publish import check_publish, published_replicas, published_shells, readme

    def body():
        paths = sweep_paths(args.results)
        with _open_merged(paths["merged"], "--results") as m:
            merged = m.load()
        with open_input(paths["fits"], "--results", FITS_KIND) as f:
            fits = f.load()
        figures = check_publish(args.results, args.out, paths)
        head = fits.attrs.get("estimator", "S")
        shells, enc, dropped = published_shells(merged, head)
        summary = open(paths["summary"]).read() if os.path.exists(paths["summary"]) else ""
        text = readme(merged, head, shells, dropped, summary, os.path.join(args.out, "gamma.nc"))
        write_dataset(shells, os.path.join(args.out, "S.nc"), enc)
        write_dataset(fits, os.path.join(args.out, "gamma.nc"), encoding(fits, 6))
        replicas = published_replicas(merged, head)
        if replicas is not None:
            write_dataset(replicas[0], os.path.join(args.out, "S_xfit_loo.nc"), replicas[1])
        for name in figures:
            atomic_write(os.path.join(args.out, "figures", name),
                         lambda tmp, src=os.path.join(paths["figures"], name): shutil.copyfile(src, tmp))
        write_text(os.path.join(args.out, "README.md"), text)
        print(text)
        print(f"fvk publish: wrote {args.out} (S.nc, gamma.nc{', S_xfit_loo.nc' if replicas is not None else ''}, "
              f"README.md, {len(figures)} figures)")
        return 0
    return _guard("publish", body)


def _add_run_files(sub):
    """fvk slim, fvk merge, fvk fit: the steps from run files to fits."""
    p = sub.add_parser("slim", help="a run file without what can be re-made (~1/10 the size; fvk merge takes it)",
                       description="Write a run file without the fields that can be re-made from the others (the "
                                   "shadow's exact S, the formed estimates): about a tenth of the size, what a sweep "
                                   "keeps and commits (keep_runs); fvk merge re-forms the estimates from it.")
    p.add_argument("--run", required=True, metavar="RUN.nc", help="the run file (fvk simulate)")
    p.add_argument("--out", required=True, metavar="SLIM.nc", help="the slim file to write")
    add_force(p)
    p.set_defaults(func=cmd_slim)
    p = sub.add_parser("merge", help="merge per-run files (full or slim) into S(g, seed, n, t)",
                       description="Merge the run files of one sweep (same lattice and options; full or slim) into one "
                                   "labelled file S(g, seed, n, t) with the per-mode S_mode(g, seed, nx, ny, t) and "
                                   "S_xfit, the estimate the fits use. Runs of different sweeps, a (g, seed) given "
                                   "twice and non-finite values are refused, naming the file.")
    add_files_option(p, "--runs", "RUN.nc", "the run files")
    p.add_argument("--out", required=True, metavar="S.nc", help="the merged file to write")
    add_force(p)
    p.set_defaults(func=cmd_merge)
    p = sub.add_parser("fit", help="decay-rate fits of a merged sweep against SCE theory",
                       description="Fit Γ^dyn per g and shell (and along the axes and diagonals), form Γ^stat = "
                                   "n²/(2 S(0)), their ratio, κ = Γ^dyn/Γ^SCE and the paper's C, with jackknife "
                                   "errors over the seeds; warn where a fit sits at a bound or is NaN.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--merged", metavar="S.nc", help="the merged sweep (fvk merge)")
    src.add_argument("--published", metavar="DIR", help="a published folder (fvk publish: its S.nc and S_xfit_loo.nc): "
                     "its headline fits re-made without the runs, as committed results are checked")
    p.add_argument("--theory", nargs="+", required=True, metavar="THEORY.nc",
                   help="the lattice SCE of each g (fvk theory)")
    p.add_argument("--out", required=True, metavar="GAMMA.nc", help="the fits file to write")
    p.add_argument("--dt-bias", metavar="PAIR.nc", help="also the rates, ratio, C and kappa at dt -> 0, corrected with "
                   "this coupled dt pair (fvk study dtpair at the sweep's K, dt and integrator)")
    add_force(p)
    p.set_defaults(func=cmd_fit)


def add_commands(sub):
    p = sub.add_parser("publish", help="copy a finished sweep's compact outputs (fits, shell S, figures) for committing",
                       description="Copy a finished sweep's compact outputs into a folder to commit: the fits, the "
                                   "merged shell averages (single precision, no per-mode fields), the figures and a "
                                   "README with the summary. The published files are their own kind: fit --merged and "
                                   "plot refuse them; fit --published re-makes the headline fits from them.")
    p.add_argument("--results", required=True, help="the sweep's results folder")
    p.add_argument("--out", required=True, help="folder to write (e.g. results/paper)")
    p.set_defaults(func=cmd_publish)
    p = sub.add_parser("status", help="how far a sweep has got: runs done, in progress, not started",
                       description="Each run of a sweep: done, running (the pid holding it, step, rate, ETA), stopped "
                                   "(its checkpoint's step) or not started, and the sweep's ETA; --repair moves "
                                   "unreadable run files aside so that the sweep re-makes them.")
    p.add_argument("--configfile", nargs="+", default=["config/config.yaml"],
                   help="the sweep's config file(s), as given to snakemake (later ones override)")
    p.add_argument("--results", help="results folder (default: the config's)")
    p.add_argument("-v", "--verbose", action="store_true", help="also list the runs not started")
    p.add_argument("--repair", action="store_true",
                   help="move run files that cannot be read aside (to <run>.corrupt), so the sweep re-makes them "
                        "(the sweep refuses to start while one is there)")
    p.set_defaults(func=cmd_status)
    _add_run_files(sub)
    p = sub.add_parser("plot", help="the paper's figures from merged and fitted data",
                       description="Draw the paper's figures (fig1-fig4), simulation against the lattice SCE (fig5) "
                                   "and the anisotropy (fig6) from a merged file and its fits; print the summary. "
                                   "Every figure names its lattice, seed count, integrator and dt.")
    p.add_argument("--merged", required=True, metavar="S.nc", help="merged runs (fvk merge)")
    p.add_argument("--fits", required=True, metavar="GAMMA.nc", help="their fits (fvk fit)")
    add_out_option(p, "DIR", "folder for the figures (made if missing)", old="--outdir")
    p.add_argument("--summary", metavar="FILE", help="also write the printed summary to this file")
    p.add_argument("--g", nargs="+", type=float, metavar="G", help="draw these bending parameters only (each one of "
                   "the sweep's; default: all, fig1 at the g nearest 0.1, fig2's C fits at 0.1 and 1)")
    p.add_argument("--format", choices=("png", "pdf", "svg"), default="png",
                   help="file format of the figures (default png)")
    add_force(p)
    p.set_defaults(func=cmd_plot)
