# Config validation, the sweep's grid, and the targets of rule all.
import math
import os
import re
import shlex
import sys

from snakemake.utils import validate

#: the checkout this workflow belongs to
_ROOT = (
    workflow.basedir
    if os.path.isdir(os.path.join(workflow.basedir, "workflow"))
    else os.path.dirname(workflow.basedir)
)


def _installed_here(root):
    """The rules run the fvk installed in the environment (``pip install -e ROOT``, the README's set-up), which must be
    this workflow's checkout: a result is then made by the code beside the Snakefile, never by another version.
    """
    import importlib.util

    spec = importlib.util.find_spec("fvk")
    fix = f"pip install -e {shlex.quote(root)}"
    if spec is None or not spec.origin:
        raise ValueError(
            f"fvk is not installed in this environment ({sys.executable}): {fix}"
        )
    where = os.path.dirname(os.path.dirname(os.path.realpath(spec.origin)))
    if where != os.path.realpath(root):
        raise ValueError(
            f"this environment's fvk is the checkout {where}, not this workflow's {root}: {fix} "
            "(or run that checkout's Snakefile)"
        )


#: with --use-conda each job's environment (workflow/envs/fvk.yaml) holds fvk's dependencies but not fvk: Snakemake
#: copies the file into .snakemake/conda, where a pip install of this checkout by relative path cannot be resolved
_CONDA = "CONDA" in {
    getattr(m, "name", str(m)) for m in workflow.deployment_settings.deployment_method
}
if _CONDA:
    sys.path.insert(0, _ROOT)
else:
    _installed_here(_ROOT)
#: how rules call the package: the installed fvk (this checkout, checked above) with the environment's python;
#: under --use-conda this checkout on the jobs' PYTHONPATH
_ENV_PREFIX = f"PYTHONPATH={shlex.quote(_ROOT)} " if _CONDA else ""
FVK = f"{_ENV_PREFIX}python -m fvk.cli"
ENV = "../envs/fvk.yaml"

from fvk.run.checkpoint import CHECKPOINT_EVERY  # noqa: E402
from fvk.run.config import THEORY_OPTIONS, ConfigError, RunConfig  # noqa: E402
from fvk.run.configfile import numeric_strings, read_yaml  # noqa: E402
from fvk.sweep import g_name, kept_path, run_paths, sweep_paths  # noqa: E402
from fvk.sweep.layout import init_scales, sweep_g, sweep_seeds  # noqa: E402
from fvk.sweep.status import unreadable_runs  # noqa: E402

# YAML 1.1 (PyYAML) reads 5e-4 as a string: where the schema wants a number, take the number meant
_SCHEMA = os.path.join(_ROOT, "workflow", "schemas", "config.schema.yaml")
_SCHEMA_DICT = read_yaml(_SCHEMA, "schema")
config.update(numeric_strings(config, _SCHEMA_DICT))


def _config_errors(cfg, schema):
    """One line for the first thing wrong in the config, as fvk simulate --config words it: an unknown key with the
    nearest known one, else the schema's most relevant error at its key (not the schema itself).
    """
    import difflib

    import jsonschema

    known = sorted(schema.get("properties", {}))
    for k in cfg:
        if k not in known:
            near = difflib.get_close_matches(str(k), known, n=1)
            return f"config {k}: not a known key" + (
                f"; did you mean {near[0]!r}?" if near else ""
            )
    err = jsonschema.exceptions.best_match(
        jsonschema.Draft7Validator(schema).iter_errors(cfg)
    )
    if err is None:
        return None
    where = ".".join(str(p) for p in err.absolute_path) or "(the config)"
    return f"config {where}: {err.message}"


_bad = _config_errors(config, _SCHEMA_DICT)
if _bad:
    raise ValueError(_bad)
validate(
    config, schema="../schemas/config.schema.yaml"
)  # (also fills the schema's defaults)

# `snakemake --config K=8` / `g=[0,1]` are refused by snakemake's own parser (keys need two
# characters), so K can also be given as Kmax and g as g_values, which win when both are set
ALIASES = {"Kmax": "K", "g_values": "g"}
for _alias, _key in ALIASES.items():
    if _alias in config:
        config[_key] = config.pop(_alias)
config["g"] = sweep_g(config["g"])  # --config values arrive as strings

