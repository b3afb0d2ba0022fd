"""Error budget and wall time of the paper-scale sweep: the paper's own budget against a configuration,
for Γ^stat and Γ^dyn, with variance constants measured on the paper's lattice itself.

    fvk paper budget [--config config/paper.yaml] [--measured results/cv_production]
                     [--studies results/studies] [--dt-bias FILE] [--dt-order FILE]
                     [--paper-bias FILE] [--cores 2] [--derive]

Reference ("paper"): 10 seeds x 1e7 steps of eem at dt = 1e-6 per g, one realisation each, plain
estimator, flat start — the integrator, the estimator and the burn-in are not stated in paper.tex: eem,
plain and the most favourable burn-in of t_burn = 0, 0.25, 0.5, 1, 2 (shell by shell) are this
project's assumption.  Per shell n <= n_max/4 of K = 20 and per g measured:

* variance constants v (variance x measured time) of S(0) and of Γ^dyn, for the plain estimator (the
  paper's) and for the configuration's (the cross-fitted internal controls of `fvk merge`'s S_xfit), from
  real K = 20 production runs: ``--measured`` holds one compact file per g written by
  ``fvk paper cv --save`` (committed: results/cv_production/g*.nc).  The seed-to-seed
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

The step cost (CPU s per realisation-step, control variates included) is read from ``--costs`` (the committed
timings, results/studies/step_costs.json, where they hold the configuration's step) or measured here, in this
process (``--time``; ``--save-costs F`` adds the timing to F): fvk.paper.stepcosts.
``--derive`` prints, for the configuration's integrator at its dt and at dt/2 and dt/4, the shortest measured
time per run for which the error is no larger than the paper's at every shell, for Γ^stat and Γ^dyn, with the
conservative bias, and the cheapest of them — and the same for the issue's other headline, the central bias
within the paper's error and the conservative one within 1.2 × it; and the cheapest with the rates corrected to dt -> 0 by a coupled
pair (``fvk fit --dt-bias``) of 0.5-4 x the pair file's size per g, its cost included: the residual bias is
the correction's 2σ error and the change of Richardson's factor with the observed order ± 2σ.  The last line is
``projected wall time on N cores: X h`` for ``--config``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from fvk import RunConfig
from fvk.numerics.lattice import Lattice
from fvk.paper import PaperError
from fvk.paper.constants import (BURNS, DERIVE_MODES, DT_FACTORS, K, PAIR_SCALES, PAPER, STRICT, bias_table,
                                 largest_lag, measured_constants, mismatch, observed_order, pair_at_g, pair_bias,
                                 pair_steps, pool_s0_variance, start_deficit, start_scales, start_term, study_scale)
from fvk.studies import budget
from fvk.paper import stepcosts
from fvk.studies.startbias import budget_start_bias


@dataclass
class Inputs:
    """What the budget reads: the configuration file ``p`` and the measured inputs (None where absent)."""
    p: dict
    files: list
    err: xr.Dataset | None
    pair: xr.Dataset | None
    orders: xr.Dataset | None
    paper_pair: xr.Dataset | None
    starts: xr.Dataset | None
    scales: dict


@dataclass
class Tally:
    """The worst error ratios over g, and what --derive needs per setting, gathered over the g."""
    worst: dict = field(default_factory=lambda: {"S0": 0.0, "gamma_dyn": 0.0})
    worst2: dict = field(default_factory=lambda: {"S0": 0.0, "gamma_dyn": 0.0})
    biased: dict = field(default_factory=dict)
    need: dict = field(default_factory=lambda: {m: {} for m in DERIVE_MODES})
    need_c: dict = field(default_factory=lambda: {m: {} for m in DERIVE_MODES})
    pair_g: dict = field(default_factory=dict)
    max_lag: float = math.nan          # the production's max_lag (the derived settings keep it)


def _opened(path):
    return xr.open_dataset(path) if path and os.path.exists(path) else None


def read_inputs(a) -> Inputs:
    """The configuration and every measured input named by the options ``a``; a missing optional input is None."""
    from fvk.run.configfile import read_yaml

    p = read_yaml(a.config)
    files = sorted(f for f in os.listdir(a.measured) if f.startswith("g") and f.endswith(".nc")) \
        if os.path.isdir(a.measured) else []
    if not files:
        raise PaperError(f"--measured: no production measurements in {a.measured} (fvk paper cv --save)")
    err = _opened(os.path.join(a.studies, "error_vs_runtime.nc"))
    if err is None:
        print(f"note: {a.studies}/error_vs_runtime.nc not found: time-step bias left out "
              "(python -m fvk.studies error --out ...)")
    try:
        scales = start_scales(p, p["g"])
    except (KeyError, ValueError) as e:
        raise PaperError(f"{a.config}: {e}") from None
    if a.start_bias is None:                      # the study of the configuration's start
        scaled = any(v != 1 for v in scales.values())
        a.start_bias = os.path.join(a.studies, "start_bias_scaled.nc" if scaled else "start_bias.nc")
    return Inputs(p, [os.path.join(a.measured, f) for f in files], err, _opened(a.dt_bias), _opened(a.dt_order),
                  _opened(a.paper_bias), _opened(a.start_bias), scales)


def configuration(inp: Inputs, path: str):
    """(the options of the configuration's runs as ``c``, its seeds, its runs): every option as a run takes it."""
    p = inp.p
    seeds = int(p["seeds"]) if isinstance(p["seeds"], int) else len(p["seeds"])
    run = RunConfig.of_sweep(p, g=float(p["g"][0]))
    c = {"integrator": run.integrator, "dt": run.dt, "t_meas": run.t_total - run.t_burn, "t_burn": run.t_burn,
         "init": run.init, "precision": run.precision, "controls": run.controls, "max_lag": run.max_lag,
         "fft_planning": run.fft_planning}
    c["lag"] = largest_lag(c["dt"], run.t_total, c["t_burn"], c["max_lag"])
    return c, seeds, len(p["g"]) * seeds


def print_sources(inp: Inputs, paper_bias: str):
    print("the paper's time-step bias (eem at dt = 1e-6): " + (f"a coupled eem pair, {paper_bias}, where it has the g"
                                                              if inp.paper_pair is not None else "the study's ladder"))
    for q in ("S0", "gamma_dyn"):
        po = observed_order(inp.orders, q)
        print(f"order of the time-step bias of {q}: " + (f"{po[0]:.2f} ± {po[1]:.2f} (observed, --dt-order)" if po
                                                          else "2 (etd2's weak order, not observed)"))


def time_step_biases(inp: Inputs, c, g, n) -> dict:
    """The paper's (``ref``: S(0), Γ^dyn) and the configuration's (``cb``/``cb2``: S(0) central/+2σ; ``pb``: per
    (q, +2σ) from the coupled dt pair, None where it lacks g) relative time-step biases per shell ``n`` at ``g``."""
    zero = np.zeros(len(n))
    ref_pair = {q: pair_bias(inp.paper_pair, g, q, PAPER["integrator"], PAPER["dt"], n, False)
                for q in ("S0", "gamma_dyn")}
    if inp.err is not None:
        ref = tuple(bias_table(inp.err, PAPER["integrator"], PAPER["dt"], n, conservative=False, q=q)
                    for q in ("S0", "gamma_dyn"))
        cb = tuple(bias_table(inp.err, c["integrator"], c["dt"], n, conservative=cons) for cons in (False, True))
    else:
        ref, cb = (zero, zero), (zero, zero)
    if ref_pair["S0"] is not None:               # the paper's own bias from a coupled eem pair at its dt
        ref = (ref_pair["S0"], ref_pair["gamma_dyn"])
    pb = {(q, cons): pair_bias(inp.pair, g, q, c["integrator"], c["dt"], n, cons, orders=inp.orders)
          for q in ("S0", "gamma_dyn") for cons in (False, True)}
    src = "the coupled dt pair (--dt-bias)" if pb[("S0", False)] is not None else \
        ("the study's ladder" if inp.err is not None else "none")
    if pb[("S0", False)] is not None:
        cb = (pb[("S0", False)], pb[("S0", True)])
    return {"ref": ref, "cb": cb, "pb": pb, "src": src, "paper_pair": ref_pair["S0"] is not None}


def start_inputs(inp: Inputs, a, c, g, mc):
    """(mc with S(0)'s variance pooled where the start study has g and --pool-variance, the study's pairs at g,
    the start's deficit b0 of S(0) per shell, the coupled starts' bias {+2σ: term} or None's)."""
    sd = pair_at_g(inp.starts, g)
    scale = inp.scales.get(g, 1.0)
    if sd is not None and not math.isclose(study_scale(inp.starts, g), scale, rel_tol=1e-9):
        raise PaperError(f"--start-bias: {a.start_bias} measured the start scaled by {study_scale(inp.starts, g):g} at "
                         f"g = {g:g}, the configuration starts scaled by {scale:g} (init_scale): give --start-bias the "
                         "study of its start")
    if sd is not None and a.pool_variance:
        mc, change, dof_b = pool_s0_variance(mc, sd)
        n = mc["n"]
        big = np.argmax(np.abs(np.log(change["xfit"])))
        print(f"\ng = {g:g}: S(0)'s variance constants pooled with {a.start_bias}'s {dof_b + 1} stationary runs "
              f"({dof_b} dof a shell; the production's {mc['seeds'] - 1}·k): pooled/production for xfit at |n| = 1, "
              f"√2, 2 {', '.join(f'{x:.2f}' for x in change['xfit'][:3])} (plain "
              f"{', '.join(f'{x:.2f}' for x in change['plain'][:3])}), most at |n| = {n[big]:.3f}: "
              f"{change['xfit'][big]:.2f}, median {np.median(change['xfit']):.2f}")
    n = mc["n"]
    # the start's deficit of S(0): |S_start/S − 1| = |scale·S_SCE/S − 1|
    b0_s = np.abs(start_deficit(mc, scale)) if c["init"] != "flat" else np.ones(len(n))
    sb = {cons: budget_start_bias(sd, n, b0_s, mc["gamma"], S=mc[("S0", "mean")], conservative=cons)
          for cons in (False, True)} if sd is not None and c["init"] == "sce" else {False: None, True: None}
    return mc, b0_s, sb


def paper_errors(mc, q, ref_bias):
    """(stat, bias, total) relative errors of the paper's setting per shell: its plain estimator after the most
    favourable burn-in of t_burn = 0, 0.25, 0.5, 1, 2 shell by shell (not stated in paper.tex: our assumption)."""
    n = mc["n"]
    is_s = q == "S0"
    best = None
    for tb in (0.0, 0.25, 0.5, 1.0, 2.0):
        e3 = budget.errors(mc[(q, "plain")], 1.0, mc["gamma"], ref_bias, np.ones(len(n)) if is_s else np.zeros(len(n)),
                           PAPER["seeds"], 1, PAPER["t_meas"] - tb, tb)
        best = e3 if best is None else tuple(np.where(e3[2] < best[2], x, y) for x, y in zip(e3, best))
    return best


def config_errors(mc, q, c, seeds, qb, sb, b0_s, mis, lag):
    """(stat, bias, total) relative errors of the configuration per shell with the bias ``qb`` and the start's term
    ``sb`` (central or +2σ)."""
    is_s = q == "S0"
    b0 = b0_s if is_s else np.zeros(len(mc["n"]))
    return budget.errors(mc[(q, "xfit")], 1.0, mc["gamma"], qb, b0, seeds, 1, c["t_meas"], c["t_burn"],
                         start_term(is_s, sb, b0_s, mc["gamma"], lag, mis), lag)


def print_shells(mc, label, q, paper, config):
    (st_p, bi_p, tot_p), (st_c, bi_c, tot_c) = paper, config
    n = mc["n"]
    print(f"  {label}: variance gain of the estimator (plain/xfit, median over shells) "
          f"{np.median(mc[(q, 'plain')] / mc[(q, 'xfit')]):.1f}")
    print(f"  {'n':>6s} {'k':>2s} | {'paper stat':>10s} {'bias':>6s} {'total':>6s} | {'config stat':>11s} "
          f"{'bias':>6s} {'total':>6s} | ratio")
    for s_ in range(len(n)):
        print(f"  {n[s_]:6.3f} {mc['k'][s_]:2d} | {100 * st_p[s_]:10.3f} {100 * bi_p[s_]:6.3f} "
              f"{100 * tot_p[s_]:6.3f} | {100 * st_c[s_]:11.3f} {100 * bi_c[s_]:6.3f} {100 * tot_c[s_]:6.3f} | "
              f"{tot_c[s_] / tot_p[s_]:5.2f}")


def _tally_need(need, evaluated, key):
    for e in evaluated:
        k = (e[key], e["t_burn"])
        need[k] = max(need.get(k, 0.0), e["t_meas"])


def derive_q(ctx, q, tot_p, tally):
    """--derive for one g and rate ``q``: the shortest measured time per burn-in meeting each of DERIVE_MODES, for
    the configuration's integrator at dt x DT_FACTORS and with its rates corrected by coupled pairs of
    PAIR_SCALES x the pair file's size; gathered into ``tally`` (the worst over g counts)."""
    inp, c, mc, g, a = ctx["inp"], ctx["c"], ctx["mc"], ctx["g"], ctx["a"]
    n, is_s = mc["n"], q == "S0"
    b0 = ctx["b0_s"] if is_s else np.zeros(len(n))
    lag_d = 0.0 if is_s else mc["lag"]           # a derived setting keeps the production's largest lag (max_lag)
    common = (1.0, mc["gamma"], b0, ctx["seeds"], 1, BURNS, ctx["runs"], a.cores)
    shown = []
    for mode, checks in DERIVE_MODES.items():
        for cons, factor in checks:
            term_d = start_term(is_s, ctx["sb"][cons], ctx["b0_s"], mc["gamma"], lag_d, ctx["mis"])
            cands = []
            for f in DT_FACTORS:                 # the variance constants, measured at the config's dt, as they are
                dt = c["dt"] * f
                b = pair_bias(inp.pair, g, q, c["integrator"], dt, n, cons, orders=inp.orders)
                if b is None:
                    b = bias_table(inp.err, c["integrator"], dt, n, conservative=cons) \
                        if (is_s and inp.err is not None) else np.zeros(len(n))
                cands.append({"integrator": c["integrator"], "dt": dt, "v": mc[(q, "xfit")], "bias": b,
                              "step_cost": ctx["cost"]})
            _, evaluated = budget.cheapest(factor * tot_p, cands, *common, term_d, lag_d)
            _tally_need(tally.need[mode], evaluated, "dt")
            if mode == STRICT and factor == 1.0:
                shown = evaluated
            if c["integrator"] == "etd2" and pair_at_g(inp.pair, g) is not None:
                cands = [{"integrator": c["integrator"], "dt": c["dt"], "v": mc[(q, "xfit")], "step_cost": ctx["cost"],
                          "scale": S_, "bias": pair_bias(inp.pair, g, q, c["integrator"], c["dt"], n, cons,
                                                         residual=S_, orders=inp.orders)} for S_ in PAIR_SCALES]
                _, evaluated = budget.cheapest(factor * tot_p, cands, *common, term_d, lag_d)
                _tally_need(tally.need_c[mode], evaluated, "scale")
                tally.pair_g[g] = pair_steps(inp.pair, g, c["dt"])
    return shown


def project_rate(ctx, q, label, tally):
    """One g, one rate: the paper's and the configuration's errors per shell, printed; the worst ratios and
    (--derive) the shortest runs tallied."""
    mc, bias, is_s = ctx["mc"], ctx["bias"], q == "S0"
    qb, qb2 = bias["cb"] if is_s else (bias["pb"][(q, False)], bias["pb"][(q, True)])
    tally.biased[q] = tally.biased.get(q, False) or is_s or qb is not None
    if qb is None:
        qb = qb2 = np.zeros(len(mc["n"]))
    paper = paper_errors(mc, q, bias["ref"][0 if is_s else 1])
    lag = 0.0 if is_s else ctx["c"]["lag"]
    args = (mc, q, ctx["c"], ctx["seeds"])
    config = config_errors(*args, qb, ctx["sb"][False], ctx["b0_s"], ctx["mis"], lag)
    tot_c2 = config_errors(*args, qb2, ctx["sb"][True], ctx["b0_s"], ctx["mis"], lag)[2]
    tally.worst[q] = max(tally.worst[q], float(np.max(config[2] / paper[2])))
    tally.worst2[q] = max(tally.worst2[q], float(np.max(tot_c2 / paper[2])))
    print_shells(mc, label, q, paper, config)
    if ctx["a"].derive:
        shown = derive_q(ctx, q, paper[2], tally)
        print(f"  shortest measured time per run meeting the paper's {label} at every shell ({STRICT}): "
              + ", ".join(f"{e['t_meas']:.3g} (dt {e['dt']:.3g}, t_burn {e['t_burn']:g})" for e in shown
                          if e["t_burn"] == BURNS[0]) + " (first burn-in shown)")


def project_g(path, inp, a, c, seeds, runs, cost, tally):
    """One g's production file: its constants, biases and start, then both rates (:func:`project_rate`)."""
    mc = measured_constants(path, float(Lattice(K).n_max))
    with xr.open_dataset(path) as d:
        g = float(d.attrs["g"])
    bias = time_step_biases(inp, c, g, mc["n"])
    mc, b0_s, sb = start_inputs(inp, a, c, g, mc)
    print(f"\ng = {g:g} ({mc['seeds']} production seeds of T = {mc['T']:.3g}; k = modes per shell): relative "
          f"error per shell n <= n_max/4 in % (stat | bias incl. burn-in | total), paper vs config; the "
          f"config's time-step bias from {bias['src']}, the paper's from "
          f"{'the coupled eem pair (--paper-bias)' if bias['paper_pair'] else 'the study ladder'}; the "
          f"config's start bias of S(0) from "
          f"{'coupled starts (--start-bias)' if sb[False] is not None else 'the plain burn-in model'}")
    tally.max_lag = mc["max_lag"]
    ctx = {"inp": inp, "a": a, "c": c, "g": g, "mc": mc, "bias": bias, "b0_s": b0_s, "sb": sb, "seeds": seeds,
           "runs": runs, "cost": cost, "mis": mismatch(mc) if a.lag_zero == "own" else None}
    for q, label in (("S0", "S(0) = Γstat"), ("gamma_dyn", "Γdyn" if bias["pb"][("gamma_dyn", False)] is not None
                                              else "Γdyn (statistical only)")):
        project_rate(ctx, q, label, tally)


def print_derived(tally, c, seeds, mc_lag_max, hours_of, a) -> list:
    """The cheapest derived setting per mode, and per mode with the rates corrected by a coupled pair; returned as
    {"mode", "dt", "t_burn", "t_total", "max_lag", "hours"} (those with a pair also "pair_hours")."""
    out = []
    for mode in DERIVE_MODES:
        (dt, tb), T = min(tally.need[mode].items(), key=lambda kv: (kv[1] + kv[0][1]) / kv[0][0])
        out.append({"mode": mode, "dt": dt, "t_burn": tb, "t_total": T + tb, "max_lag": mc_lag_max,
                    "hours": hours_of(T + tb, dt)})
        print(f"derived ({c['integrator']}, {seeds} seeds; Γstat and Γdyn at every shell and g, {mode}): dt = {dt:.3g}, "
              f"t_burn = {tb:g}, t_total = {T + tb:.3g}, max_lag = {mc_lag_max:.3g}: {hours_of(T + tb, dt):.2f} h on "
              f"{a.cores} cores")
    if not tally.need_c[STRICT]:
        return out
    # the pair's cost: per g of the config, that g's pair (the mean of the measured ones where it has none)
    per_g = [tally.pair_g.get(float(x), float(np.mean(list(tally.pair_g.values())))) for x in c["g"]]
    pair_hours = lambda S_: S_ * sum(per_g) * c["cost_plain"] / a.cores / 3600          # noqa: E731
    for mode in DERIVE_MODES:
        hours_c = {k: hours_of(T + k[1], c["dt"]) + pair_hours(k[0]) for k, T in tally.need_c[mode].items()}
        (S_, tb), h = min(hours_c.items(), key=lambda kv: kv[1])
        T = tally.need_c[mode][(S_, tb)]
        if not math.isfinite(h):
            print(f"derived with the rates corrected by a coupled pair ({mode}): no pair size of {PAIR_SCALES} x the "
                  "file's meets the paper at every shell")
            continue
        print(f"derived with the rates corrected by a coupled pair ({c['integrator']} at dt = {c['dt']:.3g} and "
              f"dt/2, {S_:g} x the pair file's realisation-time per g; residual: the correction's error and its "
              f"order's; {mode}): dt = {c['dt']:.3g}, t_burn = {tb:g}, t_total = {T + tb:.3g}, max_lag = "
              f"{mc_lag_max:.3g}: {h:.2f} h on {a.cores} cores (the pairs {pair_hours(S_):.2f} h of it)")
    return out


def step_costs_of(a, c) -> dict:
    """The step costs the projection uses: from ``--costs`` where it timed the configuration's steps (unless
    ``--time``), else timed here (and saved with ``--save-costs``)."""
    found = None if a.time or not a.costs else stepcosts.lookup(a.costs, c, a.derive)
    if found is None:
        if a.costs and not a.time:
            print(f"note: {a.costs} has no session that timed {stepcosts.step_keys(c)['config']!r} beside the "
                  "paper's step: timed here")
        found = stepcosts.timed(c, a.steps, a.derive)
        if a.save_costs:
            stepcosts.save(a.save_costs, found["session"])
    print(f"step cost at K = {stepcosts.K}, R = 1 (CPU us per realisation-step, median of 5 repeats interleaved, "
          f"{found['source']}; FFT planning {c['fft_planning']}): {c['integrator']} with the control variates (controls "
          f"{c['controls']}, {c['precision']} precision) {found['config'] * 1e6:.1f}; eem plain, double (the paper's) "
          f"{found['paper'] * 1e6:.1f}")
    return found


def project(a) -> dict:
    """The budget of ``a.config`` against the paper's, printed as it goes; returned as the table's row: the
    configuration ``c``, ``seeds``, ``runs``, the worst error ratios (central ``worst``, +2σ ``worst2``), ``derived``
    (with ``a.derive``), its ``hours`` and the paper's ``ref_hours`` on ``a.cores`` cores."""
    inp = read_inputs(a)
    print_sources(inp, a.paper_bias)
    c, seeds, runs = configuration(inp, a.config)
    costs = step_costs_of(a, c)
    c.update(g=inp.p["g"], cost_plain=costs["plain"])
    tally = Tally()
    for path in inp.files:
        project_g(path, inp, a, c, seeds, runs, costs["config"], tally)
    for q, label in (("S0", "Γstat"), ("gamma_dyn", "Γdyn")):
        print(f"\nworst ratio of the config's error to the paper's over shells n <= n_max/4 and g, {label}: "
              f"{tally.worst[q]:.2f}" + (f" (with +2σ bias: {tally.worst2[q]:.2f})" if tally.biased.get(q) else ""))
    hours_of = lambda t_total, dt: runs * t_total / dt * costs["config"] / a.cores / 3600      # noqa: E731
    derived = print_derived(tally, c, seeds, tally.max_lag, hours_of, a) if a.derive else []
    ref_hours = runs * PAPER["t_meas"] / PAPER["dt"] * costs["paper"] / a.cores / 3600
    hours = hours_of(c["t_meas"] + c["t_burn"], c["dt"])
    print(f"paper's budget: {runs} runs x {PAPER['t_meas'] / PAPER['dt']:.3g} steps: {ref_hours:.1f} h on {a.cores} cores")
    print(f"projected wall time on {a.cores} cores: {hours:.2f} h ({hours / ref_hours:.3f} of the paper's budget)")
    return {"c": c, "seeds": seeds, "runs": runs, "worst": tally.worst, "worst2": tally.worst2, "derived": derived,
            "hours": hours, "ref_hours": ref_hours, "costs": costs}


def run(a) -> int:
    if a.table:
        from fvk.paper import budgettable

        print(budgettable.table(a))
    else:
        project(a)
    return 0
