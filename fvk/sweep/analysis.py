"""Fits of the measured structure factor (plain arrays in, plain arrays out).

Decay rate Γ^dyn: a straight-line fit of log S(t) against t over a window chosen from the data: from
t = 0 up to the last lag before S(t)/S(0) first falls below :data:`WINDOW_FLOOR` (e^−2 ≈ 0.135, where
the relative noise of S(t) starts to dominate); at least :data:`MIN_POINTS` lags are needed, else NaN
(modes that decay within a sampling interval).  :func:`fit_decay_seeds` is the sweep's fit: to the seed
mean, weighted by the per-lag errors from the seeds, with jackknife errors, the window reached per shell
and the window systematic (:data:`WINDOW_FLOORS`); :func:`fit_decay` is the plain unweighted fit of one
estimate per row (the studies' per-realisation fits).  Static rate Γ^stat = |n|²/(2 S(0)).  The paper's
form Γ/n_max^4 = C x^4 sqrt(A − ln x): :func:`fit_paper_form`, χ² judged against its small-sample law.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

__all__ = ["fit_decay", "window_end", "fit_decay_seeds", "fit_decay_replicas", "DecayFit", "t_quantile", "paper_form", "fit_paper_form", "FormFit",
           "gamma_stat", "cv_optimal", "poisson_xfit", "internal_xfit", "jackknife_error", "seed_variance", "variance_ratio", "WINDOW_FLOOR",
           "WINDOW_FLOORS", "MIN_POINTS", "PAPER_WINDOW"]

WINDOW_FLOOR = math.exp(-2.0)
MIN_POINTS = 3
#: the paper shows Γ^dyn and fits C over n <= n_max/4 (its Fig. 2)
PAPER_WINDOW = 0.25


def fit_decay(t: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Γ^dyn from S(..., t), unweighted, each row on its own: fits along the last axis; shape S.shape[:-1].  Each
    row's window: the lags before S/S(0) first falls below the floor (:func:`window_end`); the least-squares slope
    of log S over it, in closed form for every row at once."""
    t = np.asarray(t, float)
    S = np.asarray(S, float)
    flat = S.reshape(-1, S.shape[-1])
    with np.errstate(invalid="ignore", divide="ignore"):
        first = flat[:, :1]
        good = np.isfinite(first[:, 0]) & (first[:, 0] > 0)
        below = ~(flat / np.where(good[:, None], first, 1.0) >= WINDOW_FLOOR)
        end = np.where(below.any(axis=1), below.argmax(axis=1), flat.shape[1])
        inside = np.arange(flat.shape[1])[None, :] < end[:, None]
        y = np.where(inside, np.log(np.where(inside, flat, 1.0)), 0.0)
        count = np.maximum(end, 1)
        tc = np.where(inside, t[None, :] - (inside * t[None, :]).sum(axis=1, keepdims=True) / count[:, None], 0.0)
        yc = np.where(inside, y - y.sum(axis=1, keepdims=True) / count[:, None], 0.0)
        slope = (tc * yc).sum(axis=1) / (tc * tc).sum(axis=1)
    out = np.where(good & (end >= MIN_POINTS), -slope, np.nan)
    return out.reshape(S.shape[:-1])


