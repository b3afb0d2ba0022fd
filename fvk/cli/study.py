"""``fvk study KIND``: one numerical study to a NetCDF file; ``fvk study report``: figures and summary.md."""

from __future__ import annotations

import sys
import time

from fvk.cli import _fail

REPORT_INPUTS = ("error", "linear", "statistics", "stability", "precision")
#: options of ``fvk study dtpair`` that override its config section: (key, type, help)
DT_PAIR_OPTIONS = (("g", float, "bending parameters"), ("K", int, "the sweep's lattice half-width"),
                   ("dt", float, "the sweep's time step"), ("integrator", str, "the sweep's integrator"),
                   ("realisations", int, "realisations per g"), ("seed", int, "seed of the realisations' streams"),
                   ("t_total", float, "simulated time per realisation, burn-in included"),
                   ("t_burn", float, "burn-in"), ("levels", int, "rungs dt/2^j"))
#: options of ``fvk study startbias`` that override its config section
START_BIAS_OPTIONS = DT_PAIR_OPTIONS[:4] + (
    ("realisations", int, "pairs per round"), ("rounds", int, "rounds"), ("seed", int, "seed of the pairs' streams"),
    ("t_max", float, "simulated time per pair"), ("block", float, "block length"),
    ("t_eq", float, "relaxation of the stationary states"), ("shells", float, "shells n <= shells x n_max kept"),
    ("init_scale", float, "the start's variance scale (RunConfig init_scale)"))
#: the studies whose config section the command line can override (the sweep's facts: one config serves all)
KIND_OPTIONS = {"dtpair": DT_PAIR_OPTIONS, "startbias": START_BIAS_OPTIONS}
#: the studies that save their progress next to --out (OUT.progress.*) and go on from it when run again
RESUMABLE = ("startbias",)


def cmd_study(args) -> int:
    from fvk.io import NoSpace, PathError, check_target, provenance, write_dataset
    from fvk.run.config import ConfigError
    from fvk.studies import load_config, study_function, validate
    from fvk.studies.startbias import progress_files

    fn, section = study_function(args.kind)
    try:
        check_target(args.out, "--out")
        spec = load_config(args.config)
        over = {k: v for k, v in ((o[0], getattr(args, o[0], None)) for o in KIND_OPTIONS.get(args.kind, ()))
                if v is not None}
        if over:                              # the study's options from the command line
            spec[section] = {**spec.get(section, {}), **over}
            validate(spec, f"--config {args.config} with the command line's options")
    except (PathError, ValueError) as e:
        return _fail("study", str(e))
    if section not in spec:
        return _fail("study", f"--config {args.config}: no section {section!r} (the {args.kind} study's)")
    t0 = time.monotonic()
    resume = {"resume": f"{args.out}.progress"} if args.kind in RESUMABLE else {}
    try:
        ds = fn(spec[section], progress=not args.quiet, **resume)
    except ConfigError as e:            # a value the schema allows but a run refuses (say dt too large)
        return _fail("study", f"--config {args.config}: {e}")
    except NoSpace as e:                # saving its progress: the rounds saved before are kept
        return _fail("study", f"{e.strerror} (ENOSPC); the rounds done so far are kept in "
                              f"{', '.join(progress_files(resume['resume'])) or 'no file yet'} and the same command "
                              "goes on from them", 5)
    for v in list(ds.data_vars) + list(ds.coords):   # every number is dimensionless unless it says so
        if ds[v].dtype.kind in "fiu":
            ds[v].attrs.setdefault("units", "1")
    ds.attrs.update(provenance())
    ds.attrs["wall_time_s"] = time.monotonic() - t0
    try:
        write_dataset(ds, args.out)
    except NoSpace as e:
        return _fail("study", f"{e.strerror} (ENOSPC)", 5)
    if resume:                                # the output is written: its progress files are done with
        import os

        for f in progress_files(resume["resume"]):
            os.remove(f)
    if not args.quiet:
        print(f"fvk study: wrote {args.out} ({time.monotonic() - t0:.0f} s)", file=sys.stderr)
    return 0


def cmd_report(args) -> int:
    from fvk.io import PathError, open_input
    from fvk.studies.report import report

    try:
        dss = {k: open_input(getattr(args, k), f"--{k}").load() for k in REPORT_INPUTS}
        cv = open_input(args.cv, "--cv").load() if args.cv else None
    except PathError as e:
        return _fail("study", str(e))
    print(report(args.out, **dss, cv=cv))
    return 0


def add_commands(sub):
    from fvk.studies import STUDIES

    p = sub.add_parser("study", help="numerical studies: error against run time, stability, estimators",
                       description="Run one study of config/studies.yaml (schema fvk/studies/studies.schema.yaml) "
                                   "to a NetCDF file, or `fvk study report` the figures and summary from the files.")
    kinds = p.add_subparsers(dest="kind", required=True)
    for kind in STUDIES:
        q = kinds.add_parser(kind, help=f"the {kind} study",
                             description=f"Run the {kind} study of the studies config (its {STUDIES[kind][2]} section) "
                                         "to a NetCDF file; flags given here replace the section's values.")
        q.add_argument("--config", default="config/studies.yaml", metavar="STUDIES.yaml", help="study parameters")
        q.add_argument("--out", required=True, metavar="STUDY.nc", help="NetCDF file to write (resumable rounds)")
        q.add_argument("--quiet", action="store_true", help="no progress lines")
        if kind in KIND_OPTIONS:              # the sweep's facts, so one config serves every sweep and g
            section = STUDIES[kind][2]
            q.add_argument("--g", type=float, nargs="+", help=f"bending parameters ({section}.g)")
            for name, typ, what in KIND_OPTIONS[kind][1:]:
                q.add_argument(f"--{name.replace('_', '-')}", dest=name, type=typ, help=f"{what} ({section}.{name})")
        q.set_defaults(func=cmd_study)
    q = kinds.add_parser("report", help="figures and summary.md from the study files",
                         description="Draw the studies' figures and write summary.md from their NetCDF files.")
    for k in REPORT_INPUTS:
        q.add_argument(f"--{k}", required=True, metavar=f"{k.upper()}.nc", help=f"the {k} study")
    q.add_argument("--cv", metavar="CONTROL_VARIATE.nc", help="the control-variate study (optional)")
    q.add_argument("--out", required=True, metavar="FOLDER", help="where the figures and summary.md go")
    q.set_defaults(func=cmd_report)
