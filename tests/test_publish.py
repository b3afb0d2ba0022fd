"""``fvk publish``: every path checked before anything is written; a published file is its own kind, which
fit and plot refuse as a merged file (issue 38 items 2 and 9) and `fvk fit --published` re-fits."""

import os

import numpy as np
import pytest
import xarray as xr

from inprocess import run_fvk as fvk


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A finished three-seed sweep folder (runs, merged, theory, fits, a figure, summary) at K = 3."""
    from fvk import RunConfig
    from fvk.run import run
    from fvk.sweep.layout import sweep_paths

    root = tmp_path_factory.mktemp("sweep")
    paths = sweep_paths(str(root))
    runs = []
    for seed in (0, 1, 2):
        p = root / "runs" / f"seed{seed}.nc"
        p.parent.mkdir(exist_ok=True)
        run(RunConfig(K=3, g=0.1, dt=2e-3, t_total=1.0, t_burn=0.1, seed=seed), out=str(p), progress=False)
        runs.append(p)
    os.makedirs(os.path.dirname(paths["merged"]), exist_ok=True)
    assert fvk("merge", "--runs", *runs, "--out", paths["merged"])[0] == 0
    th = root / "theory.nc"
    assert fvk("theory", "--K", 3, "--g", 0.1, "--out", th)[0] == 0
    os.makedirs(os.path.dirname(paths["fits"]), exist_ok=True)
    rc, _, err = fvk("fit", "--merged", paths["merged"], "--theory", th, "--out", paths["fits"])
    assert rc == 0, err
    os.makedirs(paths["figures"], exist_ok=True)
    with open(os.path.join(paths["figures"], "fig1.png"), "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
    with open(paths["summary"], "w") as f:
        f.write("summary\n")
    return root, paths, th


def snapshot(folder):
    """{path: bytes} of every file under ``folder``."""
    out = {}
    for d, _, files in os.walk(folder):
        for f in files:
            with open(os.path.join(d, f), "rb") as fh:
                out[os.path.join(d, f)] = fh.read()
    return out


def test_publish_into_its_own_results_is_refused_and_nothing_changes(sweep):
    root, paths, _ = sweep
    before = snapshot(root)
    for out in (os.path.dirname(paths["merged"]), root, root / "published"):
        rc, _, err = fvk("publish", "--results", root, "--out", out)
        assert rc == 2 and "overlap" in err and len(err.strip().splitlines()) == 1, err
    assert snapshot(root) == before


def test_publish_to_a_file_or_without_figures_writes_nothing(sweep, tmp_path):
    root, paths, _ = sweep
    target = tmp_path / "taken"
    target.write_text("x")
    rc, _, err = fvk("publish", "--results", root, "--out", target)
    assert rc == 2 and "not a folder" in err and target.read_text() == "x"
    bare = tmp_path / "bare"
    os.makedirs(bare / "merged")
    for k in ("merged", "fits"):
        os.makedirs(os.path.dirname(paths[k].replace(str(root), str(bare))), exist_ok=True)
        with open(paths[k], "rb") as src, open(paths[k].replace(str(root), str(bare)), "wb") as dst:
            dst.write(src.read())
    out = tmp_path / "out"
    rc, _, err = fvk("publish", "--results", bare, "--out", out)
    assert rc == 2 and "no figures folder" in err and not (out / "S.nc").exists() and not (out / "gamma.nc").exists()


def test_a_published_file_is_its_own_kind(sweep, tmp_path):
    root, paths, th = sweep
    out = tmp_path / "pub"
    rc, text, err = fvk("publish", "--results", root, "--out", out)
    assert rc == 0, err
    assert f"fvk publish: wrote {out}" in text
    with xr.open_dataset(out / "S.nc") as s:
        assert s.attrs["title"].startswith("fvk published") and "S_xfit" in s
    rc, _, err = fvk("fit", "--merged", out / "S.nc", "--theory", th, "--out", tmp_path / "g.nc")
    assert rc == 2 and "not an fvk sweep: merged file" in err and not (tmp_path / "g.nc").exists()
    # one published before it had its own title is refused by what publish dropped
    old = tmp_path / "old.nc"
    with xr.open_dataset(out / "S.nc") as s:
        s.load().assign_attrs(title="fvk sweep: merged S(g, seed, n, t)").to_netcdf(old)
    rc, _, err = fvk("fit", "--merged", old, "--theory", th, "--out", tmp_path / "g.nc")
    assert rc == 2 and "is a published file" in err


def test_plot_checks_inputs_before_it_makes_its_folder_and_refuses_an_unwritable_one(sweep, tmp_path):
    """fvk plot: a missing input is refused before --outdir is made; an immutable --outdir (chattr +i, as root) is one
    line, exit 2, nothing written (issue 38 item 9; before: a PermissionError traceback)."""
    import shutil
    import subprocess

    root, paths, _ = sweep
    new = tmp_path / "figs"
    rc, _, err = fvk("plot", "--merged", tmp_path / "none.nc", "--fits", paths["fits"], "--out", new)
    assert rc == 2 and "no such file" in err and not new.exists()
    if os.geteuid() != 0 or shutil.which("chattr") is None:
        pytest.skip("needs root and chattr for an unwritable folder")
    locked = tmp_path / "locked"
    locked.mkdir()
    if subprocess.run(["chattr", "+i", str(locked)], capture_output=True).returncode != 0:
        pytest.skip("this filesystem does not support immutable folders")
    try:
        rc, _, err = fvk("plot", "--merged", paths["merged"], "--fits", paths["fits"], "--out", locked)
        assert rc == 2 and len(err.strip().splitlines()) == 1 and "cannot write" in err, err
        assert os.listdir(locked) == []
    finally:
        subprocess.run(["chattr", "-i", str(locked)], capture_output=True)


def test_plot_draws_the_asked_g_in_the_asked_format_and_names_its_data(sweep, tmp_path):
    """fvk plot --g, --format (issue 37 item 8): a g the sweep lacks is one line before anything is made; SVG files
    with every figure stating its lattice, seed count, integrator and dt; a one-line success message."""
    import matplotlib

    from fvk.sweep.plots import FIGURES

    root, paths, _ = sweep
    out = tmp_path / "figs"
    rc, _, err = fvk("plot", "--merged", paths["merged"], "--fits", paths["fits"], "--out", out, "--g", "0.5")
    assert rc == 2 and err.strip() == "fvk plot: error: --g: 0.5 is not a g of this sweep (0.1)", err
    assert not out.exists()
    with matplotlib.rc_context({"svg.fonttype": "none"}):        # text as text, so that the test can read it
        rc, _, err = fvk("plot", "--merged", paths["merged"], "--fits", paths["fits"], "--out", out, "--g", "0.1",
                         "--format", "svg")
    assert rc == 0, err
    made = sorted(p.name for p in out.iterdir())
    assert made and all(p.endswith(".svg") for p in made) and len(made) >= len(FIGURES) - 1   # fig6: per-mode fits
    assert err.strip().splitlines()[-1] == f"fvk plot: wrote {len(made)} figures to {out}"
    for name in made:
        text = (out / name).read_text()
        assert "fvk: K = 3, 3 seeds, eem, dt = 0.002" in text, name


def test_outputs_follow_cf_habits_read_by_cf_xarray(sweep):
    """Issue 37 item 6: every estimate with errors names them in ancillary_variables (what cf_xarray reads), and
    long_names are short (xarray's plot labels), the whole text in description — run, merged and fits files."""
    import cf_xarray  # noqa: F401  (registers the .cf accessor)

    assert cf_xarray.__version__

    from fvk.io import LONG_NAME_MAX

    root, paths, _ = sweep
    with xr.open_dataset(paths["fits"]) as f:
        assert f.cf.get_associated_variable_names("gamma_dyn")["ancillary_variables"] == ["gamma_dyn_err",
                                                                                        "gamma_dyn_syst"]
        assert "ratio_stat_dyn_err" in f.cf.get_associated_variable_names("ratio_stat_dyn")["ancillary_variables"]
    for p in (paths["fits"], paths["merged"], root / "runs" / "seed0.nc"):
        with xr.open_dataset(p) as d:
            for name, v in d.variables.items():
                ln = v.attrs.get("long_name", "")
                assert len(ln) <= LONG_NAME_MAX, (p, name, ln)
                if "description" in v.attrs:
                    assert v.attrs["description"].startswith(ln), (p, name)


def test_published_replicas_rebuild_the_published_errors(sweep, tmp_path):
    """Issue 35 item 6: a published folder holds S_xfit_loo.nc, and fvk fit's errors of Γ^dyn are re-made from the
    published S_xfit and those replicas alone (to float32's precision)."""
    from fvk.sweep.analysis import fit_decay_seeds

    root, paths, _ = sweep
    out = tmp_path / "pub"
    rc, _, err = fvk("publish", "--results", root, "--out", out)
    assert rc == 0, err
    with xr.open_dataset(out / "S.nc") as s, xr.open_dataset(out / "S_xfit_loo.nc") as r, \
            xr.open_dataset(out / "gamma.nc") as f:
        assert f.attrs["estimator"] == "S_xfit" and "S_xfit_loo.nc" in (out / "README.md").read_text()
        S = s.S_xfit.isel(g=0).transpose("seed", "n", "t").values.astype(float)
        loo = r.S_xfit_loo.isel(g=0).transpose("seed", "n", "t").values.astype(float)
        got = fit_decay_seeds(s.t.values, S, loo=loo)
        want = f.gamma_dyn_err.isel(g=0).values
        ok = np.isfinite(want)
        np.testing.assert_allclose(got.err[ok], want[ok], rtol=1e-4)


def test_a_published_folder_refits_to_its_own_fits(sweep, tmp_path):
    """A published folder re-makes its headline fits without the runs (``fvk fit --published``: S_xfit and its
    replicas): the rates, the ratio, C and κ equal the published gamma.nc to float32's precision, their errors to
    1e-3 (a jackknife of float32 replicas: differences of nearly equal numbers); the per-run and plain-estimate fits,
    whose inputs are not published, are absent rather than made up.  A folder that is not published is refused."""
    root, paths, th = sweep
    out = tmp_path / "pub"
    assert fvk("publish", "--results", root, "--out", out)[0] == 0
    rc, _, err = fvk("fit", "--published", out, "--theory", th, "--out", tmp_path / "refit.nc")
    assert rc == 0, err
    with xr.open_dataset(tmp_path / "refit.nc") as a, xr.open_dataset(out / "gamma.nc") as b:
        for v in ("gamma_dyn", "gamma_stat", "ratio_stat_dyn", "qlin_ratio", "C_all", "sce_scale"):
            np.testing.assert_allclose(a[v].values, b[v].values, rtol=1e-5, err_msg=v)
        for v in ("gamma_dyn_err", "gamma_stat_err", "qlin_ratio_err", "C_all_err"):
            np.testing.assert_allclose(a[v].values, b[v].values, rtol=1e-3, err_msg=v)
        assert "gamma_dyn_run" in b and "gamma_dyn_run" not in a and "gamma_dyn_plain" not in a
    for bad in (root, tmp_path / "nothing"):
        rc, _, err = fvk("fit", "--published", bad, "--theory", th, "--out", tmp_path / "x.nc")
        assert rc == 2 and len(err.strip().splitlines()) == 1 and "--published" in err, err
    assert not (tmp_path / "x.nc").exists()
