"""The error budget's inputs, each measured where it is used (docs/results/budget.md): the variance constants of
the production runs, the time-step biases of coupled dt pairs and of the work-precision ladder, the start's bias of
coupled starts, and the paper's reference setting.  :mod:`fvk.paper.budget` projects errors and cost from them."""


from __future__ import annotations

import math

import numpy as np
import xarray as xr

from fvk import RunConfig
from fvk.studies import budget
from fvk.studies.dtpair import richardson_factor
from fvk.studies.startbias import shell_index, stationary_variance
from fvk.sweep import analysis

K = 20
PAPER = {"integrator": "eem", "dt": 1e-6, "seeds": 10, "realisations": 1, "t_meas": 10.0, "t_burn": 0.0,
         "control_variate": "none", "init": "flat"}


#: burn-ins tried by --derive (after the SCE-stationary start; the start bias is the coupled starts' measurement
#: where --start-bias has the g, else the plain estimator's model b0 e^{-2Γ t_burn}/(2Γ T), which over-states
#: the Poisson controls' remainder)
BURNS = (0.0, 0.05, 0.1, 0.25, 0.5, 1.0)
#: what --derive asks of a setting, each a list of (bias with +2σ?, the paper's error times): the conservative bias
#: within the paper's error, or (the issue's other headline) the central bias within it and the +2σ within 1.2 x
STRICT = "+2σ bias ≤ 1"
DERIVE_MODES = {STRICT: ((True, 1.0),), "central bias ≤ 1, +2σ ≤ 1.2": ((False, 1.0), (True, 1.2))}
#: time steps tried by --derive, as fractions of the configuration's
DT_FACTORS = (1.0, 0.5, 0.25)
#: sizes tried by --derive for a coupled pair that corrects the production's rates, as multiples of the pair
#: file's realisation-time per g
PAIR_SCALES = (0.5, 1.0, 2.0, 4.0)


def largest_lag(dt, t_total, t_burn, max_lag=None):
    """The correlator's largest lag (time units) of a dynamic run: (p − 1) 2^(L−1) samples (fvk.numerics.correlator)."""
    from fvk.numerics.correlator import levels_for

    cfg = RunConfig(K=K, g=0.1, dt=dt, t_total=t_total, t_burn=t_burn, max_lag=max_lag)
    return (cfg.lags_per_level - 1) * 2 ** (levels_for(cfg.max_lag_samples, cfg.lags_per_level) - 1) * dt * cfg.sample_every


def measured_constants(path, n_max):
    """Per shell n <= n_max/4 of one g's compact production file: {quantity: (mean, v per estimator)}
    with v = T_meas x (mean over the shell's modes of the seed-to-seed variance) / k (Γ^dyn: T_meas − the largest
    lag); plus b0 = |S_SCE/S − 1| and r0 = S_SCE/S (the SCE start's deficit), rates, the largest lag ``lag``."""
    d = xr.open_dataset(path)
    T = float(d.attrs["t_total"]) - float(d.attrs["t_burn"])
    max_lag = float(d.attrs["max_lag"]) if "max_lag" in d.attrs else T / 10
    lag = largest_lag(float(d.attrs["dt"]), float(d.attrs["t_total"]), float(d.attrs["t_burn"]), max_lag)
    radius = np.sqrt(d.nx.values.astype(float) ** 2 + d.ny.values.astype(float) ** 2)
    shells = np.unique(np.round(radius, 9))
    shells = shells[shells <= n_max / 4 * (1 + 1e-12)]
    out = {"n": shells, "k": [], "seeds": d.sizes["seed"], "T": T, "lag": lag, "max_lag": max_lag}
    for q in ("S0", "gamma_dyn"):
        for est in ("plain", "xfit"):
            out[(q, est)] = []
        out[(q, "mean")] = []
    out["b0"], out["r0"], out["gamma"] = [], [], []
    for n in shells:
        m = np.abs(radius - n) < 1e-6
        k = int(m.sum())
        out["k"].append(k)
        for q in ("S0", "gamma_dyn"):
            mean = float(np.nanmean(d[f"{q}_xfit"].values[:, m]))
            out[(q, "mean")].append(mean)
            for est in ("plain", "xfit"):
                var = analysis.seed_variance(d[f"{q}_{est}"].values[:, m])
                T_q = T - lag if q == "gamma_dyn" else T
                out[(q, est)].append(T_q * var / k / mean**2)        # relative: (v / mean²)
        S = float(np.nanmean(d["S0_xfit"].values[:, m]))
        out["r0"].append(float(np.nanmean(d["S0_sce"].values[:, m])) / S)            # S_SCE/S
        out["b0"].append(abs(out["r0"][-1] - 1))
        out["gamma"].append(n**2 / (2 * S))
    return {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in out.items()}


