"""``fvk investigate NAME``: the one-off numerical questions of the documentation's investigations pages
(fvk.investigations), each printing what its page quotes.  The parsers live here, the computation in
:mod:`fvk.investigations` (imported when a subcommand runs)."""

from __future__ import annotations

import argparse

from fvk.cli import add_group

HERE = "docs/investigations"


def _top_shells(p):
    p.add_argument("--K", type=int, default=20, help="lattice half-width")
    p.add_argument("--g", type=float, nargs="+", default=[0.0, 0.1], help="bending parameters")
    p.add_argument("--dts", type=float, nargs="+", default=[4.5e-6, 2.25e-6, 1.125e-6], help="the time steps")
    p.add_argument("--R", type=int, default=4, help="realisations per run")
    p.add_argument("--integrator", default="etd2", help="time integrator")
    p.add_argument("--t-meas", type=float, default=0.012, help="measured time per run")
    p.add_argument("--t-burn", type=float, default=0.002, help="burn-in per run")
    p.add_argument("--seed", type=int, default=11, help="the runs' noise seed")
    p.add_argument("--shells", type=float, nargs="+", default=[8.0, 10.0, 12.17, 14.14, 16.28, 18.03, 20.4, 24.08,
                                                               28.28], help="the shells shown (the nearest of each)")


def _aliasing(p):
    p.add_argument("--K", type=int, default=20, help="lattice half-width")
    p.add_argument("--grids", type=int, nargs="+", default=[62, 48, 42], help="the aliased grids M")
    p.add_argument("--g", type=float, default=0.0, help="bending parameter")
    p.add_argument("--dt", type=float, default=2.25e-6, help="time step (etd2)")
    p.add_argument("--seeds", type=int, default=3, help="seeds, one realisation each")
    p.add_argument("--seed", type=int, default=31, help="the first seed")
    p.add_argument("--t-total", type=float, default=0.5, help="run length")
    p.add_argument("--t-burn", type=float, default=0.1, help="burn-in")


def _cross_mode_controls(p):
    p.add_argument("--g", nargs="+", default=["0", "0.1"], help="the g of the committed files")
    p.add_argument("--dir", default=HERE, help="folder of paper_cv_g{g}.nc and paper_cv_g{g}_seeds90-99.nc")


def _regressed_controls(p):
    p.add_argument("--g", nargs="+", default=["0.1", "0"], help="the g (folder names under --runs)")
    p.add_argument("--runs", default="results/paper/runs", help="kept run files, one folder per g")


def _early_transient(p):
    p.add_argument("--g", nargs="+", default=["0", "0.1"], help="the g (folder names under --runs)")
    p.add_argument("--runs", default="results/paper/runs", help="kept run files, one folder per g")
    p.add_argument("--dt-check", action="store_true", help="short runs at three dt instead of the kept runs")
    p.add_argument("--K", type=int, default=20, help="--dt-check: lattice half-width")
    p.add_argument("--dts", type=float, nargs="+", default=[2.25e-6, 1.125e-6, 0.5625e-6], help="--dt-check: time steps")
    p.add_argument("--t-total", type=float, default=0.07, help="--dt-check: run length")
    p.add_argument("--t-burn", type=float, default=0.01, help="--dt-check: burn-in")
    p.add_argument("--seed", type=int, default=21, help="--dt-check: noise seed")
    p.add_argument("--times", type=float, nargs="+", default=[2.25e-6, 4.5e-6, 1.125e-5, 2.25e-5, 4.5e-5, 1.125e-4],
                   help="--dt-check: the times t of the mean rate")
    p.add_argument("--shells", type=float, nargs="+", default=[2.0, 3.0, 4.0, 5.0, 6.0, 7.07],
                   help="--dt-check: the shells shown (the nearest of each)")


def _single_precision(p):
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--runs", help="glob of single-precision run files of one g")
    src.add_argument("--from", dest="compact", help="a compact file written by --save")
    p.add_argument("--double", help="per-mode values of the double runs (default: DIR/paper_cv_g{g}.nc)")
    p.add_argument("--dir", default=HERE, help="folder of the double runs' per-mode values")
    p.add_argument("--save", help="write the single runs' per-mode values (compact NetCDF) here")
    p.add_argument("--previous", help="also compare with another version's single runs of the same seeds (a file "
                                      "written by --save)")


def seeds_arg(s):
    """'901-910' (or one seed) as a list of seeds."""
    lo, _, hi = s.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def _drift_rate(p):
    sub = p.add_subparsers(dest="drift_command", required=True, parser_class=type(p), metavar="STEP")
    r = sub.add_parser("run", help="the runs with drift correlators", description="The runs with drift correlators "
                       "(config/paper.yaml's run at --g, one realisation per seed), one file per seed in --out.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    r.add_argument("--config", default="config/paper.yaml", help="the sweep config whose run is taken")
    r.add_argument("--K", type=int, help="another lattice half-width than the config's")
    r.add_argument("--g", type=float, default=0.1, help="bending parameter")
    r.add_argument("--seeds", type=seeds_arg, default=seeds_arg("901-910"), help="seeds, as 901-910")
    r.add_argument("--t-total", type=float, default=0.07, help="run length")
    r.add_argument("--t-burn", type=float, default=0.02, help="burn-in")
    r.add_argument("--out", required=True, help="folder for the run files")
    t = sub.add_parser("table", help="the variance table from the runs or a compact file",
                       description="The variance table from the runs of `run` (--dir) or a compact file (--from).",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    src = t.add_mutually_exclusive_group(required=True)
    src.add_argument("--dir", help="the run files of `run`")
    src.add_argument("--from", dest="compact", help="a compact file written by --save")
    t.add_argument("--save", help="write the per-seed, per-mode values (compact NetCDF) here")


#: subcommand: (the module whose run(args) it calls, one line of help, the parser's arguments)
COMMANDS = {
    "top-shells": ("fvk.investigations.top_shells", "why Γ^stat/Γ^dyn rises above 1 at the top shells (short runs "
                   "at three dt)", _top_shells),
    "aliasing": ("fvk.investigations.aliasing", "what an aliased cubic term would do on the paper's lattice",
                 _aliasing),
    "cross-mode-controls": ("fvk.investigations.cross_mode_controls", "other modes' Poisson controls against what "
                            "is left of S_xfit's variance (committed files)", _cross_mode_controls),
    "regressed-controls": ("fvk.investigations.regressed_controls", "are the internal controls' coefficients at "
                           "their best for Γ^dyn (kept runs)", _regressed_controls),
    "early-transient": ("fvk.investigations.early_transient", "where Γ^stat/Γ^dyn < 1 comes from: the local decay "
                        "rate at early lags (kept runs; --dt-check: short runs)", _early_transient),
    "single-precision": ("fvk.investigations.single_precision", "single against double precision on the "
                         "production run", _single_precision),
    "drift-rate": ("fvk.investigations.drift_rate", "can a drift correlator cut Γ^dyn's variance", _drift_rate),
}


def add_commands(sub):
    add_group(sub, "investigate", "investigation", "NAME", COMMANDS,
              help="the investigations pages' one-off questions (docs: investigations)",
              description="The one-off numerical questions of the documentation's investigations pages, each printing "
                          "what its page quotes (from committed data, or from short runs).")
