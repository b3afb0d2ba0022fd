"""``fvk paper ...``: the analysis of the paper's experiment, from committed data (fvk.paper).

Each subcommand prints what the documentation's results pages quote; ``fvk paper embed`` re-makes those
tables in place (``--check``: says which differ, exit 1).  The parsers live here, the computation in
:mod:`fvk.paper` (imported when a subcommand runs, so that the command line starts without numpy).
"""

from __future__ import annotations

import argparse

from fvk.cli import add_files_option, add_group

STUDIES = "results/studies"
#: the configurations of ``fvk paper budget --table`` (fvk.paper.budgettable.CONFIGS: not imported, to start fast)
TABLE_CONFIGS = ("config/paper_long.yaml", "config/paper.yaml", "config/scaled_start.yaml")


def _table(p):
    p.add_argument("--fits", default="results/paper/gamma.nc", help="the published fits (gamma.nc)")
    p.add_argument("--headline", action="store_true", help="only README's headline table (the rates at dt -> 0)")


def _ladder(p):
    from fvk.paper import LADDER_FITS

    p.add_argument("--fits", nargs="+", default=LADDER_FITS, help="one gamma.nc per lattice")
    p.add_argument("--figures", default="", help="folder to write the ladder's figures into ('': none)")


def _budget(p):
    p.add_argument("--config", default="config/paper.yaml", help="the sweep config whose error and cost are projected")
    p.add_argument("--measured", default="results/cv_production",
                   help="folder of `fvk paper cv --save` files, one per g (g0.1.nc, ...)")
    p.add_argument("--studies", default=STUDIES, help="folder with error_vs_runtime.nc (time-step bias)")
    p.add_argument("--dt-order", default=f"{STUDIES}/dt_order_k20.nc",
                   help="three-level coupled etd2 ladders at K = 20: the order that scales the pair's bias to other "
                        "dt, and its error in a correction ('': order 2)")
    p.add_argument("--paper-bias", default=f"{STUDIES}/dt_pair_eem.nc",
                   help="coupled eem pair at the paper's dt = 1e-6, K = 20 (fvk study dtpair): the paper's own bias "
                        "per g it holds ('': the study's ladder)")
    p.add_argument("--dt-bias", default=f"{STUDIES}/dt_pair.nc",
                   help="coupled etd2 dt pair at K = 20: the configuration's time-step bias per g it holds "
                        "('': the study's ladder)")
    p.add_argument("--start-bias", default=None,
                   help="coupled starts at K = 20 (fvk study startbias): the start bias of the configuration's S(0) "
                        "('': the plain burn-in model; default: start_bias.nc for the SCE start, "
                        "start_bias_scaled.nc for a scaled one)")
    p.add_argument("--lag-zero", choices=("own", "all"), default="own",
                   help="the lag control's zero lags: over each lag's own t0 (run files with S_plain_zero) or all t0")
    p.add_argument("--pool-variance", action=argparse.BooleanOptionalAction, default=True,
                   help="pool S(0)'s variance constants with the start-bias study's stationary runs")
    p.add_argument("--cores", type=int, default=2, help="cores the sweep runs on")
    p.add_argument("--steps", type=int, default=256, help="steps per timing repeat of the step cost")
    p.add_argument("--derive", action="store_true", help="also derive the shortest runs that meet the paper's error")
    p.add_argument("--costs", default=f"{STUDIES}/step_costs.json",
                   help="committed step costs (timing sessions) used where they hold the configuration's step ('': "
                        "time here)")
    p.add_argument("--time", action="store_true", help="time the steps in this process instead of reading --costs")
    p.add_argument("--save-costs", metavar="FILE", help="add the steps timed here to this step-cost file")
    p.add_argument("--table", action="store_true",
                   help="the results page's table: every --table-configs projected with --derive, with --costs")
    p.add_argument("--table-configs", nargs="+", metavar="CONFIG", default=list(TABLE_CONFIGS),
                   help="the configurations of --table")


