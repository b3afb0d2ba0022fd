"""The fits at dt -> 0: Γ^dyn, Γ^stat, their ratio, C and κ corrected with a coupled dt pair (``fvk study dtpair`` at
the sweep's K, dt and integrator), the pair's error propagated."""

from __future__ import annotations

import math

import numpy as np

from fvk.sweep import analysis
from fvk.sweep.rates import form_fits, sce_scale_fits, window_mean, window_shells
from fvk.theory import sce


def check_dt_bias(merged, pair, path="--dt-bias"):
    """The pair must be for the sweep's lattice (K, square cutoff), dt and integrator and hold every g of it;
    ValueError (one line) otherwise.  Returns the index in the pair of each of the sweep's g."""
    a, m = pair.attrs, merged.attrs
    want = {"K": int(m["K"]), "integrator": str(m["integrator"])}
    got = {"K": int(a.get("K", -1)), "integrator": str(a.get("integrator"))}
    if got != want or not math.isclose(float(a.get("dt", math.nan)), float(m["dt"]), rel_tol=1e-9):
        raise ValueError(f"{path}: the pair is for K = {got['K']}, {got['integrator']} at dt = {a.get('dt')}; the "
                         f"sweep has K = {want['K']}, {want['integrator']} at dt = {float(m['dt']):.6g}")
    if str(m.get("cutoff", "square")) != "square":
        raise ValueError(f"{path}: the pair's lattice is square, the sweep's cutoff is {m.get('cutoff')}")
    at = [np.flatnonzero(np.isclose(pair["g"].values, g, rtol=0, atol=1e-12)) for g in merged["g"].values]
    missing = [float(g) for g, i in zip(merged["g"].values, at) if not len(i)]
    if missing:
        raise ValueError(f"{path}: the pair has no g = {', '.join(f'{g:g}' for g in missing)}")
    for v in ("S0_bias", "S0_bias_err", "gamma_dyn_bias", "gamma_dyn_bias_err"):
        if v not in pair:
            raise ValueError(f"{path}: not an fvk dt pair (no {v}; fvk study dtpair writes one)")
    if not np.allclose(pair["n"].values, merged["n"].values, rtol=1e-9, atol=0):
        raise ValueError(f"{path}: the pair's shells are not the sweep's")
    return [int(i[0]) for i in at]


#: redraws of the pair's biases that carry their error into C and κ
_DT_DRAWS = 200


