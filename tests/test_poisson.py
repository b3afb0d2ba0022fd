"""The Poisson-equation (internal) control variate of S(0) (docs/methods/model.md §13, fvk.numerics.correlator.Poisson).

Per sampled step k it adds c_n(|ξ_{k+1}|² − |ξ_k|² − 2Re(conj(B_k)σZ_k) − (|σZ_k|² − σ_n²)) to |ξ_k|²; the
added term has mean zero in the stationary law for any scheme and dt, and for the exact OU chain at the rate
behind c_n the sum is the constant |n|²/(2Γ_n) sample by sample.
"""

import numpy as np
import pytest

from fvk import RunConfig
from fvk.run.driver import run
from fvk.run.engine import Ensemble, predicted_dt_max

LINEAR = dict(K=3, g=0.5, dt=2e-3, t_total=1.0, t_burn=0.0, realisations=2, seed=4, scene="linear",
              control_variate="bare")


def _exact(ds):
    k2 = ds.nx.values[:, None] ** 2 + ds.ny.values[None, :] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(k2 > 0, 1.0 / (2 * 0.5 * k2.astype(float)), np.nan)


@pytest.mark.parametrize("integrator", ["eem", "etd2"])
@pytest.mark.parametrize("init", ["flat", "bare"])
def test_linear_scene_poisson_is_exact(integrator, init):
    """Linear scene, c at the scheme's own (bare) rate: every sample's term is |n|²/(2λ), so the estimate
    is exact to round-off (c ~ 1/(2λ dt) amplifies eps |ξ|²: bound 1e-11) whatever the start — a flat
    sheet included, far from stationary, where the plain estimate is off by tens of per cent."""
    ds = run(RunConfig(**LINEAR, integrator=integrator, init=init), progress=False, checkpoint=None)
    exact = _exact(ds)
    np.testing.assert_allclose(ds.S_poisson_mode.values, exact, rtol=1e-11)
    np.testing.assert_allclose(ds.S_mode.values[..., 0], exact, rtol=1e-11)
    assert ds.attrs["poisson_samples"] == int(round(1.0 / 2e-3))
    plain_err = np.nanmax(np.abs(ds.S_plain_mode.values[..., 0] / exact - 1))
    assert plain_err > (0.1 if init == "flat" else 1e-3), plain_err


def test_linear_scene_wrong_c_is_not_exact():
    """Negative control: c 10 % off the chain's rate leaves the sample-to-sample fluctuation in, so the
    previous test's bound fails by orders of magnitude (and the estimate stays unbiased only on average)."""
    cfg = RunConfig(**LINEAR, init="bare")
    ens = Ensemble(cfg, range(cfg.realisations))
    ens.poisson.c *= 1.1
    ens.advance(cfg.n_steps)
    A, D, n = ens.poisson.result()
    est = (A + D) / n
    exact = ens.lat.k2[ens.sel] / (2 * 0.5 * ens.lat.k2[ens.sel].astype(float) ** 2)
    assert np.max(np.abs(est / exact - 1)) > 1e-4


