"""Fits of the measured structure factor (plain arrays in, plain arrays out).

Decay rate Γ^dyn: a straight-line least-squares fit of log S(t) against t over a window
chosen from the data: from t = 0 up to the last lag before S(t)/S(0) first falls below
:data:`WINDOW_FLOOR` (e^−2 ≈ 0.135, where the relative noise of S(t) starts to dominate);
at least :data:`MIN_POINTS` lags are needed, else NaN (modes that decay within a sampling
interval).  Static rate Γ^stat = |n|²/(2 S(0)).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["fit_decay", "gamma_stat", "fit_C", "cv_optimal", "poisson_xfit", "internal_xfit", "jackknife_error", "WINDOW_FLOOR", "MIN_POINTS",
           "PAPER_WINDOW"]

WINDOW_FLOOR = math.exp(-2.0)
MIN_POINTS = 3
#: the paper shows Γ^dyn and fits C over n <= n_max/4 (its Fig. 2)
PAPER_WINDOW = 0.25


def fit_decay(t: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Γ^dyn from S(..., t): fits along the last axis; shape S.shape[:-1]."""
    t = np.asarray(t, float)
    S = np.asarray(S, float)
    flat = S.reshape(-1, S.shape[-1])
    out = np.full(flat.shape[0], np.nan)
    for i, s in enumerate(flat):
        if not (np.isfinite(s[0]) and s[0] > 0):
            continue
        ratio = s / s[0]
        below = np.nonzero(~(ratio >= WINDOW_FLOOR))[0]          # NaN counts as below
        end = below[0] if len(below) else len(s)
        if end < MIN_POINTS:
            continue
        tt, ls = t[:end], np.log(s[:end])
        slope = np.polyfit(tt, ls, 1)[0]
        out[i] = -slope
    return out.reshape(S.shape[:-1])


def gamma_stat(n: np.ndarray, S0: np.ndarray) -> np.ndarray:
    """|n|²/(2 S(0)), broadcasting n over the last axis of S0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(n, float) ** 2 / (2 * np.asarray(S0, float))


def fit_C(n, gamma, err, n_max, A, n_upper=None):
    """Weighted least squares of Γ/n_max^4 = C (n/n_max)^4 sqrt(A − ln(n/n_max)) over the shells
    n <= ``n_upper`` (all when None).

    Returns (C, C_err, chi2/dof); the error is scaled by sqrt(chi2/dof) when that exceeds 1.
    """
    n, y, e = (np.asarray(v, float) for v in (n, gamma, err))
    x = n / n_max
    with np.errstate(invalid="ignore"):
        f = x**4 * np.sqrt(A - np.log(x))
    yy, ee = y / n_max**4, e / n_max**4
    use = np.isfinite(yy) & np.isfinite(f) & np.isfinite(ee) & (ee > 0)
    if n_upper is not None:
        use &= n <= n_upper * (1 + 1e-12)
    if use.sum() < 1:
        return math.nan, math.nan, math.nan
    w = 1 / ee[use] ** 2
    C = float(np.sum(w * yy[use] * f[use]) / np.sum(w * f[use] ** 2))
    err = 1 / math.sqrt(float(np.sum(w * f[use] ** 2)))
    dof = max(int(use.sum()) - 1, 1)
    chi2 = float(np.sum(w * (yy[use] - C * f[use]) ** 2)) / dof
    return C, err * max(1.0, math.sqrt(chi2)), chi2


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


def internal_xfit(S_plain, S_cross, S_poisson, t, rate_shadow, n2, S0=None):
    """Per-seed lag estimates with the internal control tuned to the rate the *other* seeds measure.

    ``S_plain``, ``S_cross`` : (..., seed, k, t) per-seed plain S(t) and X(t) = Re<ξ(t0) conj ζ(t0 + t)>;
    ``S_poisson`` : (..., seed, k) per-seed Poisson S(0); ``t`` : (t,); ``rate_shadow`` : (..., k) or
    broadcastable, the shadow's rate Γ_s; ``n2`` : |n|² (broadcastable to (..., k)).  With Γ = the other
    seeds' static rate n²/(2 S_(−s)) (quasi-linearity makes it the decay rate to ~1 %), the estimate is

        C(t) = S_plain(t) − β(t) (X(t) − e^{−Γ_s t} X(0)) + e^{−Γ t} (S_poisson − S_plain(0)),
        β(t) = 2Γ_s/(Γ + Γ_s) · (1 − e^{−(Γ + Γ_s) t}) / (1 − e^{−2Γ_s t}),

    β(t) being Cov/Var of the noise the simulation and the shadow integrate over (0, t) when their rates
    are Γ and Γ_s (1 when Γ = Γ_s: the run files' S_internal).  Both controls have mean zero exactly and their
    coefficients do not depend on the seed's own data, so every C is unbiased.  ``S0`` (default S_poisson)
    replaces S_poisson in the last term, e.g. :func:`poisson_xfit`'s S(0), which C(0) then equals.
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
    return P - beta * (X - es * X[..., :1]) + et * (target - P[..., 0])[..., None]


def jackknife_error(replicas):
    """Jackknife standard error from leave-one-out replicas along axis 0."""
    r = np.asarray(replicas, float)
    N = r.shape[0]
    with np.errstate(invalid="ignore"):
        return np.sqrt((N - 1) / N * np.nansum((r - np.nanmean(r, axis=0)) ** 2, axis=0)) if N > 1 \
            else np.full(r.shape[1:], np.nan)
