# Config validation, the sweep's grid, and the targets of rule all.
import os
import re

from snakemake.utils import validate


validate(config, schema="../schemas/config.schema.yaml")

# `snakemake --config K=8` is refused by snakemake's own parser (keys need two characters),
# so K can also be given as Kmax, which wins when both are set
if "Kmax" in config:
    config["K"] = config.pop("Kmax")

RESULTS = config.get("results", "results")


def _gstr(g):
    """A g value as it appears in file names: 0, 0.01, 0.1, 1."""
    g = float(g)
    return str(int(g)) if g.is_integer() else repr(g)


G = [_gstr(g) for g in config["g"]]
SEEDS = list(range(config["seeds"])) if isinstance(config["seeds"], int) else [int(s) for s in config["seeds"]]
if len(set(G)) != len(G):
    raise ValueError(f"config g: repeated values {config['g']}")
if config["t_burn"] >= config["t_total"]:
    raise ValueError(f"config t_burn = {config['t_burn']} must be below t_total = {config['t_total']}")
if config["ranks"] > config["realisations"]:
    raise ValueError(f"config ranks = {config['ranks']} exceeds realisations = {config['realisations']}")


wildcard_constraints:
    g="|".join(re.escape(g) for g in G),
    seed="|".join(str(s) for s in SEEDS),


#: how rules call the package: this checkout's fvk with the environment's python
_ROOT = workflow.basedir if os.path.exists(os.path.join(workflow.basedir, "fvk")) else os.path.dirname(workflow.basedir)
FVK = f"PYTHONPATH={_ROOT} python -m fvk.cli"
ENV = "../envs/fvk.yaml"


def fvk_launch(ranks, mpi):
    """The fvk command, under the MPI launcher when there is more than one rank."""
    if ranks <= 1:
        return FVK
    return f"PYTHONPATH={_ROOT} {mpi} -n {ranks} python -m fvk.cli"


def run_file(g, seed):
    return f"{RESULTS}/runs/g{g}/seed{seed}.nc"


def all_runs():
    return [run_file(g, s) for g in G for s in SEEDS]


FIGURES = ["fig1_S_t", "fig2_gamma_dyn", "fig3_gamma_g0", "fig4_ratio", "fig5_sce"]


def all_targets():
    t = [f"{RESULTS}/merged/S.nc"]
    if config.get("observables", "dynamic") == "dynamic":
        t += [f"{RESULTS}/fits/gamma.nc", f"{RESULTS}/summary.txt"]
        t += [f"{RESULTS}/figures/{f}.png" for f in FIGURES]
    return t


def simulate_options():
    """The run's options, the same for every (g, seed)."""
    keys = ["K", "dt", "t_total", "t_burn", "realisations", "integrator", "scene", "observables", "cutoff",
            "sample_every", "precision"]
    return " ".join(f"--{k.replace('_', '-')} {config[k]}" for k in keys if k in config)
