"""Error against run time (work–precision) and the linear scene against exact OU.

Runs at a ladder of time steps dt_j = 2^j dt_0 share **one Brownian path**: the noise of a
coarse step is built exactly from the fine steps' noises (:class:`CoupledNoise`; the OU
stochastic convolution over 2h is e^{−λh}·(first half) + (second half)).  The difference of
an observable between two time steps is then nearly free of sampling noise, so the
time-step bias is measured with a small fraction of the run length an independent comparison
would need.  Errors are jackknife estimates over the (independent) realisations, paired across
the ladder.  Costs are CPU seconds per unit simulated time per realisation, from separate
timing runs of the ordinary (uncoupled) engine.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from fvk.run.config import RunConfig
from fvk.run.engine import Divergence, lattice_of
from fvk.sweep.analysis import MIN_POINTS, WINDOW_FLOOR, window_end
from fvk.studies.common import OBSERVABLES, CoupledNoise, jackknife, measured, replicas, representative_shells, step_cost

__all__ = ["ladder", "error_study", "linear_check", "RICHARDSON_ORDERS", "trusted_order", "common_window_rates"]

#: an observed order outside this range is not trusted for the Richardson reference (first order is used)
RICHARDSON_ORDERS = (0.5, 3.0)


def trusted_order(p) -> float:
    """The order a Richardson extrapolation or a dt^p scaling uses: the observed ``p`` inside
    :data:`RICHARDSON_ORDERS`, else 1 (first order; also for None or NaN)."""
    return float(p) if (p is not None and math.isfinite(p) and RICHARDSON_ORDERS[0] <= p <= RICHARDSON_ORDERS[1]) \
        else 1.0


def ladder(K, g, integrator, dt0, levels, t_total, t_burn, R, seed=0, scene="full", progress=True,
           init_amplitude=0.0, init="flat"):
    """Coupled runs at dt0 · 2^j, j = 0..levels-1 (plain estimator, start ``init``).

    Returns dict with n (n_sh,), dt (J,), per-observable "value" (J, n_sh), "err" (J, n_sh) and
    "diff"/"diff_err" (J, n_sh) = value − value at dt0 with paired jackknife errors, "diverged" (J,).
    """
    out = {"dt": dt0 * 2.0 ** np.arange(levels), "diverged": np.zeros(levels, bool)}
    reps_all = []
    n = None
    for j, dt in enumerate(out["dt"]):
        cfg = RunConfig(
            control_variate="none", K=K, g=g, dt=float(dt), t_total=t_total, t_burn=t_burn, realisations=R, seed=seed,
                        integrator=integrator, scene=scene, init_amplitude=init_amplitude, init=init)
        try:
            reps, n, wall = measured(cfg, noise=lambda lat, idx, lam, j=j: CoupledNoise(lat, seed, idx, lam, dt0, 2**j))
        except Divergence as e:
            out["diverged"][j] = True
            reps_all.append(None)
            if progress:
                print(f"  {integrator} K={K} dt={dt:.3g}: diverged ({e})", file=sys.stderr, flush=True)
            continue
        reps_all.append(reps)
        if progress:
            print(f"  {integrator} K={K} g={g} {scene} dt={dt:.3g}: {cfg.n_steps} steps x {R} in "
                  f"{wall:.1f} s", file=sys.stderr, flush=True)
    out["n"] = n
    ran = [r for r in reps_all if r is not None]
    if ran:                                     # Γ^dyn of every level on one window: "gamma_dyn_cw"
        cw, out["common_t"], out["common_S"] = common_window_rates(ran)
        for r, x in zip(ran, cw):
            r["gamma_dyn_cw"] = x
    out["reps"] = reps_all                      # per level: {observable: [full, leave-one-out...]} or None
    base = reps_all[0]
    for name in OBSERVABLES:
        val = np.full((levels, len(n)), np.nan)
        err, diff, derr = val.copy(), val.copy(), val.copy()
        for j, reps in enumerate(reps_all):
            if reps is None:
                continue
            val[j], err[j] = jackknife(reps[name])
            if base is not None:
                diff[j], derr[j] = jackknife(reps[name] - base[name])
        out[name] = {"value": val, "err": err, "diff": diff, "diff_err": derr}
    return out


def common_window_rates(reps):
    """Γ^dyn of every level and jackknife replica fitted on one set of lag *times* and one window, so that the
    levels' difference carries no jump of a window edge: the times every level has (the decimating correlator's
    lags are closed under doubling, so the coarsest level's times are the finer ones' too), the window from the
    finest level's mean (lags before S/S(0) first falls below the central floor), an unweighted straight line to
    log S as fvk.sweep.analysis.fit_decay.  Returns ([(R+1, n_sh) per level], common times, S (level, R, time, n_sh))."""
    tc = reps[-1]["t"]
    for r in reps:
        tc = tc[np.isclose(tc[:, None], r["t"][None, :], rtol=1e-9, atol=0).any(axis=1)]
    S_c = np.array([r["S_t"][:, [int(np.flatnonzero(np.isclose(r["t"], x, rtol=1e-9, atol=0))[0]) for x in tc]]
                    for r in reps])                                    # (level, R, time, n_sh)
    m0 = S_c[0].mean(axis=0)
    ends = [window_end(m0[:, k] / m0[0, k], WINDOW_FLOOR) if m0[0, k] > 0 else 0 for k in range(m0.shape[1])]
    out = []
    for S_r in S_c:
        rows = np.array(replicas(S_r))                                 # full, leave-one-out...
        g = np.full((len(rows), m0.shape[1]), np.nan)
        for k, e in enumerate(ends):
            if e >= MIN_POINTS:
                g[:, k] = -np.polyfit(tc[:e], np.log(rows[:, :e, k]).T, 1)[0]
        out.append(g)
    return out, tc, S_c


def _order(diff1, diff2):
    """Observed order p from X(dt) = X0 + a dt^p: diff2/diff1 = 2^p + 1 (NaN if not resolved)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = diff2 / diff1 - 1.0
        return np.where(r > 0, np.log2(np.where(r > 0, r, 1.0)), np.nan)


