"""What "Γ^dyn" means (issue 35 item 4): the local decay rate −d ln S_n/dt against t per shell, and Γ^dyn from fits
that start at t = 0, at 10⁻⁴ and at 10⁻³ (the paper saved a state every 10⁻³, so its fits cannot start earlier).

    fvk paper local-rate [--shells results/paper/S.nc] [--fits results/paper/gamma.nc]        (seconds)

From a published shells file (the headline estimate per seed, ``S_xfit``) and its fits (Γ^stat = n²/(2 S(0))):

* the local rate between consecutive lags, −Δ ln S̄/Δt of the seed mean, over Γ^stat, at the lags nearest
  t = 10⁻⁵, 10⁻⁴, 10⁻³, 10⁻² and 10⁻¹ (it starts at 1 by the identity dS/dt(0) = −n²/2 for this noise, and where it
  settles is the long-time rate);
* per start t0 the fit of fvk fit's window rule applied from t0 on (:func:`fvk.sweep.analysis.fit_decay_seeds`:
  the window ends where S̄(t)/S̄(t0) first falls below e⁻²), and the error-weighted mean of Γ^stat/Γ^dyn over
  n ≤ n_max/4 (the paper's window) with its jackknife error over seeds.

Errors are jackknife standard errors over the N seeds (N − 1 degrees of freedom) of plain leave-one-out means of the
published S_xfit (the published file keeps no S_xfit_loo; at 10 seeds the two give the same errors within 5 %,
docs/results/k-ladder.md).  A fit start past a shell's decay (fewer than fvk's minimum of lags in its window) is NaN.
"""

from __future__ import annotations

import math

import numpy as np

from fvk.paper import FITS, PaperError

STARTS = (0.0, 1e-4, 1e-3)
LOCAL_AT = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1)
SHOW_SHELLS = (1.0, 2.0, 3.0, 5.0)


#: the local rate is shown while S̄(t)/S̄(0) is above this (e⁻³, the fits' lowest window floor): later it is noise
LOCAL_FLOOR = math.exp(-3)


