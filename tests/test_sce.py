"""SCE theory: FFT solver against dense sums, limits, symmetry, asymptotics, CLI."""

import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from oracles import sce_rhs_dense

from fvk.numerics.lattice import Lattice
from fvk.theory import sce


@pytest.mark.parametrize("K, g, cutoff", [(3, 0.0, "square"), (4, 0.1, "square"), (5, 1.0, "square"),
                                          (4, 0.01, "disk"), (6, 0.1, "disk")])
def test_fft_solver_equals_dense(K, g, cutoff):
    lat = Lattice(K, cutoff)
    a = sce.solve(lat, g).gamma
    b = sce.solve_dense(lat, g).gamma
    assert np.nanmax(np.abs(a / b - 1)) < 1e-10
    # and the fixed point satisfies the equation written out independently (tests/oracles.py)
    r = sce_rhs_dense(a, K, g, cutoff)
    assert np.nanmax(np.abs(r / a - 1)) < 1e-10


def test_fft_rhs_equals_dense_rhs_at_moderate_K():
    K = 16
    lat = Lattice(K)
    g0 = sce.initial_guess(lat, 0.1)
    a, b = sce.rhs(g0, lat, 0.1), sce.rhs_dense(g0, lat, 0.1)
    assert np.nanmax(np.abs(a / b - 1)) < 1e-12


def test_layout_and_nan():
    K = 4
    gam = sce.solve(Lattice(K, "disk", n_max=3.5), 0.1).gamma      # centred: gam[K + nx, K + ny]
    assert gam.shape == (2 * K + 1, 2 * K + 1)
    assert np.isnan(gam[K, K]) and np.isnan(gam[K + 4, K + 4])
    assert np.isfinite(gam[K + 3, K + 1])
    assert np.isfinite(gam).sum() == Lattice(K, "disk", n_max=3.5).n_modes


@pytest.mark.parametrize("g", [0.0, 0.1, 1.0])
def test_gamma_at_least_bare(g):
    K = 8
    gam = sce.solve(Lattice(K), g).gamma
    r = np.arange(-K, K + 1)
    n4 = (r[:, None] ** 2 + r[None, :] ** 2).astype(float) ** 2
    ok = np.isfinite(gam)
    assert np.all(gam[ok] >= g * n4[ok])


def test_large_g_limit():
    K = 6
    r = np.arange(-K, K + 1)
    n4 = (r[:, None] ** 2 + r[None, :] ** 2).astype(float) ** 2
    for g, bound in [(1e3, 1e-2), (1e6, 1e-5)]:
        gam = sce.solve(Lattice(K), g).gamma
        assert np.nanmax(np.abs(gam / (g * n4) - 1)) < bound


@pytest.mark.parametrize("cutoff", ["square", "disk"])
def test_lattice_symmetry(cutoff):
    gam = sce.solve(Lattice(7, cutoff), 0.1).gamma
    for t in (gam.T, gam[::-1, :], gam[:, ::-1], np.rot90(gam)):
        assert np.allclose(t, gam, rtol=1e-12, equal_nan=True)


def test_converges_in_few_iterations():
    for g in (0.0, 0.1, 1.0):
        assert sce.solve(Lattice(10), g).iterations <= 80


def test_asymptotic_and_fit():
    K = 20
    lat = Lattice(K, "disk")
    gam = sce.solve(lat, 0.1).gamma
    n, _, counts = lat.shells()
    gs = lat.shell_average_centred(gam)
    fit = sce.fit_asymptotic(n, gs, K)
    assert fit["rms"] < 0.1
    # an oracle for the fit: data made by the paper's formula with known (A, B), and the same formula
    # scaled by 1.02 at the top half of the shells, whose residuals must show it
    A0, B0 = 0.31, -0.22
    exact = sce.asymptotic(n, K, A0, B0)
    known = sce.fit_asymptotic(n, exact, K)
    assert abs(known["A"] - A0) < 1e-6 and abs(known["B"] - B0) < 1e-6 and known["rms"] < 1e-8
    bent = np.where(n > n.max() / 2, 1.02, 1.0) * exact
    assert sce.fit_asymptotic(n, bent, K)["max"] > 2e-3
    assert counts.sum() == np.isfinite(gam).sum()
    # the shell average against a direct one over the centred array
    r = np.arange(-K, K + 1)
    k2 = r[:, None] ** 2 + r[None, :] ** 2
    for s in (0, len(n) // 2, len(n) - 1):
        on = (np.abs(np.sqrt(k2) - n[s]) < 1e-9) & np.isfinite(gam)
        assert math.isclose(gs[s], gam[on].mean(), rel_tol=1e-13)
    assert sce.A_series(0.0) == 0.137 and sce.B_series(0.0) == -0.265


def test_directional_profiles():
    K = 5
    gam = sce.solve(Lattice(K), 0.1).gamma
    n_axis, axis, n_diag, diag = sce.directional(gam)
    assert axis[0] == gam[K + 1, K] and diag[2] == gam[K + 3, K + 3] and math.isclose(n_diag[0], math.sqrt(2))
    assert list(n_axis) == [1, 2, 3, 4, 5]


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
    lat = Lattice(K, "disk", n_max=20.0)
    n = lat.shells()[0]
    gs = lat.shell_average_centred(sce.solve(lat, 0.0).gamma)
    fit = sce.fit_asymptotic(n, gs, 20.0)
    assert abs(fit["A"] - sce.A_series(0)) < 0.02 and abs(fit["B"] - sce.B_series(0)) < 0.05
    assert fit["rms"] < 0.03