def error_study(spec, progress=True):
    """The work–precision study of ``spec`` (see config/studies.yaml): an xarray Dataset."""
    g = float(spec["g"])
    integrators = list(spec["integrators"])
    Ks = [int(c["K"]) for c in spec["cases"]]
    levels = max(int(c["levels"]) for c in spec["cases"])
    n_sh_max = max(len(lattice_of(RunConfig(K=K)).shells()[0]) for K in Ks)
    shape = (len(Ks), len(integrators), levels)
    out = {"data": {k: np.full(shape + (n_sh_max,), np.nan) for o in OBSERVABLES
                    for k in (o, f"{o}_err", f"{o}_bias", f"{o}_bias_err")},
           "dt": np.full(shape, np.nan), "cost": np.full(shape, np.nan),
           "order": {o: np.full(shape[:2], np.nan) for o in OBSERVABLES},
           "n": np.full((len(Ks), n_sh_max), np.nan), "rep": np.zeros((len(Ks), 3), np.int64)}
    for a, case in enumerate(spec["cases"]):
        K, L = int(case["K"]), int(case["levels"])
        out["rep"][a] = list(representative_shells(lattice_of(RunConfig(K=K))).values())
        for b, name in enumerate(integrators):
            res = ladder(K, g, name, float(case["dt0"]), L, float(case["t_total"]), float(case["t_burn"]),
                         int(case["realisations"]), seed=int(spec.get("seed", 0)), progress=progress)
            _store_ladder(out, a, b, res, K, g, name, L, int(case["realisations"]))
    return _error_dataset(out, Ks, integrators, levels, n_sh_max, g)


