"""Decay rates of a merged sweep per (g, n): Γ^dyn fitted to the seed mean and Γ^stat = n²/(2 S(0)), each with
jackknife replicas over the seeds; the error-weighted window mean; the fits of the paper's form and of κ with their
window systematics.  :func:`fvk.sweep.fit.fit_sweep` assembles them into the fits file."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fvk.sweep import analysis
from fvk.theory import sce


class Rates(NamedTuple):
    dyn: np.ndarray             # (g, n)
    dyn_err: np.ndarray
    dyn_reps: np.ndarray        # (g, seed, n)
    dyn_syst: np.ndarray
    by_floor: np.ndarray        # (g, floor, n)
    t_end: np.ndarray
    reached: np.ndarray
    stat: np.ndarray
    stat_err: np.ndarray
    stat_reps: np.ndarray       # (g, seed, n)
    n_seeds: int


def rates(t, radius, S, loo=None) -> Rates:
    """Γ^dyn (:func:`analysis.fit_decay_seeds`) and Γ^stat of the seed mean of per-seed S (g, seed, shell, t),
    with their leave-one-seed-out replicas (the means of the other seeds, or ``loo`` (g, seed, shell, t)) and
    jackknife errors."""
    fits = [analysis.fit_decay_seeds(t, s, loo=None if loo is None else loo[i]) for i, s in enumerate(S)]
    N = S.shape[1]
    mean0 = S[..., 0].mean(axis=1)
    if loo is not None:
        loo0 = loo[..., 0]
    else:
        loo0 = (N * mean0[:, None] - S[..., 0]) / (N - 1) if N > 1 else np.full(S.shape[:-1], np.nan)
    stat_reps = analysis.gamma_stat(radius, loo0)
    stack = lambda name: np.array([getattr(f, name) for f in fits])          # noqa: E731
    return Rates(stack("gamma"), stack("err"), stack("reps"), stack("syst"), stack("by_floor"), stack("t_end"),
                  stack("reached"), analysis.gamma_stat(radius, mean0),
                  analysis.jackknife_error(np.moveaxis(stat_reps, 1, 0)), stat_reps, N)


def window_mean(ratio, reps, syst, err, use, n):
    """Per g: the error-weighted mean of ``ratio`` (g, n) over the shells ``use`` (weights
    :func:`analysis.shell_weights`: 1/err², the errors smoothed across shells below FEW_SEEDS seeds), its
    jackknife error (the replicas (g, seed, n) averaged with the same weights), its window systematic,
    z = (mean − 1)/err and the count of shells more than 2 (err² + syst²)^½ from 1."""
    G = ratio.shape[0]
    out = np.full((5, G), np.nan)
    for i in range(G):
        ok = window_shells(ratio[i], err[i], use)
        if not ok.any():
            continue
        w = analysis.shell_weights(err[i, ok], n[ok], reps.shape[1])
        mean = float(np.sum(w * ratio[i, ok]) / w.sum())
        e = float(analysis.jackknife_error(reps[i][:, ok] @ w / w.sum()))
        s = float(np.sum(w * syst[i, ok]) / w.sum())
        tot = np.sqrt(err[i, ok] ** 2 + np.nan_to_num(syst[i, ok]) ** 2)
        out[:, i] = mean, e, s, (mean - 1) / e, np.count_nonzero(np.abs(ratio[i, ok] - 1) > 2 * tot)
    return out


def window_shells(ratio, err, use):
    """The shells of ``use`` a window mean counts: a finite ratio with a finite, positive error."""
    return use & np.isfinite(ratio) & np.isfinite(err) & (err > 0)


def fit_with_syst(fit, gamma, err, by_floor, reps):
    """(``fit(gamma, err, reps=reps)``, its window systematic: the largest move of C with Γ^dyn at the other
    floors ``by_floor`` (floor, shell), those fits of C alone, without the χ² reference).  Both weigh the
    shells as :func:`analysis.shell_weights` does for errors from the replicas' seeds (``err_seeds``)."""
    N = np.asarray(reps).shape[0]
    full = fit(gamma, err, reps=reps, err_seeds=N)
    moves = np.abs(np.array([fit(b, err, n_ref=0, err_seeds=N).C for b in by_floor], float) - full.C)
    finite = moves[np.isfinite(moves)]
    return full, float(finite.max()) if finite.size else np.nan      # NaN: no other floor could be fitted


def form_fits(r, n, gs, n_max, n_upper):
    """{C, C_all, C_freeA: [(FormFit, window systematic) per g]} from the rates ``r``."""
    forms = {key: [] for key in ("C", "C_all", "C_freeA")}
    for i, g in enumerate(gs):
        A = sce.A_series(float(g))
        for key, kw in (("C", dict(A=A, n_upper=n_upper)), ("C_all", dict(A=A)),
                        ("C_freeA", dict(A=None, n_upper=n_upper))):
            fit = lambda y, e, kw=kw, **o: analysis.fit_paper_form(n, y, e, n_max, **kw, **o)     # noqa: E731
            forms[key].append(fit_with_syst(fit, r.dyn[i], r.dyn_err[i], r.by_floor[i], r.dyn_reps[i]))
    return forms


def sce_scale_fits(r, gsce, use, n):
    """[(FormFit, window systematic) per g] of Γ^dyn = κ Γ_SCE (the lattice SCE's shape, its anisotropy
    included) over the shells ``use`` of radii ``n``."""
    return [fit_with_syst(lambda y, e, i=i, **o: analysis.fit_scale(y, e, gsce[i, use], n=n[use], **o),
                           r.dyn[i, use], r.dyn_err[i, use], r.by_floor[i][:, use], r.dyn_reps[i][:, use])
            for i in range(r.dyn.shape[0])]
