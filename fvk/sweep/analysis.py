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

__all__ = ["fit_decay", "gamma_stat", "fit_C", "cv_optimal", "jackknife_error", "WINDOW_FLOOR", "MIN_POINTS",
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


def jackknife_error(replicas):
    """Jackknife standard error from leave-one-out replicas along axis 0."""
    r = np.asarray(replicas, float)
    N = r.shape[0]
    with np.errstate(invalid="ignore"):
        return np.sqrt((N - 1) / N * np.nansum((r - np.nanmean(r, axis=0)) ** 2, axis=0)) if N > 1 \
            else np.full(r.shape[1:], np.nan)