def add_dt_correction(ds, merged, r, pair, idx, gsce, n, in_window, n_max, n_upper):
    """The rates at dt → 0: Γ^dyn/(1 + b_D), Γ^stat (1 + b_S) with the pair's relative biases b (fvk study
    dtpair; Γ^stat = n²/(2 S(0)) and S(0) is biased by b_S), every seed replica alike, so the seeds' jackknife
    error is kept; the pair's own error is added in quadrature per shell (to the ratio as if b_S and b_D were
    independent) and carried into C and κ by redrawing the biases (shells independent).  ``idx``: each g's
    index in the pair (:func:`check_dt_bias`)."""
    gs = merged["g"].values
    get = lambda v: pair[v].values[idx]                                  # noqa: E731  (g, n)
    bS, eS, bD, eD = get("S0_bias"), get("S0_bias_err"), get("gamma_dyn_bias"), get("gamma_dyn_bias_err")
    fS, fD = 1 + bS, 1 / (1 + bD)
    r0 = r._replace(dyn=r.dyn * fD, dyn_reps=r.dyn_reps * fD[:, None], by_floor=r.by_floor * fD[:, None],
                    dyn_err=r.dyn_err * fD, stat=r.stat * fS, stat_reps=r.stat_reps * fS[:, None],
                    stat_err=r.stat_err * fS)
    dyn_e = np.hypot(r0.dyn_err, r0.dyn * eD / (1 + bD))
    stat_e = np.hypot(r0.stat_err, r.stat * eS)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = r0.stat / r0.dyn
        ratio_reps = r0.stat_reps / r0.dyn_reps
        ratio_seed = analysis.jackknife_error(np.moveaxis(ratio_reps, 1, 0))
        rel_pair = np.hypot(eS / fS, eD / (1 + bD))                      # the pair's relative error of the ratio
        ratio_e = np.hypot(ratio_seed, ratio * rel_pair)
        syst = analysis.nanmax(np.abs(r0.stat[:, None] / r0.by_floor - ratio[:, None]), axis=1)
    u = {"units": "1"}
    how = (f"corrected to dt -> 0 with the coupled dt pair ({pair.attrs.get('realisations', '?')} realisations, "
           f"order {pair.attrs.get('order', '?')}): error the seeds' jackknife and the pair's in quadrature")
    for key, v, e, what in (("gamma_dyn_dt0", r0.dyn, dyn_e, "gamma_dyn"), ("gamma_stat_dt0", r0.stat, stat_e,
                                                                             "gamma_stat"),
                            ("ratio_stat_dyn_dt0", ratio, ratio_e, "ratio_stat_dyn")):
        ds[key] = (("g", "n"), v, {**u, "long_name": f"{what} at dt -> 0", "comment": how})
        ds[key + "_err"] = (("g", "n"), e, {**u, "long_name": f"error of {key}", "comment": how})
    q = window_mean(ratio, ratio_reps, syst, ratio_e, in_window, n)
    # the window mean's error: the seeds' jackknife (q[1], with the same weights) and the pair's (shells independent)
    pair_q = np.full(len(gs), np.nan)
    for i in range(len(gs)):
        ok = window_shells(ratio[i], ratio_e[i], in_window)
        w = analysis.shell_weights(ratio_e[i, ok], n[ok], ratio_reps.shape[1])
        pair_q[i] = math.sqrt(np.sum((w * ratio[i, ok] * rel_pair[i, ok]) ** 2)) / w.sum()
    ds["qlin_ratio_dt0"] = (("g",), q[0], {**u, "long_name": "qlin_ratio at dt -> 0", "comment": how})
    ds["qlin_ratio_dt0_err"] = (("g",), np.hypot(q[1], pair_q), {**u, "long_name": "error of qlin_ratio_dt0"})
    ds["qlin_ratio_dt0_syst"] = (("g",), q[2], {**u, "long_name": "fit-window systematic of qlin_ratio_dt0"})
    # C and κ as the fit makes them (seed jackknife errors), and the spread of C alone (n_ref = 0: no χ² reference)
    # over redraws of the pair's Γ^dyn biases
    rng = np.random.default_rng(0)
    forms = [f for f, _ in form_fits(r0, n, gs, n_max, n_upper)["C"]]
    kappa = [f for f, _ in sce_scale_fits(r0, gsce, in_window, n)]
    spread = np.zeros((2, len(gs)))
    N = r0.n_seeds
    for i, g in enumerate(gs):
        A = sce.A_series(float(g))
        c_of = lambda y: (analysis.fit_paper_form(n, y, r0.dyn_err[i], n_max, A=A, n_upper=n_upper,  # noqa: E731
                                                  n_ref=0, err_seeds=N).C,
                          analysis.fit_scale(y[in_window], r0.dyn_err[i, in_window], gsce[i, in_window], n_ref=0,
                                             err_seeds=N, n=n[in_window]).C)
        draws = np.array([c_of(r.dyn[i] / (1 + bD[i] + eD[i] * rng.standard_normal(len(n))))
                          for _ in range(_DT_DRAWS)])
        spread[:, i] = np.std(draws, axis=0)
    for key, fits, sp, what in (("C_dt0", forms, spread[0], "C"), ("sce_scale_dt0", kappa, spread[1], "sce_scale")):
        ds[key] = (("g",), np.array([f.C for f in fits]), {**u, "long_name": f"{what} at dt -> 0", "comment": how})
        ds[key + "_err"] = (("g",), np.hypot([f.C_err for f in fits], sp),
                            {**u, "long_name": f"error of {key}: the seeds' jackknife and the pair's (redrawn)"})