def _compare(p):
    p.add_argument("--short", required=True, help="the fits (gamma.nc) of the shorter sweep")
    p.add_argument("--long", default="results/paper/gamma.nc", help="the fits of the longer sweep")
    p.add_argument("--config", help="the shorter sweep's config: its budget's statistical errors beside the measured")
    p.add_argument("--measured", default="results/cv_production", help="`fvk paper cv --save` files, one per g")
    p.add_argument("--long-config", default="config/paper_long.yaml",
                   help="the longer sweep's config (with --config: the start biases the budget predicts for both)")
    p.add_argument("--start-bias", default=f"{STUDIES}/start_bias.nc",
                   help="fvk study startbias of the SCE start: the measured start bias of S(0)")
    p.add_argument("--start-bias-scaled", default=f"{STUDIES}/start_bias_scaled.nc",
                   help="fvk study startbias of the scaled start, for a sweep that starts so")
    p.add_argument("--table", action="store_true", help="only the per-g table of χ², max |z| and errors")


def _cv(p):
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--runs", help="glob of run files of one g")
    src.add_argument("--from", dest="compact", nargs="+",
                     help="compact files written by --save; several of one configuration and disjoint seeds are "
                          "taken as one set, S(0) cross-fitted over all of them")
    src.add_argument("--summary", nargs="+", metavar="COMPACT",
                     help="one compact file per g: the medians (min-max) over the shells per estimator and g "
                          "(methods/control-variates.md)")
    p.add_argument("--save", help="write the per-seed, per-mode values (compact NetCDF) here")
    p.add_argument("--out", help="write the tables (Markdown) here as well")


def _join(p):
    add_files_option(p, "--pairs", "PAIR.nc", "dt pairs (fvk study dtpair) or start-bias studies (fvk study "
                     "startbias)")
    p.add_argument("--out", required=True, help="the joined file")
    p.add_argument("--along", choices=("g", "pair"), default="g",
                   help="g: dt pairs of other g; pair: start-bias studies of one g with other seeds")


def _startbias(p):
    p.add_argument("--file", default=f"{STUDIES}/start_bias.nc", help="a start-bias study (fvk study startbias)")
    p.add_argument("--measured", default="results/cv_production", help="`fvk paper cv --save` files, one per g")
    p.add_argument("--seed", type=int, help="only the pairs of this seed (a file joined along the pairs)")
    p.add_argument("--table", action="store_true", help="Markdown tables (as the docs embed them)")


def _startscale(p):
    p.add_argument("--fits", default="results/paper/gamma.nc", help="a sweep's fits (gamma.nc)")
    p.add_argument("--shells", type=int, default=3, help="the slowest shells averaged")


def _dtextrap(p):
    p.add_argument("--K", type=int, default=20, help="lattice half-width")
    p.add_argument("--g", type=float, nargs="+", default=[0.0, 1.0], help="the g values, one ladder each")
    p.add_argument("--R", type=int, default=10, help="realisations per ladder (each its own seeded stream)")
    p.add_argument("--t-total", type=float, default=0.4, help="run length per realisation")
    p.add_argument("--t-burn", type=float, default=0.1, help="burn-in per realisation")
    p.add_argument("--dt0", type=float, default=1.125e-6, help="the finest time step (level 0); level j is dt0 2^j")
    p.add_argument("--levels", type=int, default=2,
                   help="levels of the ladder; 3 also observes the order (4 x the production dt is etd2's stability "
                        "limit at g = 0 and diverged from the SCE start at K = 20)")
    p.add_argument("--seed", type=int, default=0, help="the realisations' noise seed")
    p.add_argument("--fits", default="results/paper/gamma.nc", help="the production fits corrected ('': none)")
    p.add_argument("--combine", nargs="+", metavar="RUN.nc",
                   help="combine these outputs (independent runs) instead of running: per g and shell, the biases "
                        "weighted by realisations, and the production ratio at dt -> 0 from them")
    p.add_argument("--out", default="", help="write the ladder (or the combination) here ('': nowhere)")


def _continuum(p):
    from fvk.paper import LADDER_FITS

    p.add_argument("--fits", nargs="+", default=[f for f in LADDER_FITS if "disk" not in f],
                   help="one gamma.nc per square lattice (three or more)")