def gamma_stat(n: np.ndarray, S0: np.ndarray) -> np.ndarray:
    """|n|²/(2 S(0)), broadcasting n over the last axis of S0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(n, float) ** 2 / (2 * np.asarray(S0, float))


#: the fit-window floors: the central one (WINDOW_FLOOR) and the two whose spread is the window systematic
WINDOW_FLOORS = (math.exp(-1.0), WINDOW_FLOOR, math.exp(-3.0))


def window_end(ratio, floor):
    """End (exclusive) of the lags before ``ratio`` first falls below ``floor`` (NaN counts as below)."""
    below = np.nonzero(~(ratio >= floor))[0]
    return int(below[0]) if len(below) else len(ratio)


def _wls_rate(t, y, w):
    """−slope of the w-weighted straight-line fit of y (..., lag) on t (lag,)."""
    sw = w.sum()
    tc = t - np.sum(w * t) / sw
    return -np.sum(w * tc * y, axis=-1) / np.sum(w * tc**2)


class DecayFit(NamedTuple):
    """:func:`fit_decay_seeds` per shell: the central fit, its jackknife replicas and error, the window."""
    gamma: np.ndarray           # (shell,) rate of the seed mean, central floor
    err: np.ndarray             # (shell,) jackknife standard error over seeds (NaN with one seed)
    reps: np.ndarray            # (seed, shell) leave-one-seed-out rates (same window and weights)
    by_floor: np.ndarray        # (floor, shell) rates at every floor of ``floors``
    syst: np.ndarray            # (shell,) max |by_floor − gamma|: the window systematic
    t_end: np.ndarray           # (shell,) last lag of the central window
    reached: np.ndarray         # (shell,) S(t_end)/S(0) of the seed mean: how far the window decays
    n_seeds: int


def fit_decay_seeds(t, S, floors=WINDOW_FLOORS, central=WINDOW_FLOOR, loo=None) -> DecayFit:
    """Γ^dyn per shell of one g from its per-seed S (seed, shell, t), fitted to the seed mean.

    Window: the lags from t = 0 up to the last one before S̄(t)/S̄(0) first falls below the floor; where
    the largest lag comes first the window ends there, and ``reached`` (S̄ there / S̄(0)) says how far it
    got.  Fit: straight line to log S̄(t) weighted by 1/var(log S̄(t)), the variance from the seeds
    (unweighted with one seed).  The lags are strongly correlated, which these diagonal weights ignore;
    the error does not: it is the jackknife over seeds (every leave-one-out mean refitted with the same
    window and weights), which carries the covariance between lags, with N − 1 degrees of freedom
    (intervals from Student's t).  The systematic is the largest move of Γ when the floor is any other
    of ``floors`` (e^-1, e^-3 around e^-2).  Shells with fewer than :data:`MIN_POINTS` lags in a window
    get NaN.  ``loo`` (seed, shell, t): the jackknife's replicas where they are not the other seeds' means
    (an estimator whose seeds share coefficients: fvk merge's S_xfit_loo).
    """
    S = np.asarray(S, float)
    N = S.shape[0]
    mean = S.mean(axis=0)
    if loo is None:
        loo = (N * mean[None] - S) / (N - 1) if N > 1 else np.full_like(S, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        if N > 1:
            w_all = mean**2 / (S.var(axis=0, ddof=1) / N)
            w_all = np.where(np.isfinite(w_all) & (w_all > 0), w_all, 0.0)
        else:
            w_all = np.ones_like(mean)
    return fit_decay_replicas(t, mean, loo, floors, central, weights=w_all)


def fit_decay_replicas(t, est, reps, floors=WINDOW_FLOORS, central=WINDOW_FLOOR, weights=None) -> DecayFit:
    """Γ^dyn per shell from an estimate ``est`` (shell, t) and its leave-one-seed-out replicas ``reps``
    (seed, shell, t), as :func:`fit_decay_seeds` does with the seed mean: the window from ``est``, weights
    1/var(log est(t)) with the variance the jackknife's of the replicas (or ``weights``), every replica
    refitted with the same window and weights (its jackknife is the error)."""
    t = np.asarray(t, float)
    mean, loo = np.asarray(est, float), np.asarray(reps, float)
    N = loo.shape[0]
    m = mean.shape[0]
    floors = tuple(floors)
    if central not in floors:
        floors = floors + (central,)
    ic = floors.index(central)
    with np.errstate(invalid="ignore", divide="ignore"):
        if weights is not None:
            w_all = weights
        elif N > 1:
            var = (N - 1) / N * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0)
            w_all = mean**2 / var
            w_all = np.where(np.isfinite(w_all) & (w_all > 0), w_all, 0.0)
        else:
            w_all = np.ones_like(mean)
        log_mean, log_loo = np.log(mean), np.log(loo)
    by_floor = np.full((len(floors), m), np.nan)
    reps_out = np.full((N, m), np.nan)
    t_end = np.full(m, np.nan)
    reached = np.full(m, np.nan)
    for k in range(m):
        if not (np.isfinite(mean[k, 0]) and mean[k, 0] > 0):
            continue
        ratio = mean[k] / mean[k, 0]
        for j, floor in enumerate(floors):
            end = window_end(ratio, floor)
            w = w_all[k, :end]
            if end < MIN_POINTS or np.count_nonzero(w) < MIN_POINTS:
                continue
            by_floor[j, k] = _wls_rate(t[:end], log_mean[k, :end], w)
            if j == ic:
                t_end[k], reached[k] = t[end - 1], ratio[end - 1]
                if N > 1:
                    reps_out[:, k] = _wls_rate(t[:end], log_loo[:, k, :end], w)
    gamma = by_floor[ic]
    with np.errstate(invalid="ignore"):
        syst = nanmax(np.abs(by_floor - gamma[None]), axis=0) if len(floors) > 1 else np.zeros(m)
    syst = np.where(np.isfinite(gamma), syst, np.nan)
    return DecayFit(gamma, jackknife_error(reps_out), reps_out, by_floor, syst, t_end, reached, N)


@functools.lru_cache(maxsize=None)
def t_quantile(n_seeds, level=0.6826894921370859):
    """Half-width factor of a two-sided ``level`` interval from an error with n_seeds − 1 degrees of freedom
    (Student's t; the Gaussian factor 1 at 68 % for infinitely many seeds).  NaN below two seeds."""
    from scipy import stats

    if n_seeds < 2:
        return math.nan
    return float(stats.t.ppf(0.5 + level / 2, n_seeds - 1))


def paper_form(x, A):
    """The paper's shape x^4 sqrt(A − ln x) (NaN where A < ln x)."""
    with np.errstate(invalid="ignore"):
        return x**4 * np.sqrt(A - np.log(x))


class FormFit(NamedTuple):
    """:func:`fit_paper_form`: Γ/n_max^4 = C x^4 sqrt(A − ln x), x = n/n_max, over the selected shells."""
    C: float
    C_err: float                # jackknife over seeds when replicas are given, else 1/sqrt(Σ w f²)
    A: float                    # the given A, or the fitted one
    A_err: float                # 0 for a given A
    chi2: float                 # χ² per degree of freedom with weights 1/err²
    dof: int
    p_value: float              # P(χ² ≥ observed) under the model with errors from n_seeds seeds
    chi2_null: float            # median χ²/dof under the model with errors from n_seeds seeds
    n_shells: int


def _form_lsq(y, w, x, A_grid):
    """Weighted least squares of y (..., shell) by C · paper_form(x, A) for every A of A_grid: returns C and
    the χ² sum, both (..., grid)."""
    f = paper_form(x[None, :], A_grid[:, None])                            # (grid, shell)
    yw = y[..., None, :] * w[..., None, :]
    C = np.sum(yw * f, axis=-1) / np.sum(w[..., None, :] * f**2, axis=-1)
    chi2 = np.sum(w[..., None, :] * (y[..., None, :] - C[..., None] * f) ** 2, axis=-1)
    return C, chi2


def _form_fit(y, w, x, A):
    """(C, A, χ² sum) of one weighted fit; A None: fitted (profile over a grid, refined by Brent)."""
    from scipy.optimize import minimize_scalar

    if A is not None:
        C, chi2 = _form_lsq(y, w, x, np.array([A]))
        return float(C[0]), float(A), float(chi2[0])
    lo = float(np.max(np.log(x)))
    grid = lo + np.geomspace(1e-4, 1e3, 200)
    C, chi2 = _form_lsq(y, w, x, grid)
    j = int(np.nanargmin(chi2))
    a, b = grid[max(j - 1, 0)], grid[min(j + 1, len(grid) - 1)]
    res = minimize_scalar(lambda A: float(_form_lsq(y, w, x, np.array([A]))[1][0]), bounds=(a, b),
                          method="bounded", options={"xatol": 1e-10 * max(1.0, abs(b))})
    Ab = float(res.x)
    C, chi2 = _form_lsq(y, w, x, np.array([Ab]))
    return float(C[0]), Ab, float(chi2[0])


def fit_paper_form(n, gamma, err, n_max, A=None, n_upper=None, reps=None, n_seeds=None,
                   n_ref=2000, seed=0, err_seeds=None) -> FormFit:
    """Weighted fit of the paper's form Γ/n_max^4 = C x^4 sqrt(A − ln x) over the shells n <= ``n_upper``
    (all when None) with a finite Γ and error; A given (the series A(g)) or, when None, fitted with C.

    Errors: the jackknife over seeds when ``reps`` (seed, shell) — the leave-one-seed-out Γ — are given
    (every replica refitted with the same weights, so the covariance between shells counts), else the
    weighted-least-squares error at fixed A (no χ² scaling).  χ²/dof is judged against what it is when the
    errors come from ``n_seeds`` seeds (default: the replicas' count): a Monte Carlo of the fit with every
    shell's n_seeds pseudo-values drawn Gaussian about the fitted curve with the shell's error and that error
    re-estimated from them (shells independent); with four seeds the median χ²/dof is ~2, not 1.  ``p_value``
    is the fraction of ``n_ref`` such fits with a larger χ²; infinite seeds gives the χ² law; ``n_ref = 0``
    skips the reference (p_value and chi2_null NaN) where only C is wanted.

    Weights: 1/err² of the errors as given, or, with ``err_seeds`` (the seeds the errors were estimated from),
    :func:`shell_weights` — below FEW_SEEDS seeds the errors smoothed across the fitted shells first; the χ²
    reference then smooths its re-estimated errors the same way.
    """
    n, y, e = (np.asarray(v, float) for v in (n, gamma, err))
    x = n / n_max
    use = np.isfinite(y) & np.isfinite(e) & (e > 0) & (x > 0)
    if n_upper is not None:
        use &= n <= n_upper * (1 + 1e-12)
    npar = 1 if A is not None else 2
    nan = FormFit(*(math.nan,) * 5, 0, math.nan, math.nan, int(use.sum()))
    if use.sum() < npar:
        return nan
    xs, ys, es = x[use], y[use] / n_max**4, e[use] / n_max**4
    w, radii = _fit_weights(es, n[use], err_seeds)
    C, Af, chi2 = _form_fit(ys, w, xs, A)
    dof = int(use.sum()) - npar
    if reps is not None:
        R = np.asarray(reps, float)[:, use] / n_max**4
        fits = [_form_fit(r, w, xs, A) for r in R if np.all(np.isfinite(r))]
        C_err = float(jackknife_error(np.array([f[0] for f in fits]))) if len(fits) > 1 else math.nan
        A_err = float(jackknife_error(np.array([f[1] for f in fits]))) if (len(fits) > 1 and A is None) else 0.0
        if n_seeds is None:
            n_seeds = R.shape[0]
    else:
        f = paper_form(xs, Af)
        C_err = 1 / math.sqrt(float(np.sum(w * f**2))) if A is not None else math.nan
        A_err = 0.0 if A is not None else math.nan
    p_value, chi2_null = _chi2_law(chi2, dof, n_ref,
                                   lambda: _chi2_reference(C * paper_form(xs, Af), es, xs, A, n_seeds, n_ref, seed,
                                                           w=w, radii=radii))
    return FormFit(C, C_err, Af, A_err, chi2 / dof if dof > 0 else math.nan, dof, p_value, chi2_null,
                   int(use.sum()))


def _fit_weights(err, n, err_seeds):
    """(weights, radii for the χ² reference's smoothing or None) of a fit over shells at radii ``n``."""
    if err_seeds is None:
        return 1 / err**2, None
    return shell_weights(err, n, err_seeds), n


def _chi2_law(chi2, dof, n_ref, reference):
    """(p-value, null median) of the χ² sum ``chi2`` against ``reference()`` (the χ² sums of ``n_ref`` fits to
    model data, :func:`_chi2_reference`), both per degree of freedom; NaN without dof or reference."""
    if dof <= 0 or n_ref <= 0:
        return math.nan, math.nan
    ref = reference() / dof
    return float(np.mean(ref >= chi2 / dof)), float(np.median(ref))


def _chi2_reference(mu, err, x, A, n_seeds, n_ref, seed, shape=None, w=None, radii=None):
    """χ² sums of ``n_ref`` fits to data drawn from the model ``mu`` with errors ``err`` re-estimated from
    ``n_seeds`` pseudo-values per shell (None: errors known, the χ² law, with the fit's weights ``w``, default
    1/err²); with ``radii`` the data are drawn with the fit's smoothed errors 1/sqrt(w) (the errors the smoothing
    takes to be true: drawn with the few-seed ``err`` instead, their scatter about the line inflates the reference's
    χ² and every p-value reads high) and the re-estimated errors are weighted by :func:`shell_weights` at those
    radii, as the fit weighted its own.  The fit is the paper's form at the given ``A`` (None: A fitted too), or
    with ``shape`` the one-parameter fit of a scale times it."""
    rng = np.random.default_rng(seed)
    m = len(mu)
    if radii is not None:
        err = 1 / np.sqrt(w)
    if n_seeds is None:
        y = mu + err * rng.standard_normal((n_ref, m))
        w = np.broadcast_to(1 / err**2 if w is None else w, y.shape)
    else:
        N = int(n_seeds)
        if N < 2:
            return np.full(n_ref, np.nan)
        p = mu[None, :, None] + err[None, :, None] * math.sqrt(N) * rng.standard_normal((n_ref, m, N))
        y = p.mean(axis=-1)
        e = np.sqrt(p.var(axis=-1, ddof=1) / N)
        w = 1 / e**2 if radii is None else shell_weights(e, radii, N)
    if shape is not None:
        return _scale_lsq(y, w, shape)[1]
    if A is not None:
        return _form_lsq(y, w, x, np.array([A]))[1][:, 0]
    lo = float(np.max(np.log(x)))
    return np.nanmin(_form_lsq(y, w, x, lo + np.geomspace(1e-4, 1e3, 200))[1], axis=-1)


def _scale_lsq(y, w, f):
    """Weighted least squares of y (..., shell) by κ f: (κ, χ² sum), both (...)."""
    k = np.sum(w * y * f, axis=-1) / np.sum(w * f**2, axis=-1)
    return k, np.sum(w * (y - k[..., None] * f) ** 2, axis=-1)


def fit_scale(y, err, shape, reps=None, n_seeds=None, n_ref=2000, seed=0, err_seeds=None, n=None) -> FormFit:
    """Weighted one-parameter fit y = κ · shape over the shells where all three are finite (``err`` > 0):
    e.g. Γ^dyn against the lattice SCE Γ, whose shape carries the lattice's anisotropy.  ``C`` of the result
    is κ (``A`` NaN); its error is the jackknife over the replicas ``reps`` (seed, shell), χ²/dof judged
    against its law with errors from ``n_seeds`` seeds (default the replicas' count), and the weights from
    ``err_seeds`` with the shells' radii ``n``, as in :func:`fit_paper_form`."""
    y, e, f = (np.asarray(v, float) for v in (y, err, shape))
    if err_seeds is not None and n is None:
        raise ValueError("fit_scale: weights from the errors of err_seeds seeds need the shells' radii n")
    use = np.isfinite(y) & np.isfinite(e) & (e > 0) & np.isfinite(f)
    nan = FormFit(*(math.nan,) * 5, 0, math.nan, math.nan, int(use.sum()))
    if not use.any():
        return nan
    ys, es, fs = y[use], e[use], f[use]
    w, radii = _fit_weights(es, None if n is None else np.asarray(n, float)[use], err_seeds)
    k, chi2 = (float(v) for v in _scale_lsq(ys, w, fs))
    dof = int(use.sum()) - 1
    k_err = math.nan
    if reps is not None:
        R = np.asarray(reps, float)[:, use]
        R = R[np.all(np.isfinite(R), axis=1)]
        if len(R) > 1:
            k_err = float(jackknife_error(_scale_lsq(R, w, fs)[0]))
        n_seeds = R.shape[0] if n_seeds is None else n_seeds
    p_value, chi2_null = _chi2_law(chi2, dof, n_ref,
                                   lambda: _chi2_reference(k * fs, es, None, None, n_seeds, n_ref, seed, shape=fs,
                                                           w=w, radii=radii))
    return FormFit(k, k_err, math.nan, 0.0, chi2 / dof if dof > 0 else math.nan, dof, p_value, chi2_null,
                   int(use.sum()))


def cv_optimal(plain, shadow, exact):
    """Control-variate estimate with the optimal β across seeds, and its leave-one-seed-out replicas.

    ``plain``, ``shadow`` : arrays (g, seed, ...) of per-seed S^ξ and S^ζ; ``exact`` : (g, ...) the
    shadow's exact S.  β = Cov(S^ξ, S^ζ)/Var(S^ζ) over seeds, elementwise; the estimate is
    mean(S^ξ) − β (mean(S^ζ) − exact).  Returns (estimate (g, ...), replicas (seed, g, ...), β (g, ...)).
    """
    P, Z, X = (np.asarray(a, float) for a in (plain, shadow, exact))

    def one(p, z):
        pm, zm = p.mean(axis=1), z.mean(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            beta = np.sum((p - pm[:, None]) * (z - zm[:, None]), axis=1) / np.sum((z - zm[:, None]) ** 2, axis=1)
        beta = np.where(np.isfinite(beta), beta, 1.0)
        return pm - beta * (zm - X), beta

    est, beta = one(P, Z)
    N = P.shape[1]
    reps = np.array([one(np.delete(P, k, axis=1), np.delete(Z, k, axis=1))[0] for k in range(N)]) if N > 2 \
        else np.full((N,) + est.shape, np.nan)
    return est, reps, beta


def poisson_xfit(S_poisson, D, S_sce):
    """Per-seed Poisson estimates of S(0) with the control's coefficient set from the *other* seeds' rate.

    ``S_poisson``, ``D`` : (..., seed, k) per-seed S_poisson and its control D (c_n at the SCE rate);
    ``S_sce`` : the shadow's exact S(0) = |n|²/(2Γ_SCE), broadcastable.  The best c_n is that of the chain's
    own rate Γ_n, so the control is rescaled by β = S_(−s)/S_sce ≈ Γ_SCE/Γ_n with S_(−s) the mean S_poisson of
    the other seeds: S_s = A_s + β_s D_s, A_s = S_poisson_s − D_s.  β_s depends on the other seeds alone and
    E[D_s] = 0, so every S_s is unbiased; returns (..., seed, k).  The seed axis is -2 (at least 2 seeds).
    """
    P, D = np.asarray(S_poisson, float), np.asarray(D, float)
    N = P.shape[-2]
    others = (P.sum(axis=-2, keepdims=True) - P) / (N - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        beta = others / np.asarray(S_sce, float)
    beta = np.where(np.isfinite(beta), beta, 1.0)
    return (P - D) + beta * D


def internal_xfit(S_plain, S_cross, S_poisson, t, rate_shadow, n2, S0=None, P0=None, X0=None):
    """Per-seed lag estimates with the internal control tuned to the rate the *other* seeds measure.

    ``S_plain``, ``S_cross`` : (..., seed, k, t) per-seed plain S(t) and X(t) = Re<ξ(t0) conj ζ(t0 + t)>;
    ``S_poisson`` : (..., seed, k) per-seed Poisson S(0); ``t`` : (t,); ``rate_shadow`` : (..., k) or
    broadcastable, the shadow's rate Γ_s; ``n2`` : |n|² (broadcastable to (..., k)).  With Γ = the other
    seeds' static rate n²/(2 S_(−s)) (quasi-linearity makes it the decay rate to ~1 %), the estimate is

        C(t) = S_plain(t) − β(t) (X(t) − e^{−Γ_s t} X₀(t)) + e^{−Γ t} (S_poisson − P₀(t)),
        β(t) = 2Γ_s/(Γ + Γ_s) · (1 − e^{−(Γ + Γ_s) t}) / (1 − e^{−2Γ_s t}),

    β(t) being Cov/Var of the noise the simulation and the shadow integrate over (0, t) when their rates
    are Γ and Γ_s (1 when Γ = Γ_s: the run files' S_internal).  Both controls have mean zero exactly and their
    coefficients do not depend on the seed's own data, so every C is unbiased.  ``S0`` (default S_poisson)
    replaces S_poisson in the last term, e.g. :func:`poisson_xfit`'s S(0), which C(0) then equals.  ``P0``,
    ``X0`` (..., seed, k, t): the zero lags <|ξ(t0)|²> and Re<ξ(t0) conj ζ(t0)> over each lag's own t0 (run
    files' S_plain_zero, S_cross_zero); default the zero lag over all t0, S_plain(0) and X(0).  With them the
    X-control has mean zero from any start, and a start below the stationary S biases C(t)/C(0) only through
    the mismatch of e^{−Γt} and the true decay (docs/methods/model.md §13).
    Returns (..., seed, k, t).
    """
    P, X, Pois = (np.asarray(a, float) for a in (S_plain, S_cross, S_poisson))
    N = Pois.shape[-2]
    others = (Pois.sum(axis=-2, keepdims=True) - Pois) / (N - 1)           # (..., seed, k)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        G = np.asarray(n2, float) / (2 * others)
        Gs = np.broadcast_to(np.asarray(rate_shadow, float), G.shape)
        G = np.where(np.isfinite(G) & (G > 0), G, Gs)
        tt = np.asarray(t, float)
        num = -np.expm1(-(G + Gs)[..., None] * tt)
        den = -np.expm1(-2 * Gs[..., None] * tt)
        beta = np.where(tt > 0, 2 * Gs[..., None] / (G + Gs)[..., None] * num / np.where(den > 0, den, 1.0), 1.0)
        es, et = np.exp(-Gs[..., None] * tt), np.exp(-G[..., None] * tt)
    target = Pois if S0 is None else np.asarray(S0, float)
    P0 = P[..., :1] if P0 is None else np.asarray(P0, float)
    X0 = X[..., :1] if X0 is None else np.asarray(X0, float)
    return P - beta * (X - es * X0) + et * (target[..., None] - P0)


#: below this many seeds an error is itself too uncertain to weight by (fvk fit smooths the window mean's weights,
#: fvk paper continuum pools a lattice's errors, the summary says what its errors are worth)
FEW_SEEDS = 10
#: how a fits file's window mean, C and κ say they took :func:`shell_weights`' smoothed errors (in each variable's
#: comment; the summary reads it there, so that fits made before the smoothing still say what they used)
SMOOTHED_WEIGHTS = "errors smoothed across the window's shells"


def shell_weights(err, n, seeds):
    """Weights 1/err² of shells at radii ``n`` with errors ``err`` (finite, positive; (..., shell): each row its own
    set) for a mean or fit over them.  Below FEW_SEEDS seeds the errors are first smoothed across the shells — a
    straight line in ln err against ln n, least squares over the shells given (three at least) — because one
    shell's error from N seeds is uncertain by ~1/sqrt(2(N − 1)) (41 % at 4 seeds): weights from it favour the
    shells whose few seeds happen to agree, and the jackknife of the weighted mean or fit, with those weights held
    fixed, then under-reads its scatter (at 4 seeds over 50 shells 3.6 x for a mean, 3.2 x for C, 3.9 x for κ:
    tests/test_analysis.py).  The line describes the errors to their own noise (its residual scatter in ln err is
    0.24 at K = 28 with 10 seeds, the 0.24 that 9 dof give).  From FEW_SEEDS seeds on the weights stay 1/err², as
    every published 10-seed fit took them; there the jackknife errors of C and κ still read 0.80 x their scatter
    (smoothed: 1.03; tests/test_analysis.py::test_own_shell_weights_still_under_read_at_ten_seeds).  Their window
    systematics are 9-18 x the statistical errors at K = 20 and 28, where the total barely moves, but 0.3-1.7 x at
    K = 10 and 14."""
    err, n = np.asarray(err, float), np.asarray(n, float)
    if seeds >= FEW_SEEDS or err.shape[-1] < 3:
        return 1 / err**2
    A = np.stack([np.ones_like(n), np.log(n)], axis=1)
    coef = np.linalg.lstsq(A, np.log(err).reshape(-1, n.size).T, rcond=None)[0]
    return np.exp(-2 * (A @ coef)).T.reshape(err.shape)


def nanmax(a, axis):
    """np.nanmax without its warning for an all-NaN slice (a shell that no floor could fit: NaN, as it should be)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmax(a, axis=axis)


def jackknife_error(replicas):
    """Jackknife standard error from leave-one-out replicas along axis 0."""
    import warnings

    r = np.asarray(replicas, float)
    N = r.shape[0]
    if N < 2:
        return np.full(r.shape[1:], np.nan)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)             # all-NaN columns give NaN
        mean = np.nanmean(r, axis=0)
        return np.where(np.all(np.isnan(r), axis=0), np.nan, np.sqrt((N - 1) / N * np.nansum((r - mean) ** 2, axis=0)))


def seed_variance(a):
    """The seed-to-seed variance of ``a`` (seed, mode): per mode (ddof 1, NaN ignored), averaged over the modes."""
    return float(np.nanmean(np.nanvar(a, axis=0, ddof=1)))


def variance_ratio(num, den, level=0.95):
    """(ratio, low, high): the seed-to-seed variance of ``num`` over that of ``den`` (both (seed, mode), the same
    seeds; per-mode variances averaged over the modes), and its ``level`` interval from the jackknife (leave one seed
    out) of the log ratio, Student t with N − 1 dof.  ``num`` and ``den`` may be correlated (an estimator and its
    control-variate version from the same runs): the jackknife keeps the correlation."""
    num, den = np.asarray(num, float), np.asarray(den, float)
    N = num.shape[0]
    if N < 3:
        raise ValueError(f"variance_ratio: {N} seeds; need >= 3")
    log = lambda keep: math.log(seed_variance(num[keep]) / seed_variance(den[keep]))
    full = log(slice(None))
    half = t_quantile(N, level) * float(jackknife_error(np.array([log(np.delete(np.arange(N), s)) for s in range(N)])))
    return math.exp(full), math.exp(full - half), math.exp(full + half)
