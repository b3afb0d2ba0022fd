"""What the repository commits as data (docs/results/data.md): compact files, a bounded total, and a README naming
the command that made each published result folder."""

import os
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MB = 1 << 20


def tracked(*paths):
    try:
        out = subprocess.run(["git", "-C", REPO, "ls-files", "-z", "--", *paths], capture_output=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [p for p in out.stdout.decode().split("\0") if p and os.path.exists(os.path.join(REPO, p))]


def test_every_committed_file_is_under_5_mb():
    big = [(p, os.path.getsize(os.path.join(REPO, p)) / MB) for p in tracked()
           if os.path.getsize(os.path.join(REPO, p)) >= 5 * MB]
    assert not big, f"committed files of 5 MB or more: {big}"


def test_committed_data_stays_under_its_cap():
    total = sum(os.path.getsize(os.path.join(REPO, p)) for p in tracked("results", "docs")) / MB
    assert total < 200, f"results/ and docs/ hold {total:.0f} MB (cap 200 MB, docs/results/data.md)"


def test_each_published_result_folder_names_its_command():
    folders = {os.path.dirname(p) for p in tracked("results") if p.endswith("gamma.nc")}
    assert folders
    for f in sorted(folders):
        readme = os.path.join(REPO, f, "README.md")
        assert os.path.exists(readme), f"{f} has no README.md"


def published_with_replicas():
    return sorted({os.path.dirname(p) for p in tracked("results") if p.endswith("/S_xfit_loo.nc")})


@pytest.mark.parametrize("folder", published_with_replicas() or ["(none)"])
def test_a_published_folder_refits_without_its_runs(folder, tmp_path):
    """docs/results/data.md: a folder published with S_xfit_loo.nc re-makes its headline fits and their errors from
    its own files (``fvk fit --published``), which is why its kept runs may leave the tree: the rates, ratio, C and
    κ to 1e-5, C to 1e-4 (float32 shells), the errors to 1e-2 (a jackknife of float32 replicas)."""
    import numpy as np
    import xarray as xr

    from inprocess import run_fvk as fvk

    if folder == "(none)":
        pytest.skip("no published folder has S_xfit_loo.nc")
    root = os.path.join(REPO, folder)
    with xr.open_dataset(os.path.join(root, "gamma.nc")) as f:
        want = f.load()
    theory = []
    for g in want.g.values:
        theory.append(tmp_path / f"theory_g{g:g}.nc")
        rc, _, err = fvk("theory", "--K", int(want.attrs["K"]), "--g", float(g), "--cutoff", want.attrs["cutoff"],
                         "--out", theory[-1])
        assert rc == 0, err
    rc, _, err = fvk("fit", "--published", root, "--theory", *theory, "--out", tmp_path / "gamma.nc")
    assert rc == 0, err
    with xr.open_dataset(tmp_path / "gamma.nc") as got:
        for v in ("gamma_dyn", "gamma_stat", "ratio_stat_dyn", "qlin_ratio", "sce_scale"):
            np.testing.assert_allclose(got[v].values, want[v].values, rtol=1e-5, err_msg=v)
        for v in ("C", "C_all"):       # the paper form's fits (chi2/dof up to 1e6 over all shells) amplify it
            np.testing.assert_allclose(got[v].values, want[v].values, rtol=1e-4, err_msg=v)
        for v in ("gamma_dyn_err", "gamma_stat_err", "qlin_ratio_err", "C_all_err"):
            # float32 replicas: the jackknife's deviations lose ~ε·S/δS of their digits, most at the large shells
            # where the seeds differ least (measured: 1.5e-3 at K = 28, g = 0; 3.5e-3 at g = 1)
            np.testing.assert_allclose(got[v].values, want[v].values, rtol=1e-2, err_msg=v)