RESULTS = config.get("results", "results")
# paths reach the jobs' shell commands quoted ({...:q}, shlex.quote); a newline or NUL cannot be passed so
for _key in ("results", "keep_runs", "dt_bias"):
    if isinstance(config.get(_key), str) and any(c in config[_key] for c in "\n\r\0"):
        raise ValueError(
            f"config {_key}: {config[_key]!r} holds a newline or NUL, which no shell command can pass"
        )
#: the files the sweep makes from its runs (fvk.sweep.layout, the one place)
PATHS = sweep_paths(RESULTS)


G = [g_name(g) for g in config["g"]]
SEEDS = sweep_seeds(config["seeds"])
if len(set(G)) != len(G):
    raise ValueError(f"config g: repeated values {config['g']}")
if len(SEEDS) < 2:
    raise ValueError(
        f"config seeds: {len(SEEDS)} seed; the fits' errors are a jackknife over seeds and need at least 2"
    )
config.setdefault("ranks", 1)


def run_option(name):
    """A run option of this sweep: the config's value, else RunConfig's default (config.yaml sets only what
    differs from those)."""
    return config[name] if name in config else RunConfig.declared()[name].default


if config["ranks"] > run_option("realisations"):
    raise ValueError(
        f"config ranks = {config['ranks']} exceeds realisations = {run_option('realisations')}"
    )


wildcard_constraints:
    g="|".join(re.escape(g) for g in G),
    seed="|".join(str(s) for s in SEEDS),


#: the run options of the sweep: every RunConfig field the config sets (g and seed come per job)
SIM_KEYS = RunConfig.sweep_keys(config)


#: init_scale_by_g: each g's start scale (its jobs' --init-scale), {g as in file names: scale}
INIT_SCALES = {}
if config.get("init_scale_by_g") is not None:
    if "init_scale" in config:
        raise ValueError(
            "config init_scale_by_g and init_scale: set one (init_scale is the same for every g)"
        )
    INIT_SCALES = init_scales(config["init_scale_by_g"], config["g"])


def per_g_options(g):
    """The run options that differ by g: --init-scale from init_scale_by_g ("" without it)."""
    return f"--init-scale {shlex.quote(repr(INIT_SCALES[g]))}" if INIT_SCALES else ""


def _check_runs():
    """Every job's options, checked before the first job (as `fvk simulate` would check them)."""
    for g in config["g"]:
        per_g = {"init_scale": INIT_SCALES[g_name(g)]} if INIT_SCALES else {}
        try:
            RunConfig.of_sweep(config, g=float(g), seed=max(SEEDS), **per_g)
        except ConfigError as e:
            opt = e.option.lstrip("-").replace("-", "_")
            raise ValueError(f"config {opt}: {e.reason} (g = {g})") from None
    if workflow.is_main_process:
        _check_writable(RESULTS)


