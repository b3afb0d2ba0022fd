"""fvk investigate: each investigation's computation against an oracle it must meet (an exact exponential, an exact
linear relation, identical inputs), and each command run — on the committed data, or on a lattice small enough for
seconds — through the command line."""

import numpy as np
import pytest
import xarray as xr
from inprocess import run_fvk

from fvk.investigations import aliasing, cross_mode_controls, drift_rate, early_transient, regressed_controls
from fvk.investigations import single_precision, top_shells

DOCS = "docs/investigations"


def _exponential(n, rates, t):
    """S (n, t) of stationary OU modes: S(0) = n²/(2Γ) (so Γ^stat = Γ), decaying at Γ."""
    return (n**2 / (2 * rates))[:, None] * np.exp(-rates[:, None] * t[None])


def test_rates_of_an_exact_exponential():
    """top-shells, early-transient: for S = n²/(2Γ) e^{−Γt} every rate is Γ — Γ^stat, the fitted Γ^dyn, the local
    rate at every lag and the mean rate over (0, t)."""
    t = np.arange(200) * 1e-3
    n, rates = np.array([1.0, 2.0, 3.0]), np.array([5.0, 20.0, 45.0])
    S = _exponential(n, rates, t)
    r = top_shells.rates(t, n, S)
    np.testing.assert_allclose(r[:, 1], rates, rtol=1e-12)
    np.testing.assert_allclose(r[:, 2], rates, rtol=1e-9)
    np.testing.assert_allclose(r[:, 3:], 1.0, rtol=1e-9)
    local, lags = early_transient.local_rates(t, n, S, steps=(1, 2, 5, 10))
    assert lags == [1, 2, 5, 10]
    np.testing.assert_allclose(local, 1.0, rtol=1e-9)
    np.testing.assert_allclose(early_transient.mean_rates(t, n, S, [1e-3, 5e-3, 2e-2]), 1.0, rtol=1e-9)


def test_drift_rates_of_an_exact_drift():
    """drift-rate: with D = −Γ C exactly (the linear scene's drift, sample by sample) Γ_ratio and Γ_quad are Γ for every
    seed, whatever the amplitudes; a window too short for a fit is NaN."""
    rng = np.random.default_rng(3)
    t = np.arange(100) * 1e-3
    rates = np.array([10.0, 30.0, 3000.0])                       # the last mode decays within one lag: no window
    C = rng.uniform(0.5, 2.0, (5, 1, 3)) * np.exp(-rates[None, None] * t[None, :, None])
    ratio, quad = drift_rate.drift_rates(t, C, -rates[None, None] * C)
    np.testing.assert_allclose(ratio[:, :2], np.broadcast_to(rates[:2], (5, 2)), rtol=1e-12)
    np.testing.assert_allclose(quad[:, :2], np.broadcast_to(rates[:2], (5, 2)), rtol=1e-9)
    assert np.isnan(ratio[:, 2]).all() and np.isnan(quad[:, 2]).all()


def test_cross_fitted_regressions_take_out_an_exact_linear_part():
    """regressed-controls, cross-mode-controls: a response that is a mode's own offset plus an exact linear function of
    the predictors is left with the offset alone (variance 0 over the seeds, the coefficients recovered); a predictor
    independent of the response leaves its variance at 1 within O(p/N) (N = 400: 0.05 is ≳ 10 x that)."""
    rng = np.random.default_rng(5)
    d = rng.normal(size=(12, 4, 2))
    c = np.array([0.7, -1.3])
    mu = rng.normal(size=4)
    adj, cs = regressed_controls.cross_fitted(mu[None] + d @ c, d)
    np.testing.assert_allclose(adj, np.broadcast_to(mu, adj.shape), atol=1e-12)
    np.testing.assert_allclose(cs, np.broadcast_to(c, cs.shape), atol=1e-12)
    X = rng.normal(size=(400, 1))
    y = 2.0 * X[:, 0] + 1e-6 * rng.normal(size=400)
    v, v_adj = cross_mode_controls.loo_ratio(y, X)
    assert v / v_adj > 1e6
    v, v_adj = cross_mode_controls.loo_ratio(rng.normal(size=400), X)
    assert abs(v / v_adj - 1) < 0.05


