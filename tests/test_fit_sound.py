"""The sweep's Γ^dyn and C fits on synthetic data with known answers: the window reached per shell, the
weights, the jackknife error (lags correlated), the window systematic, Student-t intervals and the
small-sample law of the C fit's χ².  Each test has a case that fails when the property is wrong."""

import math

import numpy as np
import pytest

from fvk.sweep import analysis

T = np.concatenate([[0.0], np.geomspace(1e-3, 0.3, 40)])          # multi-tau-like lags ending at 0.3


def _seeds(rates, N, rng, s_rate=0.0, s_amp=0.0, s_lag=0.0, t=T):
    """(seed, shell, t): S = (1 + δ) exp(−Γ(1 + ε) t) (1 + η(t)); ε, δ per seed and shell (correlated over
    all lags), η independent per lag with standard deviation s_lag · e^{Γ t} (noise that grows with lag)."""
    G = np.asarray(rates, float)
    eps = rng.normal(0, s_rate, (N, len(G), 1))
    dlt = rng.normal(0, s_amp, (N, len(G), 1))
    eta = rng.normal(0, 1, (N, len(G), len(t))) * s_lag * np.exp(G[:, None] * t)
    return (1 + dlt) * np.exp(-G[:, None] * (1 + eps) * t) * (1 + eta)


def test_window_reached_is_stated_per_shell():
    """A slow shell (Γ = 1: S(0.3)/S(0) = 0.74) never reaches e^-2: its window ends at the largest lag and
    says it got to 0.74; a fast one (Γ = 20) ends just above e^-2 (the next lag would be below it)."""
    rng = np.random.default_rng(1)
    f = analysis.fit_decay_seeds(T, _seeds([1.0, 20.0], 6, rng, s_rate=0.01))
    assert f.t_end[0] == T[-1]
    assert f.reached[0] == pytest.approx(math.exp(-0.3), rel=0.02)
    assert f.t_end[1] < T[-1]
    assert math.exp(-2) <= f.reached[1] < math.exp(-2) * math.exp(20 * (T[2] / T[1] - 1) * f.t_end[1] + 0.05)
    np.testing.assert_allclose(f.gamma, [1.0, 20.0], rtol=0.03)


def test_weights_follow_the_per_lag_errors():
    """Independent per-lag noise growing with lag (σ of log S ∝ e^{Γt}): over 200 experiments of 8 seeds the
    spread of the weighted fit's Γ matches the optimal weighted least-squares spread (computed from the true
    σ), the unweighted fit's (fit_decay on the same means) the unweighted formula, each within ±20 %
    (4σ: the standard deviation of 200 draws scatters by 5 %); the two formulas differ by 1.34 ×, so a fit
    with equal weights would fail the first band."""
    rng = np.random.default_rng(2)
    G, N, s_lag = 5.0, 8, 0.02
    w, u = [], []
    for _ in range(200):
        S = _seeds([G], N, rng, s_lag=s_lag)
        w.append(analysis.fit_decay_seeds(T, S).gamma[0])
        u.append(analysis.fit_decay(T, S.mean(axis=0))[0])
    sig = s_lag * np.exp(G * T) / math.sqrt(N)                   # all 41 lags are above e^-2 at Γ = 5
    wt = 1 / sig**2
    tc = T - np.sum(wt * T) / wt.sum()
    sd_w = 1 / math.sqrt(np.sum(wt * tc**2))
    tu = T - T.mean()
    sd_u = math.sqrt(np.sum(tu**2 * sig**2)) / np.sum(tu**2)
    assert sd_u > 1.3 * sd_w
    assert 0.8 < np.std(w, ddof=1) / sd_w < 1.2, (np.std(w, ddof=1), sd_w)
    assert 0.8 < np.std(u, ddof=1) / sd_u < 1.2, (np.std(u, ddof=1), sd_u)


