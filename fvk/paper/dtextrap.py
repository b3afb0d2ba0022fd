"""Quasi-linearity as dt -> 0 (issue 20 item 3): the time-step bias of Gamma_stat/Gamma_dyn per shell at the
production dt, from coupled runs on one Brownian path, and the production ratio extrapolated with it.

    fvk paper dt-extrapolation [--K 20] [--g 0 1] [--R 10] [--t-total 0.4] [--t-burn 0.1]
        [--dt0 1.125e-6] [--levels 2] [--seed 0] [--fits results/paper/gamma.nc] [--out FILE.nc]
    fvk paper dt-extrapolation --combine RUN.nc [RUN.nc ...] [--out FILE.nc]

(docs/investigations/dt_extrapolation.md; the combined three-level ladders are results/studies/dt_order_k20.nc,
the order ``fvk paper budget --dt-order`` reads.)

For each g: R independent realisations (each its own seeded stream) run at dt0 * 2^j, j = 0..levels-1, the
coarse steps' noise built exactly from the fine ones (fvk.studies.ladder, plain estimator, etd2, start in the
SCE law).  The production dt (config/paper.yaml and config/paper_long.yaml, 2.25e-6) is level 1 of the default
ladder.  Per shell the ratio r = Gamma_stat/Gamma_dyn at each level; its bias at the production dt against dt -> 0 is
(r(dt) - r(dt0)) * 2^p/(2^p - 1) with the order p observed from the three levels where resolved (else
etd2's 2), errors paired jackknife over the R realisations.  The production ratio (10 seeds, fvk's weighted
fit, results/paper/gamma.nc) minus that bias is the dt -> 0 ratio; its error adds both in quadrature.
The difference is nearly free of sampling noise, so short runs measure it; it is the bias of these runs' fit
(unweighted, their own window), taken as that of the production fit.  The same pair gives the relative
time-step biases of S(0) and Gamma_dyn themselves (``S0_bias``, ``gamma_dyn_bias``): the error budget's input
(fvk paper budget --dt-bias).
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import xarray as xr

from fvk.paper import PaperError
from fvk.studies.common import jackknife
from fvk.studies.dtpair import level_differences, richardson_factor, window_order
from fvk.studies.ladder import RICHARDSON_ORDERS, ladder

PRODUCTION_DT = 2.25e-6


def ratio_ladder(K, g, dt0, levels, t_total, t_burn, R, progress=True, seed=0):
    """(n, dt, ratio (J, n_sh), ratio_err, bias at level 1 against dt -> 0 (n_sh,), its error, p (n_sh,)).
    Levels above 1 that diverge are dropped (the order is then etd2's 2); levels 0 and 1 must run."""
    res = ladder(K, g, "etd2", dt0, levels, t_total, t_burn, R, progress=progress, init="sce", seed=seed)
    reps = res["reps"]
    if reps[0] is None or reps[1] is None:
        raise PaperError(f"g = {g}: dt0 or 2 dt0 diverged ({res['diverged']})")
    keep = [j for j, r in enumerate(reps) if r is not None]
    if len(keep) < levels:
        print(f"g = {g}: levels {[j for j in range(levels) if j not in keep]} diverged: dropped, order taken as 2",
              file=sys.stderr)
    reps, levels = [reps[j] for j in keep], len(keep)
    res["dt"] = res["dt"][keep]
    tc, S_c = res["common_t"], res["common_S"]
    rr = [r["gamma_stat"] / r["gamma_dyn"] for r in reps]          # [full, leave-one-out...] per level
    val = np.array([jackknife(x)[0] for x in rr])
    err = np.array([jackknife(x)[1] for x in rr])
    p = np.full(val.shape[1], 2.0)
    if levels >= 3:
        with np.errstate(divide="ignore", invalid="ignore"):
            q = (val[2] - val[0]) / (val[1] - val[0]) - 1.0
        lo, hi = RICHARDSON_ORDERS            # an unresolved order: etd2's own (weak order 2)
        p = np.array([math.log2(x) if (x > 0 and lo <= math.log2(x) <= hi) else 2.0 for x in q])
    # the production dt's level L (level 1 where the ladder lacks it): X(dt_L) - X(0) = D_L 2^{Lp}/(2^{Lp} - 1)
    L = int(np.argmin(np.abs(res["dt"] / PRODUCTION_DT - 1))) if np.any(np.isclose(res["dt"], PRODUCTION_DT)) else 1
    f = 2.0**(L * p) / (2.0**(L * p) - 1.0)
    b, be = jackknife(rr[L] - rr[0])                                  # r(dt_L) - r(dt0), paired
    # the relative biases of S(0) and Γ^dyn themselves at the production dt (the error budget's inputs), and every
    # level's relative difference from dt0 (paired), from which combined runs observe the order
    # (those with etd2's nominal weak order 2: a per-shell order from three levels is mostly noise; combine()
    # observes it on the window means)
    rel = {}
    f2 = richardson_factor(L, 2.0)
    for name in RATES:
        D, De = level_differences(reps, name)
        rel[name] = (D[L] * f2, De[L] * f2, D, De)
    rel["S_t"] = (tc, S_c)
    return res["n"], res["dt"], val, err, b * f, be * f, p, rel


#: the per-shell biases a run writes, (value, error) names: the ratio's (absolute) and S(0)'s, Γ^dyn's (relative)
BIASES = (("bias", "bias_err"), ("S0_bias", "S0_bias_err"), ("gamma_dyn_bias", "gamma_dyn_bias_err"),
          ("gamma_dyn_cw_bias", "gamma_dyn_cw_bias_err"))


def _wmean(x, e):
    """Weighted mean (weights 1/e^2) and its error, the shells taken independent."""
    wt = 1 / e**2
    return float(np.sum(wt * x) / wt.sum()), 1 / math.sqrt(wt.sum())


def summarise(ds, K, prod):
    """Print one g's shells n <= n_max/4 of a run's (or combined runs') dataset ``ds`` and add the production
    ratio extrapolated to dt -> 0 (``ratio_dt0``) where the production fits ``prod`` have this g."""
    g = float(ds.g)
    n = ds.n.values
    w = n <= K * math.sqrt(2) / 4 * (1 + 1e-12)
    bias, bias_err = ds.bias.values, ds.bias_err.values
    per_dt = "ratio" in ds
    print("  n     " + ("ratio per dt                     " if per_dt else "") + "bias at dt_1 (dt -> 0)")
    for k in np.flatnonzero(w):
        row = "  ".join(f"{v:.4f}±{e:.4f}" for v, e in zip(ds.ratio.values[:, k], ds.ratio_err.values[:, k])) \
            if per_dt else ""
        print(f"  {n[k]:5.2f}  {row}  {bias[k]:+.5f} ± {bias_err[k]:.5f}")
    mb, mbe = _wmean(bias[w], bias_err[w])
    print(f"  window mean of the bias (weights 1/err^2): {mb:+.5f} ± {mbe:.5f} (errors of the shells taken independent); "
          f"shells with |bias| > 2 err: {int(np.sum(np.abs(bias[w]) > 2 * bias_err[w]))} of {int(w.sum())}")
    if "S0_bias" in ds:
        print("  relative time-step bias at dt_1 (dt -> 0), S(0) | Gamma_dyn, window mean (weights 1/err^2): " + " | ".join(
            "{:+.5f} ± {:.5f}".format(*_wmean(ds[q].values[w], ds[q + "_err"].values[w])) for q in ("S0_bias", "gamma_dyn_bias")))
    if prod is not None and g in prod.g.values and abs(float(prod.attrs["K"]) - K) < 0.5:
        d = prod.sel(g=g)
        r0, e0 = _at(d, n, "ratio_stat_dyn"), np.hypot(_at(d, n, "ratio_stat_dyn_err"), _at(d, n, "ratio_stat_dyn_syst"))
        ext, ext_err = r0 - bias, np.hypot(e0, bias_err)
        ds["ratio_dt0"], ds["ratio_dt0_err"] = ("n", ext), ("n", ext_err)
        m, me = _wmean(ext[w], ext_err[w])
        print(f"  production ratio at dt -> 0, weighted mean over the window: {m:.4f} ± {me:.4f} "
              f"({(m - 1) / me:+.1f} sigma from 1; the shells' window systematics taken independent, which "
              "understates the error)")
        q0, qe = float(d.qlin_ratio), math.hypot(float(d.qlin_ratio_err), float(d.qlin_ratio_syst))
        m2, e2 = q0 - mb, math.hypot(qe, mbe)
        print(f"  production window mean less the bias's: {q0:.4f} ± {qe:.4f} - ({mb:+.4f} ± {mbe:.4f}) = {m2:.4f} ± "
              f"{e2:.4f} ({(m2 - 1) / e2:+.1f} sigma from 1; the production mean's error is stat ± window in "
              "quadrature: README's number)")
        if "gamma_dyn_bias" in ds:
            _rates_at_dt0(ds, d, n, w, K)
    return ds


def _at(d, n, var):
    """The production fits' ``var`` on the shells ``n``."""
    return d[var].reindex(n=n, method="nearest", tolerance=1e-9).values


def _rates_at_dt0(ds, d, n, w, K):
    """The production Γ^dyn, Γ^stat corrected for the pair's relative time-step biases (X(dt → 0) = X(dt)/(1 + b);
    the correction's error in quadrature), and the paper's form (C, series A) and κ = Γ^dyn/Γ^SCE refitted over
    the window from them, beside the same fits of the uncorrected rates (weights as fvk fit's: 1/err², the errors
    smoothed across shells below FEW_SEEDS seeds; WLS errors)."""
    from fvk.sweep import analysis
    from fvk.theory import sce

    at = lambda v: _at(d, n, v)          # noqa: E731
    g = float(ds.g)
    n_max = K * math.sqrt(2)
    out = {}
    for q, b, be in (("dyn", ds.gamma_dyn_bias.values, ds.gamma_dyn_bias_err.values),
                     ("stat", -ds.S0_bias.values / (1 + ds.S0_bias.values), ds.S0_bias_err.values)):
        # Γ^stat = n²/(2 S(0)): its relative bias is 1/(1 + b_S) − 1
        y, e = at(f"gamma_{q}"), at(f"gamma_{q}_err")
        y0 = y / (1 + b)
        out[q] = (y, e, y0, np.hypot(e / (1 + b), y0 * be / (1 + b)), b, be)
    y, e, y0, _, b, be = out["dyn"]
    A, nup = sce.A_series(g), n_max / 4
    sce_g = at("gamma_sce")
    # the same weights (the production errors, as fvk fit's C) at dt and at dt -> 0; the bias's own error by
    # redrawing it (shells independent, 400 draws)
    N = int(d.attrs["seeds"])
    C = lambda v: analysis.fit_paper_form(n, v, e, n_max, A=A, n_upper=nup, n_ref=0, err_seeds=N).C   # noqa: E731
    kap = lambda v: analysis.fit_scale(v[w], e[w], sce_g[w], n_ref=0, err_seeds=N, n=n[w]).C         # noqa: E731
    rng = np.random.default_rng(0)
    draws = [y / (1 + b + be * rng.standard_normal(b.shape)) for _ in range(400)]
    C1, C0, Ce = C(y), C(y0), float(np.std([C(v) for v in draws]))
    k1, k0, ke = kap(y), kap(y0), float(np.std([kap(v) for v in draws]))
    print(f"  C (series A, n <= n_max/4, weights 1/gamma_dyn_err^2) at dt: {C1:.4f}; at dt -> 0: {C0:.4f} ± {Ce:.4f} "
          f"(the bias's error)   kappa = Gamma_dyn/Gamma_SCE at dt: {k1:.4f}; at dt -> 0: {k0:.4f} ± {ke:.4f}")
    for q in ("dyn", "stat"):
        ds[f"gamma_{q}_dt0"], ds[f"gamma_{q}_dt0_err"] = ("n", out[q][2]), ("n", out[q][3])
    ds.attrs.update({"C_dt0": C0, "C_dt0_err": Ce, "C_at_dt": C1, "kappa_dt0": k0, "kappa_dt0_err": ke,
                     "kappa_at_dt": k1})


def combine(paths):
    """Independent runs (other seeds) combined per g and shell: each bias the mean over the runs weighted by their
    realisations (attribute ``realisations``), its error from theirs.  Returns [dataset per g]."""
    runs = [xr.load_dataset(p) for p in paths]
    out = []
    for g in sorted({float(x) for r in runs for x in r.g.values}):
        have = [r.sel(g=g) for r in runs if g in r.g.values]
        R = np.array([float(r.attrs["realisations"]) for r in have])
        n = have[0].n.values
        if any(not np.array_equal(r.n.values, n) for r in have):
            raise PaperError(f"g = {g:g}: the runs have other shells (another K?)")
        ds = xr.Dataset(coords={"n": n, "g": g})
        for v, e in BIASES:
            if all(v in r for r in have):
                ds[v] = ("n", sum(Ri * r[v].values for Ri, r in zip(R, have)) / R.sum())
                ds[e] = ("n", np.sqrt(sum((Ri * r[e].values) ** 2 for Ri, r in zip(R, have))) / R.sum())
        _from_levels(ds, have, R)
        # the realisation-time measured (each realisation's t_total - t_burn, summed): the budget's pair size
        ds["pair_time"] = ((), float(sum(Ri * (float(r.attrs["t_total"]) - float(r.attrs["t_burn"]))
                                         for Ri, r in zip(R, have))), {"long_name": "realisations x measured time"})
        ds["pair_t_burn"] = ((), float(max(float(r.attrs["t_burn"]) for r in have)))
        ds["pair_realisations"] = ((), float(R.sum()))
        ds.attrs.update(realisations=int(R.sum()), runs=", ".join(p for p, r in zip(paths, runs) if g in r.g.values),
                        per_run=", ".join(str(int(x)) for x in R))
        out.append(ds)
    return out


#: the rates whose per-level differences a run writes (``NAME_diff``: X(dt)/X(dt0) - 1, paired)
RATES = ("S0", "gamma_dyn", "gamma_dyn_cw")


def _from_levels(ds, have, R):
    """Where every run wrote the per-level differences of a rate on one ladder of dt: the differences combined
    (weighted by realisations), the bias at the production dt from them with etd2's nominal order 2, and, with
    three levels or more, the order observed on the window means over n <= n_max/4 (weights 1/err^2 of the
    coarsest level): X(4 dt0) - X(dt0) = (2^p + 1) (X(2 dt0) - X(dt0)); its error propagates the two means'
    errors as independent (they are positively correlated, so this overstates it)."""
    dts = [r.dt.values for r in have if "dt" in r.dims]
    if len(dts) < len(have) or any(len(d) != len(dts[0]) or not np.allclose(d, dts[0], rtol=1e-9) for d in dts):
        return
    dt = dts[0]
    L = int(np.argmin(np.abs(dt / PRODUCTION_DT - 1)))
    if not math.isclose(dt[L], PRODUCTION_DT, rel_tol=1e-9) or L == 0:
        return
    K = float(have[0].attrs.get("K", 20)) if "K" in have[0].attrs else 20.0
    w = ds.n.values <= K * math.sqrt(2) / 4 * (1 + 1e-12)
    ds.coords["dt"] = dt
    for name in RATES:
        if not all(f"{name}_diff" in r for r in have):
            continue
        D = sum(Ri * r[f"{name}_diff"].values for Ri, r in zip(R, have)) / R.sum()
        De = np.sqrt(sum((Ri * r[f"{name}_diff_err"].values) ** 2 for Ri, r in zip(R, have))) / R.sum()
        f2 = richardson_factor(L, 2.0)
        ds[f"{name}_diff"], ds[f"{name}_diff_err"] = (("dt", "n"), D), (("dt", "n"), De)
        ds[f"{name}_bias"], ds[f"{name}_bias_err"] = ("n", D[L] * f2), ("n", De[L] * f2)
        if len(dt) >= 3:
            po, pe, (m1, e1), (m2, e2) = window_order(D, De, w)
            ds[f"order_{name}"] = ((), po, {"long_name": f"order of {name}'s time-step bias on the window means"})
            ds[f"order_{name}_err"] = ((), pe)
            ds[f"window_diff_{name}"] = (("dt",), np.array([0.0, m1, m2] + [math.nan] * (len(dt) - 3)),
                                         {"long_name": f"window mean of {name}_diff (weights of the coarsest level)"})
            ds[f"window_diff_{name}_err"] = (("dt",), np.array([0.0, e1, e2] + [math.nan] * (len(dt) - 3)))
            print(f"  {name}: window means of X(dt)/X(dt0) - 1 at 2 dt0 and 4 dt0: {m1:+.5f} ± {e1:.5f}, "
                  f"{m2:+.5f} ± {e2:.5f}: order {float(ds[f'order_{name}']):.2f} ± {float(ds[f'order_{name}_err']):.2f}")


def _combined(a, prod):
    """--combine: per g the runs' biases weighted by realisations, summarised; written to --out."""
    out = []
    for ds in combine(a.combine):
        print(f"g = {float(ds.g):g}: {ds.attrs['realisations']} realisations ({ds.attrs['per_run']}) of "
              f"{ds.attrs['runs']}; shells n <= n_max/4:")
        out.append(summarise(ds, a.K, prod))
    if a.out:
        from fvk.io import encoding, write_dataset

        res = xr.concat([d.expand_dims("g") for d in out], "g")
        write_dataset(res, a.out, encoding(res))
    return 0


def _level_dataset(g, n, dt, val, err, bias, bias_err, p, rel):
    """One g's ladder as a dataset: the ratio per level, its bias at dt_1 and the rates' relative biases."""
    ds = xr.Dataset({"ratio": (("dt", "n"), val), "ratio_err": (("dt", "n"), err),
                     "bias": (("n",), bias), "bias_err": (("n",), bias_err), "order": (("n",), p)},
                    coords={"dt": dt, "n": n, "g": g})
    for name, what in (("S0", "S(0)"), ("gamma_dyn", "Gamma_dyn"), ("gamma_dyn_cw", "Gamma_dyn (common window)")):
        ds[f"{name}_bias"] = ("n", rel[name][0], {"long_name": f"relative time-step bias of {what} at dt_1 "
                                                  "against dt -> 0 (X(dt_1)/X(dt_0) - 1 times 2^p/(2^p - 1))"})
        ds[f"{name}_bias_err"] = ("n", rel[name][1], {"long_name": f"paired jackknife error of {name}_bias"})
        ds[f"{name}_diff"] = (("dt", "n"), rel[name][2], {"long_name": f"{what}(dt)/{what}(dt0) - 1 (paired)"})
        ds[f"{name}_diff_err"] = (("dt", "n"), rel[name][3], {"long_name": f"paired jackknife error of {name}_diff"})
    tc, S_c = rel["S_t"]
    ds = ds.assign_coords(t=tc)
    ds["S_t"] = (("dt", "realisation", "t", "n"), S_c, {"long_name": "each realisation's S(t) at the lag times "
                                                        "every level has"})
    return ds


def run(a) -> int:
    if a.out:
        from fvk.io import check_target

        check_target(a.out, "--out")
    prod = xr.load_dataset(a.fits) if a.fits and os.path.exists(a.fits) else None
    if a.combine:
        return _combined(a, prod)
    out = []
    for g in a.g:
        n, dt, val, err, bias, bias_err, p, rel = ratio_ladder(a.K, g, a.dt0, a.levels, a.t_total, a.t_burn, a.R,
                                                              seed=a.seed)
        print(f"g = {g:g}, K = {a.K}, dt = {', '.join(f'{x:.3g}' for x in dt)}, {a.R} realisations x "
              f"T = {a.t_total} (burn {a.t_burn}), order p = {np.median(p):.2f} (median); shells n <= n_max/4:")
        out.append(summarise(_level_dataset(g, n, dt, val, err, bias, bias_err, p, rel), a.K, prod).expand_dims("g"))
    if a.out:
        from fvk.io import encoding, write_dataset

        res = xr.concat(out, "g")
        res.attrs.update(K=a.K, realisations=a.R, seed=a.seed, t_total=a.t_total, t_burn=a.t_burn, integrator="etd2",
                         init="sce", estimator="plain")
        write_dataset(res, a.out, encoding(res))
    return 0