def _store_ladder(out, a, b, res, K, g, name, L, realisations):
    """One ladder's values, errors, Richardson biases, costs and observed orders into ``out`` at (a, b)."""
    S = len(res["n"])
    out["n"][a, :S] = res["n"]
    out["dt"][a, b, :L] = res["dt"]
    for j in range(L):
        if not res["diverged"][j]:
            cfg = RunConfig(control_variate="none", K=K, g=g, dt=float(res["dt"][j]), realisations=realisations,
                            integrator=name)
            out["cost"][a, b, j] = step_cost(cfg) / res["dt"][j]
    top = out["rep"][a, 2]
    data = out["data"]
    for o in OBSERVABLES:
        r = res[o]
        p = float(_order(r["diff"][1, top], r["diff"][2, top])) if L >= 3 else math.nan
        out["order"][o][a, b] = p
        # Richardson: X(dt0) − X0 ≈ diff(2 dt0)/(2^p − 1); first order assumed when p is unresolved
        pe = trusted_order(p)
        corr = r["diff"][1] / (2.0**pe - 1.0)
        corr_err = r["diff_err"][1] / (2.0**pe - 1.0)
        data[o][a, b, :L, :S] = r["value"]
        data[f"{o}_err"][a, b, :L, :S] = r["err"]
        data[f"{o}_bias"][a, b, :L, :S] = r["diff"] + corr
        data[f"{o}_bias_err"][a, b, :L, :S] = np.hypot(r["diff_err"], corr_err)


def _error_dataset(out, Ks, integrators, levels, n_sh_max, g):
    import xarray as xr

    coords = {"K": Ks, "integrator": integrators, "level": np.arange(levels), "shell": np.arange(n_sh_max),
              "role": ["low", "mid", "top"]}
    ds = xr.Dataset(coords=coords)
    ds["dt"] = (("K", "integrator", "level"), out["dt"], {"long_name": "time step", "units": "1"})
    ds["cost"] = (("K", "integrator", "level"), out["cost"],
                  {"long_name": "CPU seconds per unit simulated time per realisation", "units": "s"})
    ds["n"] = (("K", "shell"), out["n"], {"long_name": "shell radius |n|"})
    ds["representative"] = (("K", "role"), out["rep"], {"long_name": "shell index of the lowest, middle, top shell"})
    data = out["data"]
    for o in OBSERVABLES:
        ds[o] = (("K", "integrator", "level", "shell"), data[o], {"long_name": f"{o}, realisation mean"})
        ds[f"{o}_err"] = (ds[o].dims, data[f"{o}_err"], {"long_name": f"statistical error of {o} (jackknife)"})
        ds[f"{o}_bias"] = (ds[o].dims, data[f"{o}_bias"],
                           {"long_name": f"time-step bias of {o} against the Richardson-extrapolated dt -> 0 value"})
        ds[f"{o}_bias_err"] = (ds[o].dims, data[f"{o}_bias_err"],
                               {"long_name": f"error of {o}_bias (paired jackknife, coupled noise)"})
        ds[f"{o}_order"] = (("K", "integrator"), out["order"][o],
                            {"long_name": f"observed order of the {o} bias (top shell)"})
    ds.attrs.update({"g": g, "method": "coupled Brownian paths across dt ladders dt0*2^j; see fvk/studies/ladder.py"})
    return ds


def linear_check(spec, progress=True):
    """Linear scene against the exact OU values: z-scores of S(0) and the bias for every integrator.

    Runs start in the exact stationary law (init amplitude 1/sqrt(2g): S_n = 1/(2 g n²)), so the
    slow shells (relaxation time 1/(g n^4) = 10 at n = 1, g = 0.1) need no burn-in."""
    import xarray as xr

    g = float(spec["g"])
    case = spec["linear"]
    K, L = int(case["K"]), int(case["levels"])
    rows = []
    for name in spec["integrators"]:
        res = ladder(K, g, name, float(case["dt0"]), L, float(case["t_total"]), float(case["t_burn"]),
                     int(case["realisations"]), scene="linear", progress=progress,
                     init_amplitude=1.0 / math.sqrt(2 * g))
        exact = 1.0 / (2 * g * res["n"] ** 2)
        r = res["S0"]
        rows.append(((r["value"] - exact) / exact, r["err"] / exact, res["dt"]))
    rel = np.array([x[0] for x in rows])
    err = np.array([x[1] for x in rows])
    ds = xr.Dataset(coords={"integrator": list(spec["integrators"]), "level": np.arange(L), "n": res["n"]},
                    attrs={"realisations": int(case["realisations"]), "K": K, "g": g})
    ds["dt"] = (("integrator", "level"), np.array([x[2] for x in rows]))
    ds["S0_rel_error"] = (("integrator", "level", "n"), rel, {"long_name": "S(0)/S_exact − 1, linear scene"})
    ds["S0_rel_sigma"] = (("integrator", "level", "n"), err, {"long_name": "statistical σ of S0_rel_error"})
    return ds