@pytest.mark.parametrize("N", [4, 10])
def test_jackknife_error_carries_the_lag_covariance(N):
    """Rate scatter ε per seed moves every lag together.  The jackknife error must match the real spread
    of Γ over 150 experiments: its mean square within ±25 % of the spread's square (the sample variance
    of 150 draws scatters by 12 %, the mean of 150 jackknife variances by less); an error that treated the
    41 lags as independent (the textbook weighted-least-squares error) would be several times too small —
    checked on the same data, so this case fails if the lags were not correlated."""
    rng = np.random.default_rng(3 + N)
    g, e, naive = [], [], []
    for _ in range(150):
        S = _seeds([4.0], N, rng, s_rate=0.03, s_lag=0.002)
        f = analysis.fit_decay_seeds(T, S)
        g.append(f.gamma[0])
        e.append(f.err[0])
        mean = S.mean(axis=0)[0]
        end = np.nonzero(~(mean / mean[0] >= analysis.WINDOW_FLOOR))[0]
        end = end[0] if len(end) else len(T)
        var_log = (S[:, 0, :end].var(axis=0, ddof=1) / N) / mean[:end] ** 2
        var_log[0] = max(var_log[0], 1e-300)
        wt = 1 / var_log
        tc = T[:end] - np.sum(wt * T[:end]) / wt.sum()
        naive.append(1 / math.sqrt(np.sum(wt * tc**2)))
    spread2 = np.var(g, ddof=1)
    assert 0.75 < np.mean(np.square(e)) / spread2 < 1.33, (np.mean(np.square(e)), spread2)
    assert np.mean(np.square(naive)) < 0.2 * spread2


def test_window_systematic_zero_for_an_exponential_and_seen_for_two():
    """A pure exponential without noise: Γ is the same at every floor (systematic at round-off).  A sum of
    two exponentials (rates 2 and 10, weights 0.7 and 0.3): the fitted rate falls as the window grows, so
    Γ(e^-1) > Γ(e^-2) > Γ(e^-3) and the systematic is the larger of the two differences."""
    S1 = np.exp(-8.0 * T)[None, None, :] * np.ones((3, 1, 1))
    f1 = analysis.fit_decay_seeds(T, S1)
    assert f1.gamma[0] == pytest.approx(8.0, rel=1e-9) and f1.syst[0] < 1e-8
    t = np.linspace(0, 1.5, 300)
    S2 = (0.7 * np.exp(-2.0 * t) + 0.3 * np.exp(-10.0 * t))[None, None, :] * np.ones((3, 1, 1))
    f2 = analysis.fit_decay_seeds(t, S2)
    g1, g2, g3 = f2.by_floor[:, 0]
    assert g1 > g2 > g3
    assert f2.syst[0] == pytest.approx(max(g1 - g2, g2 - g3))
    assert f2.syst[0] > 0.05 * g2


def test_t_quantiles():
    """Student's t half-widths (tables: t_0.975 with 9 dof = 2.262, with 3 dof = 3.182; 68.27 % with
    9 dof = 1.059) and NaN below two seeds."""
    assert analysis.t_quantile(10, 0.95) == pytest.approx(2.2622, abs=1e-4)
    assert analysis.t_quantile(4, 0.95) == pytest.approx(3.1824, abs=1e-4)
    assert analysis.t_quantile(10) == pytest.approx(1.0587, abs=1e-3)
    assert math.isnan(analysis.t_quantile(1))


def _form_data(N, rng, C0=0.8, A0=0.14, rel=0.02, K=20):
    from fvk.numerics.lattice import Lattice

    n_max = K * math.sqrt(2)
    n = Lattice(K).shells()[0]
    gam = C0 * n_max**4 * analysis.paper_form(n / n_max, A0)
    samp = gam[None] * (1 + rel * rng.standard_normal((N, len(n))))
    mean = samp.mean(axis=0)
    return n, n_max, mean, samp.std(axis=0, ddof=1) / math.sqrt(N), (N * mean - samp) / (N - 1)


def test_chi2_judged_against_its_small_sample_law():
    """Data that follow the form, errors from 4 seeds: χ²/dof is ~2 under the model (t² with 3 dof has
    mean 3), so the reference median must sit well above 1 (it would be ~0.95 if the reference ignored
    how the errors were made); over 120 experiments the p-values are uniform: P(p < 0.1) within
    0.1 ± 4σ (σ = 0.027).  A form that is wrong by 5 % across the window gives p < 0.01."""
    rng = np.random.default_rng(5)
    ps, nulls = [], []
    for _ in range(120):
        n, n_max, mean, err, reps = _form_data(4, rng)
        f = analysis.fit_paper_form(n, mean, err, n_max, A=0.14, n_upper=n_max / 4, reps=reps, n_ref=800)
        ps.append(f.p_value)
        nulls.append(f.chi2_null)
    assert np.median(nulls) > 1.6
    assert abs(np.mean(np.array(ps) < 0.1) - 0.1) < 4 * math.sqrt(0.09 / 120)
    n, n_max, mean, err, reps = _form_data(4, rng)
    tilt = 1 + 0.05 * np.where(np.arange(len(n)) % 2 == 0, 1, -1)
    bad = analysis.fit_paper_form(n, mean * tilt, err, n_max, A=0.14, n_upper=n_max / 4, reps=reps * tilt)
    assert bad.p_value < 0.01