def local_rates(t, S):
    """(midpoints, −Δ ln S/Δt) between consecutive lags of S (..., t), lags on the last axis; NaN where S has fallen
    below LOCAL_FLOOR of S(0) at either end of the step."""
    t = np.asarray(t, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = -np.diff(np.log(S), axis=-1) / np.diff(t)
        low = S / S[..., :1] < LOCAL_FLOOR
    return 0.5 * (t[1:] + t[:-1]), np.where(low[..., 1:] | low[..., :-1], np.nan, rate)


def loo_means(S):
    """Leave-one-seed-out means of S (seed, ...)."""
    N = S.shape[0]
    return (N * S.mean(axis=0)[None] - S) / (N - 1)


def fit_from(t, S, t0, floor=math.exp(-2.0)):
    """Γ^dyn per shell of per-seed S (seed, shell, t) fitted from the first lag >= t0 on, the window ending where
    S̄(t)/S̄(t0) first falls below ``floor`` (fvk fit's e⁻² by default): (rates, replicas)."""
    import warnings

    from fvk.sweep.analysis import fit_decay_seeds

    i = int(np.searchsorted(t, t0 - 1e-15))
    with warnings.catch_warnings():              # shells decayed before t0 have no window: NaN, said in the doc
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = fit_decay_seeds(t[i:] - t[i], S[..., i:], floors=(floor,), central=floor)
    return fit.gamma, fit.reps


def window_mean(r, reps, use, n, weighted=True):
    """The mean of ``r`` over the shells ``use`` (radii ``n``) with a finite jackknife error (weights 1/err² of
    those errors as fvk fit's, :func:`fvk.sweep.analysis.shell_weights`, or equal) and every replica's mean with
    the same weights: (mean, replica means); NaN where no shell qualifies."""
    from fvk.sweep.analysis import jackknife_error, shell_weights
    from fvk.sweep.rates import window_shells

    err = jackknife_error(reps)
    ok = window_shells(r, err, use)
    if not ok.any():
        return math.nan, np.full(reps.shape[0], np.nan)
    w = shell_weights(err[ok], n[ok], reps.shape[0]) if weighted else np.ones(int(ok.sum()))
    return float(np.sum(w * r[ok]) / w.sum()), np.sum(w * reps[:, ok], axis=1) / w.sum()


def ratio_mean(gstat, gstat_reps, gdyn, gdyn_reps, use, n):
    """The error-weighted mean of Γ^stat/Γ^dyn over the shells ``use`` (:func:`window_mean`) and its jackknife
    error (every replica averaged with the same weights)."""
    from fvk.sweep.analysis import jackknife_error

    with np.errstate(invalid="ignore", divide="ignore"):
        mean, rep_means = window_mean(gstat / gdyn, gstat_reps / gdyn_reps, use, n)
    return mean, float(jackknife_error(rep_means[:, None])[0]) if math.isfinite(mean) else math.nan


def g_rows(t, n, S, n_max):
    """One g's rows: (the fits' window means per start, the local-rate rows per shown shell)."""
    gstat = n ** 2 / (2 * S.mean(axis=0)[:, 0])
    gstat_reps = n[None] ** 2 / (2 * loo_means(S)[:, :, 0])
    use = n <= n_max / 4 * (1 + 1e-12)
    means = [ratio_mean(gstat, gstat_reps, *fit_from(t, S, t0), use, n) for t0 in STARTS]
    tm, rate = local_rates(t, S.mean(axis=0))
    idx = [int(np.argmin(np.abs(np.log(tm / x)))) for x in LOCAL_AT]
    local = []
    for x in SHOW_SHELLS:
        k = np.flatnonzero(np.isclose(n, x))
        if len(k):
            local.append((x, [rate[k[0], j] / gstat[k[0]] for j in idx]))
    return means, local, tm[idx]


def tables(shells, fits) -> str:
    """The fits' window means per start and the local rates, per g, as Markdown tables."""
    t, n = shells.t.values, shells.n.values
    n_max = float(fits.attrs["n_max"])
    est = "S_xfit" if "S_xfit" in shells else "S"
    seeds = shells.sizes["seed"]
    head = ["| g | Γ^stat/Γ^dyn, n ≤ n_max/4, fit from t = 0 | from 10⁻⁴ | from 10⁻³ (the paper's saving interval) |",
            "| --- | --- | --- | --- |"]
    local = None
    for g in shells.g.values:
        S = shells[est].sel(g=g).transpose("seed", "n", "t").values.astype(float)
        means, loc, at = g_rows(t, n, S, n_max)
        head.append(f"| {float(g):g} | " + " | ".join(f"{m:.4f} ± {e:.4f}" for m, e in means) + " |")
        if local is None:
            local = ["| g | \\|n\\| | " + " | ".join(f"t = {x:.2g}" for x in at) + " |",
                     "| --- | --- | " + " | ".join("---" for _ in at) + " |"]
        local += [f"| {float(g):g} | {x:g} | " + " | ".join("—" if not np.isfinite(v) else f"{v:.3f}" for v in vals)
                  + " |" for x, vals in loc]
    return (f"Fits from each start ({est}, {seeds} seeds; ± jackknife over seeds, {seeds - 1} dof):\n\n"
            + "\n".join(head) + "\n\nThe local rate −d ln S/dt of the seed mean over Γ^stat, at the lags nearest "
            "t (— : S has decayed below e⁻³ of S(0)):\n\n" + "\n".join(local))


def run(a) -> int:
    from fvk.io import open_input

    with open_input(a.shells, "--shells") as s, open_input(a.fits, "--fits", FITS) as f:
        if int(s.attrs["K"]) != int(f.attrs["K"]):
            raise PaperError(f"--shells {a.shells} is K = {s.attrs['K']}, --fits {a.fits} K = {f.attrs['K']}")
        print(tables(s.load(), f))
    return 0