def _studies(p):
    p.add_argument("--section", required=True, choices=("linear", "statistics", "precision", "stability"),
                   help="which measured section")
    p.add_argument("--studies", default=STUDIES, help="folder of the committed study files")


def _localrate(p):
    p.add_argument("--shells", default="results/paper/S.nc", help="a published shells file (S_xfit per seed)")
    p.add_argument("--fits", default="results/paper/gamma.nc", help="its fits (n_max, the sweep's lattice)")


def _summary(p):
    p.add_argument("--fits", required=True, help="a sweep's fits (gamma.nc)")


def _embed(p):
    p.add_argument("pages", nargs="*", help="Markdown pages (default: README.md and docs/**/*.md)")
    p.add_argument("--check", action="store_true", help="change nothing; exit 1 naming each table that differs")


#: subcommand: (the module whose run(args) it calls, one line of help, the parser's arguments)
COMMANDS = {
    "table": ("fvk.paper.table", "the paper's result per g: quasi-linearity, C, κ, at dt -> 0 (results/paper.md)",
              _table),
    "ladder": ("fvk.paper.ladder", "the K ladder's tables and figures from each lattice's fits (results/k-ladder.md)",
               _ladder),
    "budget": ("fvk.paper.budget", "error and cost of a configuration against the paper's own budget "
               "(results/budget.md)", _budget),
    "compare": ("fvk.paper.compare", "two sweeps of one lattice against each other, shell by shell", _compare),
    "cv": ("fvk.paper.cv", "variance of the estimators of S(0) and Γ^dyn on production runs "
           "(methods/control-variates.md)", _cv),
    "join": ("fvk.paper.pairs", "join dt pairs along g, or start-bias studies along their pairs", _join),
    "startbias": ("fvk.paper.startbias", "the start's bias of S(0) by coupled starts beside the burn-in model",
                  _startbias),
    "start-scale": ("fvk.paper.startscale", "the start's variance scale per g (init_scale_by_g) from a sweep's fits",
                    _startscale),
    "dt-extrapolation": ("fvk.paper.dtextrap", "Γ^stat/Γ^dyn and the rates as dt -> 0 from coupled time-step "
                         "ladders (investigations/dt_extrapolation.md)", _dtextrap),
    "continuum": ("fvk.paper.continuum", "Γ^stat/Γ^dyn at fixed shells, κ and C extrapolated in K -> ∞ with "
                  "Student-t errors (results/k-ladder.md)", _continuum),
    "local-rate": ("fvk.paper.localrate", "the local decay rate -d ln S/dt against t, and Γ^dyn fitted from t = 0, "
                   "1e-4 and 1e-3 (results/paper.md)", _localrate),
    "systematics": ("fvk.paper.systematics", "the window mean and C under each analysis choice (weights, fit start, "
                    "window floor) and the largest move of each (results/paper.md)", _localrate),
    "summary": ("fvk.paper.summary", "a published result's summary from its fits (results/*/README.md)", _summary),
    "timestep": ("fvk.paper.timestep", "the time-step bias of S(0) and Γ^dyn per lattice, integrator and dt from the "
                 "error study (results/studies.md)",
                 lambda p: p.add_argument("--error", default=f"{STUDIES}/error_vs_runtime.nc",
                                          help="the error study (fvk study error)")),
    "studies": ("fvk.paper.studies", "the studies page's sections: linear scene, statistical error, precision, "
                "stability (results/studies.md)", _studies),
    "sce": ("fvk.paper.sce", "the lattice SCE's fitted A(g), B(g) against the paper's series (methods/overview.md)",
            lambda p: None),
    "embed": ("fvk.cli.embed", "re-make the tables the docs quote, in place, from the commands that own them",
              _embed),
}


def add_commands(sub):
    add_group(sub, "paper", "paper_command", "COMMAND", COMMANDS,
              help="the paper's analysis from committed data (tables, budget, ladder)",
              description="The analysis of the paper's experiment from the committed data: every table the "
                          "documentation quotes, each printed by one of these commands.")
