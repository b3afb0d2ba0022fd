"""Error budget and wall time of the paper-scale sweep: the paper's own budget against a configuration,
for Γ^stat and Γ^dyn, with variance constants measured on the paper's lattice itself.

    python benchmarks/project_paper.py [--config config/paper.yaml] [--measured results/cv_production]
                                       [--studies results/studies] [--dt-bias FILE] [--dt-order FILE]
                                       [--paper-bias FILE] [--cores 2] [--derive]

Reference ("paper"): 10 seeds x 1e7 steps of eem at dt = 1e-6 per g, one realisation each, plain
estimator, flat start — the integrator, the estimator and the burn-in are not stated in paper.tex: eem,
plain and the most favourable burn-in of t_burn = 0, 0.25, 0.5, 1, 2 (shell by shell) are this
project's assumption.  Per shell n <= n_max/4 of K = 20 and per g measured:

* variance constants v (variance x measured time) of S(0) and of Γ^dyn, for the plain estimator (the
  paper's) and for the configuration's (the cross-fitted internal controls of `fvk merge`'s S_xfit), from
  real K = 20 production runs: ``--measured`` holds one compact file per g written by
  ``benchmarks/cv_production.py --save`` (committed: results/cv_production/g*.nc).  The seed-to-seed
  variance of each mode, averaged over the shell's independent modes and divided by their number k
  (the shell average of k nearly independent modes), times the runs' measured time; S(0)'s pooled, by degrees
  of freedom, with the same constant from the ``--start-bias`` study's stationary runs (:func:`pool_s0_variance`;
  ``--no-pool-variance``: the production's alone);
* the start's deficit b0 = |S_SCE/S − 1| of the SCE-stationary start (1 for a flat sheet) from the same
  runs, relaxing at twice the *measured* rate n²/(2S) (fvk.studies.budget.burnin_bias): the plain estimator's
  burn-in model; for the configuration's S(0) (S_xfit) the start bias measured by coupled starts at K = 20
  where ``--start-bias`` (results/studies/start_bias.nc, ``fvk study startbias``) has the g (central in the
  central line, +2σ in the "+2σ" line and in --derive: fvk.studies.startbias.budget_start_bias; the pairs' spread
  added to the statistical error as the start's variance), else that model;
* Γ^dyn's start bias for the configuration (not the paper's: never in the candidate's favour), modelled from the
  same deficit (fvk.studies.budget.lag_start_bias): with ``--lag-zero own`` (the default: run files with
  S_plain_zero, each lag normalised over its own t0) the second-order remainder, the deficit times the mismatch
  |Γ^stat/Γ^dyn − 1| of the control's decay; with ``--lag-zero all`` (run files before) the first-order term (the
  lags' pairs start earlier on average than the zero lag's);
* Γ^dyn's statistical error over T_meas − the largest lag (the correlator's pairs cover no more; v measured
  the same way; the production's largest lag is 0.28 for max_lag's default T/10 = 0.229): the derived setting
  keeps the production's ``max_lag`` (printed with it);
* the configuration's time-step bias of S(0) and of Γ^dyn per g from a coupled etd2 dt pair at K = 20
  (``--dt-bias``, results/studies/dt_pair.nc, made by ``fvk study dtpair --config config/studies.yaml``: the
  bias at the production dt against dt -> 0, Γ^dyn on the levels' common window), scaled to other dt by
  (dt/dt_1)^p with etd2's order observed by three-level ladders (``--dt-order``, results/studies/
  dt_order_k20.nc; else 2); for a g or an integrator the pair lacks, the S(0) bias per integrator and dt
  from the work-precision study (``--studies``/error_vs_runtime.nc, g = 0.1, a short K = 20 ladder) and no
  Γ^dyn bias (said in the output).  Central values, and the line "with +2σ bias" with the configuration's
  bias raised by twice its error;
* the paper's own bias (eem, dt = 1e-6) of S(0) and Γ^dyn from a coupled eem pair at that dt (``--paper-bias``,
  results/studies/dt_pair_eem.nc, ``fvk study dtpair``) where it has the g, else the study's ladder; central
  values.

The step cost (CPU s per realisation-step, control variates included) is measured here, in this process.
``--derive`` prints, for the configuration's integrator at its dt and at dt/2 and dt/4, the shortest measured
time per run for which the error is no larger than the paper's at every shell, for Γ^stat and Γ^dyn, with the
conservative bias, and the cheapest of them — and the same for the issue's other headline, the central bias
within the paper's error and the conservative one within 1.2 × it; and the cheapest with the rates corrected to dt -> 0 by a coupled
pair (``fvk fit --dt-bias``) of 0.5-4 x the pair file's size per g, its cost included: the residual bias is
the correction's 2σ error and the change of Richardson's factor with the observed order ± 2σ.  The last line is
``projected wall time on N cores: X h`` for ``--config``.
"""