def test_poisson_unbiased_and_smaller_spread():
    """Full scene, 16 seeds from the SCE stationary start: S_poisson − S_plain(0) has mean zero (every
    shell within 4 seed-to-seed standard errors: t with 15 dof, p ≈ 1e-3 per shell), and the variance of
    S_poisson across seeds is smaller than the plain one by > 2 at every shell.  The gain measured at K = 3
    on seeds 0-15 is 4.9-24 x per shell (the shadow's 1.9-16 x); a ratio of two 16-seed variances scatters
    as F(15, 15), whose 1 % quantile is 0.29, so a true gain of ~10 stays above 2.9; a broken estimator
    (c = 0 is the plain one, true ratio 1) exceeds 2 at one shell with p ≈ 0.09, at all nine with ~1e-9."""
    K, g = 3, 0.1
    dt = 0.3 * predicted_dt_max(RunConfig(K=K, g=g))
    pois, plain, internal, plain_t = [], [], [], []
    for seed in range(100, 116):
        ds = run(RunConfig(K=K, g=g, dt=dt, t_total=2.0, t_burn=0.2, realisations=1, seed=seed,
                           control_variate="sce", init="sce"), progress=False, checkpoint=None)
        pois.append(ds.S_poisson.values)
        plain.append(ds.S_plain.values[:, 0])
        np.testing.assert_array_equal(ds.S.values[:, 0], ds.S_poisson.values)
        np.testing.assert_allclose(ds.S_internal.values[:, 0], ds.S_poisson.values, rtol=1e-12)
        # the lags a Γ^dyn fit uses: the shadow's exact S(t)/S(0) >= e^-3 in each shell (NaN elsewhere)
        X = ds.S_shadow_exact.values
        window = np.where(X >= np.exp(-3.0) * X[:, :1], 1.0, np.nan)
        internal.append(ds.S_internal.values * window)
        plain_t.append(ds.S_plain.values * window)
    pois, plain = np.array(pois), np.array(plain)
    d = pois - plain
    z = d.mean(0) / (d.std(0, ddof=1) / np.sqrt(len(d)))
    assert np.all(np.abs(z) < 4), z
    ratio = plain.var(0, ddof=1) / pois.var(0, ddof=1)
    assert np.all(ratio > 2), ratio
    # the lag control: S_internal − S_plain has mean zero at every shell and lag of the fit window (|z| < 4.5
    # for t with 15 dof: p = 4e-4 per point, 273 points strongly correlated along t; max measured 2.4), and is
    # less noisy there (median variance ratio > 2; measured 11 on these seeds, the shadow's 5.7)
    internal, plain_t = np.array(internal), np.array(plain_t)
    d = internal - plain_t
    z = d.mean(0) / (d.std(0, ddof=1) / np.sqrt(len(d)))
    assert np.all(np.abs(z[np.isfinite(z)]) < 4.5), np.nanmax(np.abs(z))
    assert np.nanmedian(plain_t.var(0, ddof=1) / internal.var(0, ddof=1)) > 2


def test_poisson_single_precision_close_to_double():
    """float32 state: the term is formed in float64 from the float32 values; on the same noise the estimate
    agrees with double far below its statistical error of ~1e-2 (measured 1.0e-5 relative, the plain
    estimate's 7e-6: the float32 rounding of ξ, amplified by c ~ 1/(2Γ dt), averages out over the samples)."""
    kw = dict(K=3, g=0.1, dt=1e-3, t_total=0.5, t_burn=0.0, realisations=2, control_variate="sce", init="sce")
    d = run(RunConfig(**kw), progress=False, checkpoint=None)
    s = run(RunConfig(**kw, precision="single"), progress=False, checkpoint=None)
    np.testing.assert_allclose(s.S_poisson.values, d.S_poisson.values, rtol=1e-4)


def test_poisson_xfit_unbiased_and_exact_in_the_linear_limit():
    """fvk.sweep.analysis.poisson_xfit on synthetic per-seed data of the linear chain's structure: the chain
    relaxes at Γ, c_n is set at the SCE rate Γ(1 + ε), so D = (S − A)/(1 + ε) + S b (b: what is not linear)
    and A + D keeps S a ε/(1 + ε) of the amplitude fluctuation a; the SCE's S(0) is S/(1 + ε), so β from the
    other seeds is ≈ 1 + ε and A + β D = S(1 + (1 + ε) b).  With a ~ 0.2, b ~ 0.01, ε = 0.3 the variance
    falls 13 x against β = 1 (asserted > 4: the sample variances of 4000 seeds scatter by ~3 %), and the
    mean over the 4000 seeds is within 4 s.e. of S (unbiased: β does not depend on the seed's own data)."""
    from fvk.sweep.analysis import poisson_xfit

    rng = np.random.default_rng(5)
    N, S, eps = 4000, 2.0, 0.3
    a, b = rng.normal(0, 0.2, N), rng.normal(0, 0.01, N)
    A = S * (1 + a)
    D = (S - A) / (1 + eps) + S * b
    P = A + D
    got = poisson_xfit(P[:, None], D[:, None], S / (1 + eps))[:, 0]
    assert abs(got.mean() - S) < 4 * got.std() / np.sqrt(N)
    assert P.var() / got.var() > 4, (P.var(), got.var())