def _check_writable(folder):
    """The results folder can be made and written, checked without changing the tree: a probe file in the
    nearest folder that exists, removed at once (a dry run leaves everything as it was).
    """
    import tempfile

    top = os.path.abspath(folder)
    while not os.path.exists(top):
        top = os.path.dirname(top)
    try:
        if not os.path.isdir(top):
            raise NotADirectoryError(0, "not a folder")
        fd, tmp = tempfile.mkstemp(dir=top, prefix=".fvk-probe-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as e:
        raise ValueError(
            f"config results: cannot write under {folder} ({top}: {e.strerror or e})"
        ) from None


_check_runs()


def fvk_launch(ranks, mpi):
    """The fvk command, under the MPI launcher when there is more than one rank.  ``ranks`` is the job's threads as
    Snakemake gives them (``--cores 1`` scales a 2-rank job to 1: it then runs serially, with the same results, which
    do not depend on the number of ranks); a job of several ranks without a launcher resource gets mpiexec.
    """
    if ranks <= 1:
        return FVK
    return f"{_ENV_PREFIX}{mpi or 'mpiexec'} -n {ranks} python -m fvk.cli"


def run_file(g, seed):
    return run_paths(RESULTS, g, seed)["run"]


#: keep_runs: a folder (e.g. results/paper/runs, committed) where every run is kept as a slim run file
#: (fvk slim: ~1/10 of the run file); the merge then reads those, so a sweep longer than one session goes
#: on from what is committed (the full run files are intermediates)
KEEP = config.get("keep_runs")


def kept_file(g, seed):
    return kept_path(KEEP, g, seed)


def all_runs():
    """What the merge reads: the kept slim runs with keep_runs, else the run files."""
    return [kept_file(g, s) if KEEP else run_file(g, s) for g in G for s in SEEDS]


from fvk.sweep.plots import FIGURES  # noqa: E402  (the one list of figures)


def all_targets():
    """The runs (so a run deleted while the merged file exists is re-made, and everything after it: Snakemake
    re-runs what reads an output it makes again), the merged file, and for dynamic runs fits, summary, figures.
    """
    t = all_runs() + [PATHS["merged"]]
    if run_option("observables") == "dynamic":
        t += [PATHS["fits"], PATHS["summary"]]
        t += [f"{PATHS['figures']}/{f}.png" for f in FIGURES]
    return t


def simulate_options():
    """The run's options, the same for every (g, seed): every RunConfig field the config sets."""
    opts = " ".join(
        f"{RunConfig.flag(k)} {shlex.quote(str(config[k]))}"
        for k in SIM_KEYS
        if config[k] is not None
    )
    if (
        run_option("fft_planning") == "measure"
    ):  # one wisdom file: every job plans alike
        opts += f" --fft-wisdom {shlex.quote(PATHS['wisdom'])}"
    return opts


def theory_options():
    """The theory's options: every field of ``fvk theory`` (fvk.run.config.THEORY_OPTIONS) as the runs have
    it (the config's or RunConfig's default), except g (per job), so the theory is built on the simulations'
    lattice (K, cutoff and n_max alike)."""
    return " ".join(
        f"{RunConfig.flag(k)} {shlex.quote(str(run_option(k)))}"
        for k in THEORY_OPTIONS
        if k != "g" and run_option(k) is not None
    )


def _recorded_config(path):
    """The run options a run file records (its ``config`` attribute), or None where it has none."""
    import json

    import netCDF4

    with netCDF4.Dataset(path) as nc:
        return json.loads(nc.getncattr("config")) if "config" in nc.ncattrs() else None


def _stale(path, g, seed):
    """The options in which the run file ``path`` differs from what this sweep asks of (g, seed): [(key, file's,
    sweep's)].  An option the file does not record (made before fvk had it) counts where the sweep sets it to
    other than its default."""
    rec = _recorded_config(path)
    if rec is None:
        return []
    per_g = {"init_scale": INIT_SCALES[g]} if INIT_SCALES else {}
    want = RunConfig.of_sweep(config, g=float(g), seed=int(seed), **per_g).as_dict()
    declared = RunConfig.declared()
    diff = []
    for k, v in want.items():
        if k in rec:
            if str(rec[k]) != str(v) and not (
                isinstance(v, float)
                and isinstance(rec[k], (int, float))
                and math.isclose(rec[k], v, rel_tol=1e-12)
            ):
                diff.append((k, rec[k], v))
        elif str(v) != str(declared[k].default):
            diff.append((k, "(not recorded)", v))
    return diff


def _check_stale():
    """Refuse runs made with other options than this sweep's (a copied results folder run again with another dt,
    committed kept runs under a changed config): one line naming the first and the options, before any job.
    """
    if not workflow.is_main_process:
        return
    stale = []
    for g in G:
        for s in SEEDS:
            for path in (
                (kept_file(g, s), run_file(g, s)) if KEEP else (run_file(g, s),)
            ):
                # unreadable runs were refused by _check_readable, which runs first
                if os.path.exists(path):
                    d = _stale(path, g, s)
                    if d:
                        stale.append((path, d))
    if stale:
        path, d = stale[0]
        what = ", ".join(f"{k} = {a} (the sweep: {b})" for k, a, b in d[:4])
        n = len(stale) - 1
        more = f" (and {n} more run{'s' if n > 1 else ''})" if n else ""
        raise ValueError(
            f"config: {path}{more} made with other options than this sweep's: {what}; "
            "give another results folder, or remove the stale runs to make them again"
        )


def _check_readable():
    """Refuse run files (or kept slim runs) that cannot be read, before any job, naming the first: parse time
    changes nothing (``fvk status --repair`` moves them aside, and the sweep then re-makes them).
    """
    if not workflow.is_main_process:
        return
    bad = unreadable_runs(RESULTS, KEEP, G, SEEDS)
    if bad:
        n = len(bad) - 1
        more = f" (and {n} more)" if n else ""
        raise ValueError(
            f"config: {bad[0]}{more} is not a readable run file: move it aside (`fvk status --repair` with this "
            "sweep's --configfile and --results does so for every such run) and the sweep re-makes it"
        )


_check_readable()
_check_stale()
