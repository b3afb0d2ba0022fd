"""fvk merge refuses what would reach the fits wrongly, one line naming the file (issue 38 items 5 and 12): a real NaN
written into a run file with netCDF4 (a shell average, a per-mode field on the lattice), one (g, seed) given twice.
A disk lattice's NaN off the lattice is not a fault."""

import shutil

import netCDF4
import numpy as np
import pytest

from inprocess import run_fvk as fvk


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from fvk import RunConfig
    from fvk.run import run

    root = tmp_path_factory.mktemp("runs")
    out = {}
    for cutoff in ("square", "disk"):
        for seed in (0, 1):
            p = root / f"{cutoff}{seed}.nc"
            run(RunConfig(K=3, g=0.1, dt=2e-3, t_total=0.6, t_burn=0.1, seed=seed, cutoff=cutoff), out=str(p),
                progress=False)
            out[(cutoff, seed)] = p
    return out


def damaged(runs, tmp_path, var, index):
    """A copy of the square seed-1 run with ``var`` set to NaN at ``index``, written with netCDF4 itself."""
    p = tmp_path / "damaged.nc"
    shutil.copyfile(runs[("square", 1)], p)
    with netCDF4.Dataset(p, "r+") as nc:
        a = nc[var][:]
        a[index] = np.nan
        nc[var][:] = a
    return p


def test_clean_runs_merge_also_on_a_disk(runs, tmp_path):
    for cutoff in ("square", "disk"):
        rc, _, err = fvk("merge", "--runs", runs[(cutoff, 0)], runs[(cutoff, 1)], "--out", tmp_path / f"{cutoff}.nc")
        assert rc == 0, err


@pytest.mark.parametrize("var,index", [("S", (3, 5)), ("S_plain_mode", (2, 4, 1)), ("S_poisson", (2,))])
def test_a_nan_in_a_run_file_is_refused_naming_file_and_variable(runs, tmp_path, var, index):
    bad = damaged(runs, tmp_path, var, index)
    out = tmp_path / "m.nc"
    rc, _, err = fvk("merge", "--runs", runs[("square", 0)], bad, "--out", out)
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert str(bad) in err and f"{var} holds 1 non-finite" in err
    assert not out.exists()


def test_one_run_given_twice_is_named(runs, tmp_path):
    copy = tmp_path / "copy.nc"
    shutil.copyfile(runs[("square", 1)], copy)
    rc, _, err = fvk("merge", "--runs", runs[("square", 0)], runs[("square", 1)], copy, "--out", tmp_path / "m.nc")
    assert rc == 2 and "are both the run of g = 0.1, seed 1" in err and str(copy) in err


def test_a_sweep_of_one_seed_is_refused_by_fit(runs, tmp_path):
    """One seed gives no jackknife: fvk fit says so in one line instead of writing NaN errors (issue 38 item 7)."""
    m, th = tmp_path / "m.nc", tmp_path / "th.nc"
    assert fvk("merge", "--runs", runs[("square", 0)], "--out", m)[0] == 0
    assert fvk("theory", "--K", 3, "--g", 0.1, "--out", th)[0] == 0
    rc, _, err = fvk("fit", "--merged", m, "--theory", th, "--out", tmp_path / "g.nc")
    assert rc == 2 and "1 seed" in err and "at least 2" in err and not (tmp_path / "g.nc").exists()


@pytest.mark.parametrize("text,words", [("seeds: 3.0", "not an integer: 3.0"), ("seeds: abc", "not an integer: 'abc'"),
                                        ("g: zero", "config g: not a list of numbers"),
                                        ("seeds: [1, -2]", "must be >= 0")])
def test_status_with_a_bad_config_value_is_one_line(tmp_path, text, words):
    """fvk status reads the sweep's grid as the workflow does (fvk.sweep.layout): one line, exit 2 (issue 38 item
    11; before: TypeError/ValueError tracebacks)."""
    f = tmp_path / "c.yaml"
    key = text.split(":")[0]
    base = {"g": "[0, 0.1]", "seeds": "2"}
    f.write_text("".join(f"{k}: {v}\n" for k, v in base.items() if k != key) + text + "\n")
    rc, out, err = fvk("status", "--configfile", f, "--results", tmp_path / "r")
    assert rc == 2 and len(err.strip().splitlines()) == 1 and words in err, err
    assert not (tmp_path / "r").exists()


def test_run_files_combine_with_xarray_alone(runs):
    """Each run file carries g and seed as scalar coordinates (CF units and long names), so xarray labels a set of
    run files by itself: open_mfdataset with the runs' labels made dimensions gives S(g, seed, n, t), equal to each
    file's own S (issue 37 item 6)."""
    import xarray as xr

    paths = [str(runs[("square", s)]) for s in (0, 1)]
    with xr.open_dataset(paths[1]) as one:
        assert float(one.g) == 0.1 and int(one.seed) == 1 and one.seed.attrs["units"] == "1"
        S1 = one.S.values
    with xr.open_mfdataset(paths, combine="by_coords", preprocess=lambda d: d.expand_dims(["g", "seed"])) as m:
        assert m.S.dims == ("g", "seed", "n", "t") and list(m.seed.values) == [0, 1]
        np.testing.assert_array_equal(m.S.sel(g=0.1, seed=1).values, S1)
