"""The CLI: one-line errors with exit code 2, NetCDF output with attributes, divergence exit."""

import json
import os

import numpy as np
import pytest
import xarray as xr
from inprocess import fvk

TINY = ["--K", "3", "--g", "0.1", "--dt", "1e-3", "--t-total", "0.5", "--t-burn", "0.1", "--realisations", "2"]


@pytest.mark.parametrize("bad, option", [
    (["--dt", "0"], "--dt"),
    (["--dt", "-1e-3"], "--dt"),
    (["--K", "0"], "--K"),
    (["--g", "-0.5"], "--g"),
    (["--t-burn", "0.5"], "--t-burn"),
    (["--integrator", "rk99"], "--integrator"),
    (["--scene", "cubic"], "--scene"),
    (["--dt", "abc"], "--dt"),
    (["--grid-M", "8"], "--grid-M"),
])
def test_bad_input_one_line_exit_2(bad, option, tmp_path):
    out = tmp_path / "r.nc"
    r = fvk("simulate", *TINY, *bad, "--out", str(out))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and "Traceback" not in r.stderr
    assert not out.exists()


def test_unwritable_out(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = fvk("simulate", *TINY, "--out", str(blocker / "sub" / "r.nc"))
    assert r.returncode == 2 and "--out" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_unknown_config_key(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("K: 3\ndtt: 1e-3\n")
    r = fvk("simulate", "--config", str(cfg), "--out", str(tmp_path / "r.nc"))
    assert r.returncode == 2 and "dtt" in r.stderr and "unknown option" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_simulate_writes_complete_netcdf(tmp_path):
    out = tmp_path / "r.nc"
    cfg = tmp_path / "c.yaml"
    cfg.write_text("K: 3\ng: 0.1\ndt: 1.0e-3\n")
    r = fvk("simulate", "--config", str(cfg), "--t-total", "0.5", "--t-burn", "0.1", "--realisations", "2",
            "--seed", "5", "--out", str(out), "--progress-every", "0.01")
    assert r.returncode == 0, r.stderr
    assert "steps/s" in r.stderr and "ETA" in r.stderr
    ds = xr.open_dataset(out)
    assert ds.S_mode.dims == ("nx", "ny", "t") and ds.S_mode.dtype == np.float64
    assert ds.S_mode.shape[:2] == (7, 7) and float(ds.t[0]) == 0.0
    assert ds.S.dims == ("n", "t") and int(ds.n_modes.sum()) == 48
    for v in list(ds.data_vars) + list(ds.coords):
        assert "units" in ds[v].attrs and "long_name" in ds[v].attrs, v
    for key in ("K", "g", "dt", "t_total", "t_burn", "integrator", "scene", "seed", "realisations", "ranks",
                "steps", "wall_time_s", "fvk_version", "git_commit"):
        assert key in ds.attrs, key
    assert ds.attrs["K"] == 3 and ds.attrs["seed"] == 5 and ds.attrs["steps"] == 500
    from fvk import RunConfig
    for key, f in RunConfig.declared().items():      # every declared option under its own name (those
        if f.metadata["record_default"]:             # declared record_default=False only when not default)
            assert key in ds.attrs, key
        else:
            assert key not in ds.attrs and getattr(RunConfig(K=3), key) == f.default, key
    assert ds.attrs["n_max"] == pytest.approx(3 * 2**0.5) and ds.attrs["grid_M"] == 14   # resolved by the lattice
    assert json.loads(ds.attrs["config"])["dt"] == 1e-3
    S = ds.S_mode.values
    assert np.allclose(S, S[::-1, ::-1], equal_nan=True)             # S_{-n} = S_n
    assert np.isnan(S[3, 3]).all()
    assert not os.path.exists(str(out) + ".ckpt.h5")


def test_static_observables_store_only_S0(tmp_path):
    out = tmp_path / "r.nc"
    r = fvk("simulate", *TINY, "--observables", "static", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert xr.open_dataset(out).sizes["t"] == 1


def test_divergence_exit_and_no_output(tmp_path):
    out = tmp_path / "r.nc"
    r = fvk("simulate", "--K", "6", "--g", "0.1", "--dt", "5e-3", "--t-total", "5", "--t-burn", "0.5",
            "--realisations", "2", "--out", str(out))
    assert r.returncode == 4
    assert "warning: dt" in r.stderr
    err = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(err) == 1 and "diverged at step" in err[0] and "try dt <=" in err[0]
    assert "Traceback" not in r.stderr and "RuntimeWarning" not in r.stderr
    assert not out.exists() and not list(tmp_path.glob("*.tmp"))


def test_integrators_listed():
    r = fvk("integrators")
    assert r.returncode == 0 and "eem" in r.stdout and "etd2" in r.stdout


def test_warning_for_long_runs_close_to_the_limit(tmp_path):
    """Above 0.7 x the predicted limit a run of more than 1e4 steps is warned about (a shorter one is not), above
    the limit every run; fvk simulate prints the warning before it starts."""
    from fvk import RunConfig
    from fvk.run.engine import LONG_RUN_STEPS, dt_warning, predicted_dt_max

    limit = predicted_dt_max(RunConfig(K=4, g=0.1, dt=1.0, t_total=2.0, t_burn=0.0))
    run = dict(K=4, g=0.1, t_burn=0.0, realisations=1, observables="static")
    dt = 0.75 * limit
    assert "above 0.7 x the predicted stability limit" in dt_warning(RunConfig(dt=dt, t_total=1.2 * LONG_RUN_STEPS * dt,
                                                                               **run))
    assert dt_warning(RunConfig(dt=dt, t_total=0.5 * LONG_RUN_STEPS * dt, **run)) is None
    r = fvk("simulate", "--K", "4", "--g", "0.1", "--dt", f"{1.2 * limit:.6g}", "--t-total", f"{10 * limit:.6g}",
            "--t-burn", "0", "--realisations", "1", "--observables", "static", "--no-checkpoint", "--quiet",
            "--out", str(tmp_path / "r.nc"))
    assert r.returncode in (0, 4), r.stderr          # 8 steps above the limit: it may diverge, and says so
    assert "exceeds the predicted stability limit" in r.stderr.splitlines()[0]


def test_every_declared_option_is_a_flag_and_a_yaml_key(tmp_path):
    """The declaration is the source: each RunConfig field parses as --flag (and as a --config key)
    into the same value, and its help text is the declared one."""
    from fvk import RunConfig
    from fvk.cli import build_parser
    from fvk.cli.simulate import config_from_args

    p = build_parser()
    given = {"K": "5", "g": "0.25", "dt": "0.001", "t_total": "0.7", "t_burn": "0.2", "realisations": "3",
             "seed": "9", "integrator": "etd2", "scene": "full", "observables": "static", "cutoff": "disk",
             "n_max": "4.5", "grid_M": "24", "sample_every": "2", "lags_per_level": "8", "init_amplitude": "0",
             "init": "sce", "control_variate": "bare", "fft_planning": "measure", "precision": "single"}
    for name, f in RunConfig.declared().items():   # an option added later: a choice other than its default
        if name not in given and f.default is not None:   # (an optional one stays unset; its flag is checked below)
            alt = [c for c in (RunConfig.choices(name) or ()) if c != f.default]
            given[name] = str(alt[0] if alt else f.default)
    assert set(given) <= set(RunConfig.declared())
    argv = ["simulate", "--out", "x.nc"] + [a for k, v in given.items() for a in (RunConfig.flag(k), v)]
    cfg = config_from_args(p.parse_args(argv))
    yaml_file = tmp_path / "c.yaml"
    yaml_file.write_text("".join(f"{k}: {v}\n" for k, v in given.items()))
    from_yaml = config_from_args(p.parse_args(["simulate", "--out", "x.nc", "--config", str(yaml_file)]))
    assert cfg == from_yaml
    for k, v in given.items():
        assert str(getattr(cfg, k)) == v or float(getattr(cfg, k)) == float(v), k
    help_text = " ".join(fvk("simulate", "--help").stdout.split())
    for name, f in RunConfig.declared().items():
        assert RunConfig.flag(name) in help_text
        assert " ".join(f.metadata["help"].split())[:40] in help_text, name


def test_runconfig_validates_on_construction():
    from fvk import ConfigError, RunConfig

    with pytest.raises(ConfigError, match="--K"):
        RunConfig(K=0)
    with pytest.raises(ConfigError, match="--scene: must be 'full' or 'linear'"):
        RunConfig(scene="cubic")
    with pytest.raises(ConfigError, match="--n-max: only applies to --cutoff disk"):
        RunConfig(n_max=3.0)
    with pytest.raises(ConfigError, match="did you mean 'grid_M'"):
        RunConfig.from_options({"M": 40})
    with pytest.raises(ConfigError, match=r"would alias \(--product aliased allows it, for studies\)"):
        RunConfig(K=4, grid_M=12)
    with pytest.raises(ConfigError, match=r"cannot hold the lattice \(need M >= 2K\+2 = 10\)$"):
        RunConfig(K=4, grid_M=8, product="aliased")         # no hint where aliasing would not help


def test_theory_uses_the_same_checks(tmp_path):
    r = fvk("theory", "--K", "4", "--g", "0.1", "--n-max", "3", "--out", str(tmp_path / "t.nc"))
    assert r.returncode == 2 and r.stderr.strip() == ("fvk theory: error: --n-max: only applies to --cutoff disk "
                                                      "(the square's n_max is K*sqrt(2))")
    r = fvk("theory", "--g", "0.1", "--out", str(tmp_path / "t.nc"))
    assert r.returncode == 2 and "--K" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_max_lag_reaches_the_requested_lag(tmp_path):
    """--max-lag sets the largest lag of S_n(t) (the multi-tau rounds it up to its next level, < 2x); without
    it the largest lag is the tenth of the measured time and the run file records no max_lag."""
    from fvk import ConfigError, RunConfig

    base = ["simulate", "--K", "3", "--g", "0.1", "--dt", "1e-3", "--t-total", "2", "--t-burn", "0.2",
            "--realisations", "1", "--no-checkpoint", "--quiet"]
    for extra, lo in (([], 0.18), (["--max-lag", "0.5"], 0.5)):
        out = tmp_path / f"r{len(extra)}.nc"
        assert fvk(*base, *extra, "--out", str(out)).returncode == 0
        with xr.open_dataset(out) as d:
            t_max = float(d.t.max())
            assert lo <= t_max < 2 * lo + 0.015, (extra, t_max)     # + one sample of the top level's step
            assert ("max_lag" in d.attrs) == bool(extra)
    with pytest.raises(ConfigError, match="--max-lag: 5 is longer than the measured time"):
        RunConfig(dt=1e-3, t_total=2, t_burn=0.2, max_lag=5.0)
    with pytest.raises(ConfigError, match="--max-lag: only applies to --observables dynamic"):
        RunConfig(observables="static", max_lag=1.0)


def _subcommands(parser, prefix=""):
    """(name, parser) of every subcommand, nested ones as 'paper ladder'."""
    import argparse

    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sp in a.choices.items():
                yield f"{prefix}{name}", sp
                yield from _subcommands(sp, f"{prefix}{name} ")


def test_every_subcommand_has_a_description_and_every_argument_help():
    """One CLI grammar (issue 37 item 5): `fvk X --help` says what X does and what each argument is."""
    import argparse

    from fvk.cli import build_parser

    for name, sp in _subcommands(build_parser()):
        assert sp.description, f"fvk {name}: no description"
        for act in sp._actions:
            if not isinstance(act, (argparse._HelpAction, argparse._SubParsersAction)):
                assert act.help, f"fvk {name} {act.option_strings or act.dest}: no help"


def test_one_grammar_for_inputs_and_outputs():
    """Issue 37 item 5: an input is an option named by its kind (--run, --runs, --merged, --fits, --pairs ...), the
    output is --out (a file, or the folder of a command that writes several): no subcommand takes files as bare
    positional arguments (but `paper embed`, whose pages are rewritten in place) or names its output otherwise."""
    import argparse

    from fvk.cli import build_parser

    seen = 0
    for name, sp in _subcommands(build_parser()):
        visible = [a for a in sp._actions if a.help != argparse.SUPPRESS and not isinstance(
            a, (argparse._HelpAction, argparse._SubParsersAction))]
        positional = [a.dest for a in visible if not a.option_strings]
        assert positional == [] or name == "paper embed", (name, positional)
        names = {o for a in visible for o in a.option_strings}
        assert not names & {"--outdir", "--output", "--output-dir", "-o"}, (name, names)
        seen += 1
    assert seen > 30


def test_the_old_forms_still_work_with_a_warning(tmp_path):
    """The 0.4 forms (`fvk merge RUN.nc ...`, `fvk plot --outdir`) are read until 0.6 with one warning line naming
    the new form; both forms at once, or neither, is one error line."""
    from fvk.cli import files_option, out_option
    import argparse

    ns = argparse.Namespace
    r = fvk("merge", str(tmp_path / "none.nc"), "--out", str(tmp_path / "m.nc"))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 2, r.stderr
    assert lines[0] == ("fvk merge: warning: files as positional arguments (fvk merge F ...) is deprecated and goes "
                        "in fvk 0.6: use fvk merge --runs F ...")
    assert lines[1].startswith("fvk merge: error: --runs") and "none.nc" in lines[1]
    r = fvk("merge", "a.nc", "--runs", "b.nc", "--out", str(tmp_path / "m.nc"))
    assert r.returncode == 2 and r.stderr.strip() == ("fvk merge: error: --runs: give the files after --runs only "
                                                      "(the positional form is deprecated)")
    r = fvk("merge", "--out", str(tmp_path / "m.nc"))
    assert r.returncode == 2 and r.stderr.strip() == "fvk merge: error: the following arguments are required: --runs"
    assert files_option(ns(runs=["a"], runs_positional=[]), "merge", "--runs") == ["a"]
    assert out_option(ns(out=None, outdir_deprecated="d"), "plot", "--outdir") == "d"
    r = fvk("plot", "--merged", "m.nc", "--fits", "f.nc", "--outdir", "d", "--out", "d")
    assert r.returncode == 2 and r.stderr.strip() == "fvk plot: error: --out: --outdir is its deprecated name: give --out only"
    r = fvk("plot", "--merged", str(tmp_path / "m.nc"), "--fits", "f.nc", "--outdir", str(tmp_path / "d"))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and lines[0] == ("fvk plot: warning: --outdir is deprecated and goes in fvk 0.6: use "
                                              "--out") and "no such file" in lines[1], r.stderr
    assert not (tmp_path / "d").exists()


def test_an_existing_output_is_refused_without_force(tmp_path):
    """Running a command again by mistake does not replace a finished result (issue 37 item 5): one line naming
    --force, the file unchanged; with --force it is replaced (simulate, theory; merge/fit/slim/plot share the check)."""
    out = tmp_path / "th.nc"
    assert fvk("theory", "--K", "3", "--g", "0.1", "--out", str(out)).returncode == 0
    before = out.read_bytes()
    r = fvk("theory", "--K", "3", "--g", "0.2", "--out", str(out))
    assert r.returncode == 2 and r.stderr.strip() == f"fvk theory: error: --out: {out} exists; pass --force to replace it"
    assert out.read_bytes() == before
    assert fvk("theory", "--K", "3", "--g", "0.2", "--out", str(out), "--force").returncode == 0
    assert out.read_bytes() != before
    run = ["simulate", *TINY, "--quiet", "--no-checkpoint", "--out", str(tmp_path / "r.nc")]
    assert fvk(*run).returncode == 0
    r = fvk(*run)
    assert r.returncode == 2 and "exists; pass --force" in r.stderr
    assert fvk(*run, "--force").returncode == 0