import argparse
import math
import os
import sys

import numpy as np
import xarray as xr

from fvk import RunConfig
from fvk.studies import budget
from fvk.numerics.lattice import Lattice
from fvk.studies.common import step_costs
from fvk.studies.dtpair import richardson_factor
from fvk.studies.startbias import budget_start_bias, shell_index, stationary_variance
from fvk.sweep import analysis

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STUDIES = os.path.join(ROOT, "results", "studies")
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


def evaluated_all(best, evaluated):
    return [e for e in evaluated if e["feasible"]] or [{"t_burn": b, "t_meas": math.inf} for b in BURNS]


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


def _pair_g(pair, g):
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
    ..." as benchmarks/join_pairs.py writes it; None there and no attribute: a study from before the option, 1)."""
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
    d = _pair_g(pair, g) if integrator == pair.attrs.get("integrator", "etd2") else None
    if d is None:
        return None
    name = pair_name(d, q)
    b, e = np.abs(d[f"{name}_bias"].values), np.abs(d[f"{name}_bias_err"].values)
    po = _order(orders, q) if integrator == "etd2" else None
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


def _order(orders, q):
    """(order, error) of ``q``'s bias observed by three-level ladders (docs/investigations/dt_extrapolation.py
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
    d = _pair_g(pair, g)
    if "pair_time" in d:
        T, tb, R = float(d.pair_time), float(d.pair_t_burn), float(d.pair_realisations)
    else:
        R, tb = float(pair.attrs["realisations"]), float(pair.attrs["t_burn"])
        T = R * (float(pair.attrs["t_total"]) - tb)
    return (T + R * tb) * 3 / dt


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=os.path.join(ROOT, "config", "paper.yaml"))
    ap.add_argument("--measured", default=os.path.join(ROOT, "results", "cv_production"),
                    help="folder of benchmarks/cv_production.py --save files, one per g (g0.1.nc, ...)")
    ap.add_argument("--studies", default=STUDIES, help="folder with error_vs_runtime.nc (time-step bias)")
    ap.add_argument("--dt-order", default=os.path.join(STUDIES, "dt_order_k20.nc"),
                    help="three-level coupled etd2 ladders at K = 20 (dt_extrapolation.py --combine): the order that "
                         "scales the pair's bias to other dt, and its error in a correction ('' : order 2)")
    ap.add_argument("--paper-bias", default=os.path.join(STUDIES, "dt_pair_eem.nc"),
                    help="coupled eem pair at the paper's dt = 1e-6, K = 20 (fvk study dtpair): the paper's own bias of "
                         "S(0) and Γdyn per g it holds, central values (else the study's ladder; '' : the ladder)")
    ap.add_argument("--dt-bias", default=os.path.join(STUDIES, "dt_pair.nc"),
                    help="coupled etd2 dt pair at K = 20 (docs/investigations/dt_extrapolation.py --out): the "
                         "configuration's time-step bias of S(0) and Γdyn per g it holds ('' : the study's ladder)")
    ap.add_argument("--start-bias", default=None,
                    help="coupled starts at K = 20 (fvk study startbias): the start bias of the configuration's S(0) "
                         "(S_xfit) per g it holds ('' : the plain estimator's burn-in model; default: results/studies/"
                         "start_bias.nc for the SCE start, start_bias_scaled.nc for a scaled one, init_scale)")
    ap.add_argument("--lag-zero", choices=("own", "all"), default="own",
                    help="the configuration's lag control: zero lags over each lag's own t0 (fvk since the run files' "
                         "S_plain_zero) or over all t0 (the run files before: Γdyn's first-order start bias)")
    ap.add_argument("--pool-variance", action=argparse.BooleanOptionalAction, default=True,
                    help="pool S(0)'s variance constants with the start-bias study's stationary runs (default; "
                         "--no-pool-variance: the production runs' alone)")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--steps", type=int, default=256, help="steps per timing repeat")
    ap.add_argument("--derive", action="store_true", help="the shortest run that meets the paper's error")
    a = ap.parse_args()
    from fvk.run.config import ConfigError, read_yaml

    try:
        p = read_yaml(a.config)
    except ConfigError as e:
        sys.exit(f"project_paper: {e}")
    files = sorted(f for f in os.listdir(a.measured) if f.startswith("g") and f.endswith(".nc")) \
        if os.path.isdir(a.measured) else []
    if not files:
        sys.exit(f"project_paper: no production measurements in {a.measured} (benchmarks/cv_production.py --save)")
    err = None
    try:
        err = xr.open_dataset(os.path.join(a.studies, "error_vs_runtime.nc"))
    except (OSError, ValueError):
        print(f"note: {a.studies}/error_vs_runtime.nc not found: time-step bias left out "
              "(python -m fvk.studies error --out ...)")
    pair = None
    if a.dt_bias and os.path.exists(a.dt_bias):
        pair = xr.open_dataset(a.dt_bias)
    orders = xr.open_dataset(a.dt_order) if a.dt_order and os.path.exists(a.dt_order) else None
    paper_pair = xr.open_dataset(a.paper_bias) if a.paper_bias and os.path.exists(a.paper_bias) else None
    try:
        scales = start_scales(p, p["g"])
    except (KeyError, ValueError) as e:
        sys.exit(f"project_paper: {a.config}: {e}")
    if a.start_bias is None:                      # the study of the configuration's start
        scaled = any(v != 1 for v in scales.values())
        a.start_bias = os.path.join(STUDIES, "start_bias_scaled.nc" if scaled else "start_bias.nc")
    starts = xr.open_dataset(a.start_bias) if a.start_bias and os.path.exists(a.start_bias) else None
    print("the paper's time-step bias (eem at dt = 1e-6): " + (f"a coupled eem pair, {a.paper_bias}, where it has the g"
                                                              if paper_pair is not None else "the study's ladder"))
    for q in ("S0", "gamma_dyn"):
        po = _order(orders, q)
        print(f"order of the time-step bias of {q}: " + (f"{po[0]:.2f} ± {po[1]:.2f} (observed, --dt-order)" if po
                                                          else "2 (etd2's weak order, not observed)"))
    lat = Lattice(K)
    n_max = float(lat.n_max)
    seeds = int(p["seeds"]) if isinstance(p["seeds"], int) else len(p["seeds"])
    runs = len(p["g"]) * seeds
    try:                                          # the file's runs, its options as a run takes them (defaults included)
        run = RunConfig.of_sweep(p, g=float(p["g"][0]))
    except ConfigError as e:
        sys.exit(f"project_paper: {a.config}: {e}")
    c = {"integrator": run.integrator, "dt": run.dt, "t_meas": run.t_total - run.t_burn, "t_burn": run.t_burn,
         "init": run.init, "precision": run.precision, "controls": run.controls, "max_lag": run.max_lag}
    c["lag"] = largest_lag(c["dt"], run.t_total, c["t_burn"], c["max_lag"])
    # the configuration's step as its runs take it (integrator, controls, precision, FFT planning), the paper's (plain
    # eem, double: the paper names no precision) with the same planning, timed interleaved in this process
    plan = run.fft_planning
    one = dict(K=K, g=0.1, dt=1e-7, realisations=1, fft_planning=plan)
    cfgs = {"config": RunConfig(**one, integrator=c["integrator"], control_variate="sce", precision=c["precision"],
                                controls=c["controls"]),
            "paper": RunConfig(**one, integrator="eem", control_variate="none")}
    if a.derive:
        cfgs["plain"] = RunConfig(**one, integrator=c["integrator"], control_variate="none", precision=c["precision"])
    costs = step_costs(cfgs, a.steps, 5)
    cost, cost_paper = costs["config"], costs["paper"]
    cost_plain = costs.get("plain", cost)
    print(f"step cost at K = {K}, R = 1 (CPU us per realisation-step, median of 5 x {a.steps} steps interleaved, this "
          f"process, FFT planning {plan}): {c['integrator']} with the control variates (controls {c['controls']}, "
          f"{c['precision']} precision) {cost * 1e6:.1f}; eem plain, double (the paper's) {cost_paper * 1e6:.1f}")
    worst = {"S0": 0.0, "gamma_dyn": 0.0}
    worst2 = {"S0": 0.0, "gamma_dyn": 0.0}
    biased = {}
    need, need_c, pair_g = {m: {} for m in DERIVE_MODES}, {m: {} for m in DERIVE_MODES}, {}
    for f in files:
        mc = measured_constants(os.path.join(a.measured, f), n_max)
        g = float(xr.open_dataset(os.path.join(a.measured, f)).attrs["g"])
        n = mc["n"]
        zero = np.zeros(len(n))
        ref_pair = {q: pair_bias(paper_pair, g, q, PAPER["integrator"], PAPER["dt"], n, False) for q in ("S0", "gamma_dyn")}
        if err is not None:
            ref_b = bias_table(err, PAPER["integrator"], PAPER["dt"], n, conservative=False)
            ref_bd = bias_table(err, PAPER["integrator"], PAPER["dt"], n, conservative=False, q="gamma_dyn")
            cb = bias_table(err, c["integrator"], c["dt"], n, conservative=False)
            cb2 = bias_table(err, c["integrator"], c["dt"], n, conservative=True)
        else:
            ref_b = ref_bd = cb = cb2 = zero
        if ref_pair["S0"] is not None:               # the paper's own bias from a coupled eem pair at its dt
            ref_b, ref_bd = ref_pair["S0"], ref_pair["gamma_dyn"]
        # the configuration's time-step bias: from the coupled dt pair where it has this g (S(0) and Γdyn), else
        # the study's ladder (S(0) only)
        pb = {(q, cons): pair_bias(pair, g, q, c["integrator"], c["dt"], n, cons, orders=orders)
              for q in ("S0", "gamma_dyn") for cons in (False, True)}
        src = "the coupled dt pair (--dt-bias)" if pb[("S0", False)] is not None else \
            ("the study's ladder" if err is not None else "none")
        sd = _pair_g(starts, g)
        scale = scales.get(g, 1.0)
        if sd is not None and not math.isclose(study_scale(starts, g), scale, rel_tol=1e-9):
            sys.exit(f"project_paper: {a.start_bias} measured the start scaled by {study_scale(starts, g):g} at g = {g:g}, "
                     f"the configuration starts scaled by {scale:g} (init_scale): give --start-bias the study of its start")
        if sd is not None and a.pool_variance:
            mc, change, dof_b = pool_s0_variance(mc, sd)
            big = np.argmax(np.abs(np.log(change["xfit"])))
            print(f"\ng = {g:g}: S(0)'s variance constants pooled with {a.start_bias}'s {dof_b + 1} stationary runs "
                  f"({dof_b} dof a shell; the production's {mc['seeds'] - 1}·k): pooled/production for xfit at |n| = 1, "
                  f"√2, 2 {', '.join(f'{x:.2f}' for x in change['xfit'][:3])} (plain "
                  f"{', '.join(f'{x:.2f}' for x in change['plain'][:3])}), most at |n| = {n[big]:.3f}: "
                  f"{change['xfit'][big]:.2f}, median {np.median(change['xfit']):.2f}")
        # the start's deficit of S(0): |S_start/S − 1| = |scale·S_SCE/S − 1|
        b0_s = np.abs(start_deficit(mc, scale)) if c["init"] != "flat" else np.ones(len(n))
        sb = {cons: budget_start_bias(sd, n, b0_s, mc["gamma"], S=mc[("S0", "mean")], conservative=cons)
              for cons in (False, True)} if sd is not None and c["init"] == "sce" else {False: None, True: None}
        print(f"\ng = {g:g} ({mc['seeds']} production seeds of T = {mc['T']:.3g}; k = modes per shell): relative "
              f"error per shell n <= n_max/4 in % (stat | bias incl. burn-in | total), paper vs config; the "
              f"config's time-step bias from {src}, the paper's from "
              f"{'the coupled eem pair (--paper-bias)' if ref_pair['S0'] is not None else 'the study ladder'}; the "
              f"config's start bias of S(0) from "
              f"{'coupled starts (--start-bias)' if sb[False] is not None else 'the plain burn-in model'}")
        if pb[("S0", False)] is not None:
            cb, cb2 = pb[("S0", False)], pb[("S0", True)]
        mis = mismatch(mc) if a.lag_zero == "own" else None
        for q, label in (("S0", "S(0) = Γstat"), ("gamma_dyn", "Γdyn" if pb[("gamma_dyn", False)] is not None
                                                              else "Γdyn (statistical only)")):
            is_s = q == "S0"
            qb, qb2 = (cb, cb2) if is_s else (pb[(q, False)], pb[(q, True)])
            biased[q] = biased.get(q, False) or is_s or qb is not None
            if qb is None:
                qb = qb2 = zero
            best = None
            for tb in (0.0, 0.25, 0.5, 1.0, 2.0):
                e3 = budget.errors(mc[(q, "plain")], 1.0, mc["gamma"], ref_b if is_s else ref_bd,
                                   np.ones(len(n)) if is_s else zero, PAPER["seeds"], 1, PAPER["t_meas"] - tb, tb)
                best = e3 if best is None else tuple(np.where(e3[2] < best[2], x, y) for x, y in zip(e3, best))
            st_p, bi_p, tot_p = best
            b0 = b0_s if is_s else zero
            lag = 0.0 if is_s else c["lag"]
            st_c, bi_c, tot_c = budget.errors(mc[(q, "xfit")], 1.0, mc["gamma"], qb, b0, seeds, 1, c["t_meas"],
                                              c["t_burn"], start_term(is_s, sb[False], b0_s, mc["gamma"], lag, mis), lag)
            tot_c2 = budget.errors(mc[(q, "xfit")], 1.0, mc["gamma"], qb2, b0, seeds, 1, c["t_meas"],
                                   c["t_burn"], start_term(is_s, sb[True], b0_s, mc["gamma"], lag, mis), lag)[2]
            worst[q] = max(worst[q], float(np.max(tot_c / tot_p)))
            worst2[q] = max(worst2[q], float(np.max(tot_c2 / tot_p)))
            print(f"  {label}: variance gain of the estimator (plain/xfit, median over shells) "
                  f"{np.median(mc[(q, 'plain')] / mc[(q, 'xfit')]):.1f}")
            print(f"  {'n':>6s} {'k':>2s} | {'paper stat':>10s} {'bias':>6s} {'total':>6s} | {'config stat':>11s} "
                  f"{'bias':>6s} {'total':>6s} | ratio")
            for s_ in range(len(n)):
                print(f"  {n[s_]:6.3f} {mc['k'][s_]:2d} | {100 * st_p[s_]:10.3f} {100 * bi_p[s_]:6.3f} "
                      f"{100 * tot_p[s_]:6.3f} | {100 * st_c[s_]:11.3f} {100 * bi_c[s_]:6.3f} {100 * tot_c[s_]:6.3f} | "
                      f"{tot_c[s_] / tot_p[s_]:5.2f}")
            if a.derive:
                # a derived setting keeps the production's largest lag (its max_lag)
                lag_d = 0.0 if is_s else mc["lag"]
                for mode, checks in DERIVE_MODES.items():
                    for cons, factor in checks:
                        term_d = start_term(is_s, sb[cons], b0_s, mc["gamma"], lag_d, mis)
                        # the configuration's integrator at its dt and at dt/2, dt/4 (the bias scaled by the study's
                        # order; the variance constants, measured at the config's dt, taken as they are)
                        cands = []
                        for f in DT_FACTORS:
                            dt = c["dt"] * f
                            b = pair_bias(pair, g, q, c["integrator"], dt, n, cons, orders=orders)
                            if b is None:
                                b = bias_table(err, c["integrator"], dt, n, conservative=cons) \
                                    if (is_s and err is not None) else zero
                            cands.append({"integrator": c["integrator"], "dt": dt, "v": mc[(q, "xfit")], "bias": b,
                                          "step_cost": cost})
                        _, evaluated = budget.cheapest(factor * tot_p, cands, 1.0, mc["gamma"], b0, seeds, 1, BURNS,
                                                       runs, a.cores, term_d, lag_d)
                        for e in evaluated:
                            key = (e["dt"], e["t_burn"])
                            need[mode][key] = max(need[mode].get(key, 0.0), e["t_meas"])
                        if mode == STRICT and factor == 1.0:
                            shown = evaluated
                        if c["integrator"] == "etd2" and _pair_g(pair, g) is not None:
                            # the production's rates corrected by a coupled pair (dt, dt/2) of S x the file's size
                            cands = [{"integrator": c["integrator"], "dt": c["dt"], "v": mc[(q, "xfit")],
                                      "step_cost": cost, "scale": S_,
                                      "bias": pair_bias(pair, g, q, c["integrator"], c["dt"], n, cons, residual=S_,
                                                        orders=orders)} for S_ in PAIR_SCALES]
                            _, evaluated = budget.cheapest(factor * tot_p, cands, 1.0, mc["gamma"], b0, seeds, 1, BURNS,
                                                           runs, a.cores, term_d, lag_d)
                            for e in evaluated:
                                key = (e["scale"], e["t_burn"])
                                need_c[mode][key] = max(need_c[mode].get(key, 0.0), e["t_meas"])
                            pair_g[g] = pair_steps(pair, g, c["dt"])
                print(f"  shortest measured time per run meeting the paper's {label} at every shell ({STRICT}): "
                      + ", ".join(f"{e['t_meas']:.3g} (dt {e['dt']:.3g}, t_burn {e['t_burn']:g})" for e in shown
                                  if e["t_burn"] == BURNS[0]) + " (first burn-in shown)")
    for q, label in (("S0", "Γstat"), ("gamma_dyn", "Γdyn")):
        print(f"\nworst ratio of the config's error to the paper's over shells n <= n_max/4 and g, {label}: "
              f"{worst[q]:.2f}" + (f" (with +2σ bias: {worst2[q]:.2f})" if biased.get(q) else ""))
    hours_of = lambda t_total, dt: runs * t_total / dt * cost / a.cores / 3600      # noqa: E731  (the sweep's)
    for mode in DERIVE_MODES if a.derive else ():
        (dt, tb), T = min(need[mode].items(), key=lambda kv: (kv[1] + kv[0][1]) / kv[0][0])
        hours = hours_of(T + tb, dt)
        print(f"derived ({c['integrator']}, {seeds} seeds; Γstat and Γdyn at every shell and g, {mode}): dt = {dt:.3g}, "
              f"t_burn = {tb:g}, t_total = {T + tb:.3g}, max_lag = {mc['max_lag']:.3g}: {hours:.2f} h on {a.cores} cores")
    for mode in DERIVE_MODES if a.derive and need_c[STRICT] else ():
        # the pair's cost: per g of the config, that g's pair (the mean of the measured ones where it has none)
        per_g = [pair_g.get(float(x), float(np.mean(list(pair_g.values())))) for x in p["g"]]
        pair_hours = lambda S_: S_ * sum(per_g) * cost_plain / a.cores / 3600          # noqa: E731
        hours_c = {k: hours_of(T + k[1], c["dt"]) + pair_hours(k[0]) for k, T in need_c[mode].items()}
        (S_, tb), h = min(hours_c.items(), key=lambda kv: kv[1])
        T = need_c[mode][(S_, tb)]
        ph = pair_hours(S_)
        if not math.isfinite(h):
            print(f"derived with the rates corrected by a coupled pair ({mode}): no pair size of {PAIR_SCALES} x the "
                  "file's meets the paper at every shell")
        else:
            print(f"derived with the rates corrected by a coupled pair ({c['integrator']} at dt = {c['dt']:.3g} and "
                  f"dt/2, {S_:g} x the pair file's realisation-time per g; residual: the correction's error and its "
                  f"order's; {mode}): "
                  f"dt = {c['dt']:.3g}, t_burn = {tb:g}, t_total = {T + tb:.3g}, max_lag = {mc['max_lag']:.3g}: {h:.2f} h "
                  f"on {a.cores} cores "
                  f"(the pairs {ph:.2f} h of it)")
    ref_hours = runs * PAPER["t_meas"] / PAPER["dt"] * cost_paper / a.cores / 3600
    print(f"paper's budget: {runs} runs x {PAPER['t_meas'] / PAPER['dt']:.3g} steps: {ref_hours:.1f} h on {a.cores} cores")
    print(f"projected wall time on {a.cores} cores: {hours_of(c['t_meas'] + c['t_burn'], c['dt']):.2f} h")


if __name__ == "__main__":
    main()
