"""SCE theory: FFT solver against dense sums, limits, symmetry, asymptotics, CLI."""

import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from oracles import sce_rhs_dense

from fvk.theory import sce


@pytest.mark.parametrize("K, g, cutoff", [(3, 0.0, "square"), (4, 0.1, "square"), (5, 1.0, "square"),
                                          (4, 0.01, "disk"), (6, 0.1, "disk")])
def test_fft_solver_equals_dense(K, g, cutoff):
    a = sce.solve(K, g, cutoff)
    b = sce.solve_dense(K, g, cutoff)
    assert np.nanmax(np.abs(a.values / b.gamma - 1)) < 1e-10
    # and the fixed point satisfies the equation written out independently (tests/oracles.py)
    r = sce_rhs_dense(a.values, K, g, cutoff)
    assert np.nanmax(np.abs(r / a.values - 1)) < 1e-10


def test_fft_rhs_equals_dense_rhs_at_moderate_K():
    K = 16
    g0 = sce.initial_guess(K, 0.1)
    a, b = sce.rhs(g0, K, 0.1), sce.rhs_dense(g0, K, 0.1)
    assert np.nanmax(np.abs(a / b - 1)) < 1e-12


def test_layout_and_nan():
    K = 4
    gam = sce.solve(K, 0.1, "disk", n_max=3.5)
    assert gam.dims == ("nx", "ny") and list(gam.nx.values) == list(range(-K, K + 1))
    assert np.isnan(gam.sel(nx=0, ny=0)) and np.isnan(gam.sel(nx=4, ny=4))
    assert np.isfinite(gam.sel(nx=3, ny=1))


@pytest.mark.parametrize("g", [0.0, 0.1, 1.0])
def test_gamma_at_least_bare(g):
    K = 8
    gam = sce.solve(K, g).values
    r = np.arange(-K, K + 1)
    n4 = (r[:, None] ** 2 + r[None, :] ** 2).astype(float) ** 2
    ok = np.isfinite(gam)
    assert np.all(gam[ok] >= g * n4[ok])


def test_large_g_limit():
    K = 6
    r = np.arange(-K, K + 1)
    n4 = (r[:, None] ** 2 + r[None, :] ** 2).astype(float) ** 2
    for g, bound in [(1e3, 1e-2), (1e6, 1e-5)]:
        gam = sce.solve(K, g).values
        assert np.nanmax(np.abs(gam / (g * n4) - 1)) < bound


@pytest.mark.parametrize("cutoff", ["square", "disk"])
def test_lattice_symmetry(cutoff):
    gam = sce.solve(7, 0.1, cutoff).values
    for t in (gam.T, gam[::-1, :], gam[:, ::-1], np.rot90(gam)):
        assert np.allclose(t, gam, rtol=1e-12, equal_nan=True)


def test_converges_in_few_iterations():
    for g in (0.0, 0.1, 1.0):
        assert sce.solve(10, g).attrs["iterations"] <= 80


def test_asymptotic_and_fit():
    K = 20
    gam = sce.solve(K, 0.1, "disk")
    n, gs, counts = sce.shell_average(gam.values, K)
    fit = sce.fit_asymptotic(n, gs, K)
    model = sce.asymptotic(n, K, fit["A"], fit["B"])
    assert np.allclose(model[n >= 1] / gs[n >= 1] - 1, fit["residual"][n >= 1])
    assert fit["rms"] < 0.1
    assert counts.sum() == np.isfinite(gam.values).sum()
    assert sce.A_series(0.0) == 0.137 and sce.B_series(0.0) == -0.265


def test_directional_profiles():
    gam = sce.solve(5, 0.1)
    axis, diag = sce.directional(gam)
    assert float(axis[0]) == float(gam.sel(nx=1, ny=0)) and math.isclose(float(diag.n_diag[0]), math.sqrt(2))


def test_theory_cli(tmp_path):
    out = tmp_path / "th.nc"
    r = subprocess.run([sys.executable, "-m", "fvk.cli", "theory", "--K", "6", "--g", "0.1", "--cutoff", "disk",
                        "--out", str(out)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    ds = xr.open_dataset(out)
    for v in ("gamma", "gamma_shell", "n_modes", "gamma_asym_paper", "gamma_asym_fit", "fit_residual"):
        assert v in ds and "units" in ds[v].attrs
    for a in ("A_fit", "B_fit", "A_paper", "B_paper", "fit_rms_residual"):
        assert a in ds.attrs
    bad = subprocess.run([sys.executable, "-m", "fvk.cli", "theory", "--K", "6", "--g", "-1", "--out", str(out)],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--g" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_fitted_A_B_reproduce_paper_series_at_small_g():
    """The paper's A(0) = 0.137, B(0) = −0.265 came from the same equation in the continuum;
    the disk-lattice fit must land near them (|ΔA| < 0.02, |ΔB| < 0.05), with a few % residuals."""
    K = 20
    gam = sce.solve(K, 0.0, "disk", n_max=20.0)
    n, gs, _ = sce.shell_average(gam.values, K)
    fit = sce.fit_asymptotic(n, gs, 20.0)
    assert abs(fit["A"] - sce.A_series(0)) < 0.02 and abs(fit["B"] - sce.B_series(0)) < 0.05
    assert fit["rms"] < 0.03