def test_aliasing_ratios_of_identical_runs_are_one():
    """aliasing: a grid against itself gives ratios of exactly 1 with zero errors, and the same C twice."""
    rng = np.random.default_rng(1)
    t = np.arange(60) * 1e-3
    n = np.array([1.0, np.sqrt(2), 2.0, 3.0, 4.0, 5.0])
    S = np.stack([_exponential(n, 3 * n**2, t) * rng.uniform(0.9, 1.1, (len(n), 1))
                  * (1 + 0.01 * rng.normal(size=t.size)) for _ in range(4)])
    rs, rs_e, rd, rd_e, C, Cb = aliasing.ratios(t, n, 8.0, S, S, A=1.0)
    np.testing.assert_array_equal(rs, 1.0)
    np.testing.assert_array_equal(rd, 1.0)
    assert np.all(rs_e == 0) and np.all(rd_e == 0) and C.C == Cb.C


def test_single_precision_table_against_itself_and_a_scaled_copy():
    """single-precision: the committed double values against themselves differ by 0; against a copy scaled by
    1 + 1e-6 by 1e-6 relatively, in every quantity."""
    double = xr.open_dataset(f"{DOCS}/paper_cv_g0.nc")
    single = double.isel(seed=[0, 1]).copy()
    single.attrs["precision"] = "single"
    rows, seeds, nd = single_precision.table(single, double)
    assert seeds == list(double.seed.values[:2]) and nd == double.sizes["seed"]
    assert all(v == (0.0, 0.0) for _, _, out in rows for v in out.values())
    for q in single_precision.QUANTITIES:
        single[q] = single[q].astype(float) * (1 + 1e-6)
    rows, _, _ = single_precision.table(single, double)
    for _, _, out in rows:
        for sigma, rel in out.values():
            assert sigma > 0 and rel == pytest.approx(1e-6, rel=1e-3)


@pytest.mark.parametrize("argv, words", [
    (["cross-mode-controls"], ["| 0 | 40 | S(0) | total |", "| 0.1 | 40 | Γ^dyn | shells \\|q\\| <= 3 apart |"]),
    (["single-precision", "--from", f"{DOCS}/single_precision_g0.nc"], ["largest |d|/σ over the shells"]),
    (["drift-rate", "table", "--from", f"{DOCS}/drift_rate.nc"], ["| n | k | Γ xfit |"]),
])
def test_committed_data_commands(argv, words):
    rc, out, err = run_fvk("investigate", *argv)
    assert rc == 0, err
    assert all(w in out for w in words), out


def test_short_run_commands_on_a_small_lattice(tmp_path):
    """The investigations that simulate, through the command line on K = 4 in seconds: each prints its table."""
    rc, out, err = run_fvk("investigate", "top-shells", "--K", "4", "--g", "0.1", "--dts", "1e-3", "5e-4", "--R", "2",
                           "--t-meas", "0.2", "--t-burn", "0.05", "--shells", "1", "2")
    assert rc == 0, err
    assert [ln.split()[0] for ln in out.splitlines()[-2:]] == ["1.00", "2.00"], out
    rc, out, err = run_fvk("investigate", "aliasing", "--K", "4", "--grids", "10", "--seeds", "2", "--dt", "1e-3",
                           "--t-total", "0.1", "--t-burn", "0.02", "--g", "0.1")
    assert rc == 0 and "M = 10:" in out and "mean over the window" in out, err + out
    rc, out, err = run_fvk("investigate", "early-transient", "--dt-check", "--K", "4", "--dts", "1e-3", "5e-4",
                           "--t-total", "0.2", "--t-burn", "0.05", "--times", "2e-3", "4e-3", "--shells", "1", "2")
    assert rc == 0 and out.count("|n| = ") == 4, err + out
    runs = tmp_path / "drift"
    rc, out, err = run_fvk("investigate", "drift-rate", "run", "--K", "4", "--seeds", "1-3", "--t-total", "0.004",
                           "--t-burn", "0.001", "--out", runs)
    assert rc == 0 and sorted(p.name for p in runs.iterdir()) == [f"g0.1_s{s}.nc" for s in (1, 2, 3)], err
    rc, out, err = run_fvk("investigate", "drift-rate", "table", "--dir", runs, "--save", tmp_path / "c.nc")
    assert rc == 0 and "| --- |" in out and (tmp_path / "c.nc").exists(), err + out


@pytest.mark.slow
@pytest.mark.parametrize("name", ["early-transient", "regressed-controls"])
def test_kept_run_commands(name):
    """From the committed kept runs of config/paper_long.yaml: one row per shell of the paper's window (24 distinct |n|
    <= n_max/4 = 5√2 at K = 20)."""
    rc, out, err = run_fvk("investigate", name, "--g", "0.1")
    assert rc == 0, err
    rows = [ln for ln in out.splitlines() if ln.startswith("  |n| = ") or (ln[:3] == "| " + ln[2:3] and ln[2].isdigit())]
    assert len(rows) == 24, out