def pool_s0_variance(mc, sd):
    """``mc`` with S(0)'s variance constants (plain and xfit) pooled with those of the start-bias study ``sd``'s
    stationary runs (:func:`fvk.studies.startbias.stationary_variance`), weighted by their degrees of freedom
    ((seeds − 1)·k per shell for the production runs, pairs − 1 for the study): a shell's k modes of 10 seeds are
    18–54 dof, and one fluctuation then sets a shell's budget.  Returns (the new mc, {estimator: pooled/production}
    per shell, the study's dof)."""
    out = dict(mc)
    n = mc["n"]
    on = shell_index(sd, n)
    S = np.interp(sd.n.values, n, mc[("S0", "mean")])
    dof_p = (mc["seeds"] - 1) * np.asarray(mc["k"], float)
    change = {}
    for est in ("plain", "xfit"):
        v, dof = stationary_variance(sd, est, S)
        pooled = (dof_p * mc[("S0", est)] + dof * v[on]) / (dof_p + dof)
        change[est] = pooled / mc[("S0", est)]
        out[("S0", est)] = pooled
    return out, change, dof


def bias_table(err, integrator, dt, n20, conservative, q="S0"):
    """Relative time-step bias of ``q`` (S0 or gamma_dyn) per shell n20 from the study's K = 20 ladder."""
    d = err.sel(K=20, integrator=integrator)
    nn = d.n.values if "K" not in d.n.dims else err.n.sel(K=20).values
    S = int(np.sum(np.isfinite(nn)))
    val = np.abs(d[q].values[:, :S])
    rel = d[f"{q}_bias"].values[:, :S] / val
    rel_err = d[f"{q}_bias_err"].values[:, :S] / val
    b = budget.bias_at(dt, d.dt.values, rel, rel_err, float(d[f"{q}_order"]), conservative)
    return np.nan_to_num(np.interp(n20, nn[:S], b))


def pair_at_g(pair, g):
    """The pair file's dataset for ``g``, or None."""
    if pair is None:
        return None
    i = np.flatnonzero(np.isclose(pair.g.values, g, rtol=0, atol=1e-12))
    return pair.isel(g=int(i[0])) if len(i) else None


def start_scales(p, gs):
    """{g: the start's variance scale} of a sweep config ``p`` (init_scale_by_g, else init_scale, else 1)."""
    from fvk.sweep.layout import g_name, init_scales

    if p.get("init_scale_by_g") is not None:
        by = init_scales(p["init_scale_by_g"], gs)
        return {float(g): by[g_name(g)] for g in gs}
    return {float(g): float(p.get("init_scale", 1.0)) for g in gs}


def study_scale(ds, g):
    """The start scale of a start-bias study at ``g`` (its init_scale, or a joined file's init_scale_by_g, "g: scale,
    ..." as fvk paper join writes it; None there and no attribute: a study from before the option, 1)."""
    from fvk.sweep.layout import g_name, init_scales

    by = ds.attrs.get("init_scale_by_g")
    if by:
        return init_scales(str(by).replace("None", "1"), [g])[g_name(g)]
    return float(ds.attrs.get("init_scale", 1.0))


def start_deficit(mc, scale):
    """The start's relative deficit S_start/S − 1 = scale·S_SCE/S − 1 per shell of ``mc`` (signed), for the SCE
    start with its variance times ``scale`` (init_scale)."""
    return scale * mc["r0"] - 1


def pair_name(d, q):
    """The pair's variable for ``q``: Γ^dyn fitted on the common window (``gamma_dyn_cw``) where the file has it."""
    return "gamma_dyn_cw" if q == "gamma_dyn" and "gamma_dyn_cw_bias" in d else q