def test_free_A_fit_recovers_A_and_C():
    """A and C both fitted from 10 seeds of 1 % scatter: within 4 jackknife errors of the truth; with A
    fixed at a wrong value (A + 0.2) C moves by many errors (the fit sees A)."""
    rng = np.random.default_rng(6)
    n, n_max, mean, err, reps = _form_data(10, rng, rel=0.01)
    f = analysis.fit_paper_form(n, mean, err, n_max, A=None, n_upper=n_max / 4, reps=reps)
    assert abs(f.A - 0.14) < 4 * f.A_err and abs(f.C - 0.8) < 4 * f.C_err, f
    assert f.dof == f.n_shells - 2
    quick = analysis.fit_paper_form(n, mean, err, n_max, A=None, n_upper=n_max / 4, n_ref=0)
    assert quick.C == f.C and quick.A == f.A and math.isnan(quick.p_value)      # C alone, no reference
    wrong = analysis.fit_paper_form(n, mean, err, n_max, A=0.34, n_upper=n_max / 4, reps=reps)
    assert abs(wrong.C - 0.8) > 10 * wrong.C_err


def test_scale_fit_recovers_kappa_with_its_law():
    """Γ = κ f (f an anisotropic, SCE-like shape) from 10 seeds of 2 % scatter: κ within 4 jackknife errors;
    over 120 experiments the jackknife error matches the spread of κ (ratio within 1 ± 0.3: the spread's own
    sampling error is 1/√240 = 6.5 %, the mean error's ~5 %) and P(p < 0.1) = 0.1 ± 4σ (σ = 0.027).  Fitting
    the paper's shape instead (the anisotropy left out, 5 % between neighbours) gives p < 0.01."""
    rng = np.random.default_rng(11)
    n = np.linspace(1, 7, 24)
    f = n**4 * (1 + 0.05 * np.where(np.arange(24) % 2 == 0, 1, -1))
    ks, errs, ps = [], [], []
    for _ in range(120):
        samp = 0.77 * f[None] * (1 + 0.02 * rng.standard_normal((10, 24)))
        mean = samp.mean(axis=0)
        err = samp.std(axis=0, ddof=1) / math.sqrt(10)
        fit = analysis.fit_scale(mean, err, f, reps=(10 * mean - samp) / 9, n_ref=400)
        ks.append(fit.C)
        errs.append(fit.C_err)
        ps.append(fit.p_value)
    assert abs(ks[0] - 0.77) < 4 * errs[0] and fit.dof == 23 and math.isnan(fit.A)
    assert 0.7 < np.mean(errs) / np.std(ks, ddof=1) < 1.3
    assert abs(np.mean(np.array(ps) < 0.1) - 0.1) < 4 * math.sqrt(0.09 / 120)
    wrong = analysis.fit_scale(mean, err, n**4, reps=(10 * mean - samp) / 9)
    assert wrong.p_value < 0.01


def test_replica_fit_is_the_seed_fit_of_the_mean():
    """fit_decay_replicas on the seed mean and its leave-one-out means is fit_decay_seeds (the jackknife
    variance of the means is the sample variance / N): equal to round-off; with replicas that do not scatter
    like the seeds (log S shrunk to log of the mean by 10 x) and the seeds' weights, Γ stays and the error is
    10 x smaller: the error is the replicas' own."""
    rng = np.random.default_rng(13)
    S = _seeds([2.0, 5.0, 9.0], 8, rng, s_rate=0.03, s_amp=0.02, s_lag=0.01)
    mean = S.mean(axis=0)
    loo = (8 * mean - S) / 7
    a, b = analysis.fit_decay_seeds(T, S), analysis.fit_decay_replicas(T, mean, loo)
    np.testing.assert_allclose(b.gamma, a.gamma, rtol=1e-10)
    np.testing.assert_allclose(b.err, a.err, rtol=1e-10)
    w = mean**2 / (S.var(axis=0, ddof=1) / 8)
    c = analysis.fit_decay_replicas(T, mean, mean * (loo / mean) ** 0.1, weights=w)
    np.testing.assert_allclose(c.gamma, a.gamma, rtol=1e-10)
    np.testing.assert_allclose(c.err, a.err / 10, rtol=1e-8)