def pair_bias(pair, g, q, integrator, dt, n20, conservative, residual=None, orders=None):
    """Relative time-step bias of ``q`` ("S0" or "gamma_dyn") at ``dt`` per shell n20 from the coupled etd2 dt
    pair at K = 20 (fvk study dtpair: the bias at its dt_1 against dt -> 0, scaled by (dt/dt_1)^p, p the order
    ``orders`` observed for etd2, else the pair's), with +2σ if ``conservative``; None where the pair has no such
    g or is for another integrator.  ``residual`` = S: what is left after the production's rates are corrected by a
    pair of S times the file's realisation-time: the correction's error (2σ if ``conservative``) and the
    order's (the bias at the order 2 ± 2σ of the one ``orders`` observed, a three-level ladder)."""
    d = pair_at_g(pair, g) if integrator == pair.attrs.get("integrator", "etd2") else None
    if d is None:
        return None
    name = pair_name(d, q)
    b, e = np.abs(d[f"{name}_bias"].values), np.abs(d[f"{name}_bias_err"].values)
    po = observed_order(orders, q) if integrator == "etd2" else None
    scale = (dt / float(np.nanmax(d.dt.values))) ** (po[0] if po is not None else float(pair.attrs.get("order", 2)))
    if residual is not None:
        e = e / math.sqrt(residual)
        f2 = richardson_factor(1, 2.0)               # the pair's (levels one apart, order 2)
        worst = max(abs(richardson_factor(1, p) / f2 - 1) for p in (po[0] - 2 * po[1], po[0] + 2 * po[1])) \
            if po is not None else 0.0
        b = (2 * e if conservative else e) + worst * b
        return np.interp(n20, d.n.values, b * scale)
    if conservative:
        b = b + 2 * e
    return np.interp(n20, d.n.values, b * scale)


def mismatch(mc):
    """|Γ'/Γ^dyn − 1| per shell: the cross-fitted lag control's rate (the seeds' static one) against the decay."""
    return np.abs(mc["n"] ** 2 / (2 * mc[("S0", "mean")]) / mc[("gamma_dyn", "mean")] - 1)


def start_term(is_s, sb, b0, gamma, t_lag, mis=None):
    """The start's term of budget.errors: for S(0) the coupled starts' ``sb`` (None: the plain burn-in model of
    ``b0``), for Γ^dyn the lags' modelled start bias at the largest lag ``t_lag`` (no variance); ``mis``
    (:func:`mismatch`): the lags' zero lags over their own t0, the second-order remainder."""
    if is_s:
        return sb
    return lambda tb, T: (budget.lag_start_bias(b0, gamma, tb, T, t_lag, mismatch=mis), 0.0)


def observed_order(orders, q):
    """(order, error) of ``q``'s bias observed by three-level ladders (fvk paper dt-extrapolation
    --combine of --levels 3 runs: ``order_S0``, ``order_gamma_dyn_cw``), weighted over their g; or None."""
    v = "order_S0" if q == "S0" else "order_gamma_dyn_cw"
    if orders is None or v not in orders:
        return None
    p, e = np.atleast_1d(orders[v].values), np.atleast_1d(orders[f"{v}_err"].values)
    ok = np.isfinite(p) & np.isfinite(e)
    if not ok.any():
        return None
    wt = 1 / e[ok] ** 2
    return float(np.sum(wt * p[ok]) / wt.sum()), float(1 / math.sqrt(wt.sum()))


def pair_steps(pair, g, dt):
    """Realisation-steps of the file's pair at ``g`` (every realisation's burn-in and measured time, at dt and
    dt/2) were it run at ``dt``: the correction's cost at scale 1."""
    d = pair_at_g(pair, g)
    if "pair_time" in d:
        T, tb, R = float(d.pair_time), float(d.pair_t_burn), float(d.pair_realisations)
    else:
        R, tb = float(pair.attrs["realisations"]), float(pair.attrs["t_burn"])
        T = R * (float(pair.attrs["t_total"]) - tb)
    return (T + R * tb) * 3 / dt
