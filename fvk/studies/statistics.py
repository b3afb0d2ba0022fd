"""Statistical error against simulated time, and single against double precision."""

from __future__ import annotations

import sys

import numpy as np

from fvk.run.config import RunConfig
from fvk.studies.common import OBSERVABLES, jackknife, measured, step_cost

__all__ = ["stat_error_study", "precision_study"]


def stat_error_study(spec, progress=True):
    """Statistical error of Γ^dyn and Γ^stat against simulated time T (jackknife over realisations)."""
    import xarray as xr

    g = float(spec["g"])
    case = spec["statistics"]
    K, Ts = int(case["K"]), [float(t) for t in case["t_measure"]]
    vals = []
    for T in Ts:
        cfg = RunConfig(control_variate="none", K=K, g=g, dt=float(case["dt"]), t_total=T + float(case["t_burn"]),
                        t_burn=float(case["t_burn"]), realisations=int(case["realisations"]),
                        integrator=case["integrator"], seed=int(spec.get("seed", 0)))
        reps, n, wall = measured(cfg)
        vals.append([jackknife(reps[o]) for o in ("gamma_dyn", "gamma_stat")])
        if progress:
            print(f"  statistics T={T:g}: {cfg.n_steps} steps in {wall:.1f} s", file=sys.stderr, flush=True)
    ds = xr.Dataset(coords={"T": Ts, "n": n})
    for i, o in enumerate(("gamma_dyn", "gamma_stat")):
        ds[o] = (("T", "n"), np.array([v[i][0] for v in vals]))
        ds[f"{o}_err"] = (("T", "n"), np.array([v[i][1] for v in vals]),
                          {"long_name": f"statistical error of {o} (jackknife over realisations)"})
    ds.attrs.update({"K": K, "g": g, "dt": float(case["dt"]), "integrator": case["integrator"],
                     "realisations": int(case["realisations"])})
    return ds


def precision_study(spec, progress=True):
    """Single against double precision on the same noise: differences of S(0), Γ^dyn, Γ^stat per
    shell in units of the double run's statistical error, and the step-cost ratio."""
    import xarray as xr

    case = spec["precision"]
    K, g, dt = int(case["K"]), float(spec["g"]), float(case["dt"])
    R = int(case["realisations"])
    reps, cost = {}, {}
    for prec in ("double", "single"):
        cfg = RunConfig(
            control_variate="none", K=K, g=g, dt=dt, t_total=float(case["t_total"]), t_burn=float(case["t_burn"]),
                        realisations=R, integrator=case["integrator"], seed=int(spec.get("seed", 0)), precision=prec)
        reps[prec], n, wall = measured(cfg)
        cost[prec] = step_cost(cfg, steps=100)
        if progress:
            print(f"  precision {prec}: {cfg.n_steps} steps x {R} in {wall:.1f} s, "
                  f"{cost[prec] * 1e6:.0f} us per realisation-step", file=sys.stderr, flush=True)
    ds = xr.Dataset(coords={"n": n})
    for o in OBSERVABLES:
        vd, ed = jackknife(reps["double"][o])
        vs, es = jackknife(reps["single"][o])
        dd, de = jackknife(reps["single"][o] - reps["double"][o])
        ds[f"{o}_double"], ds[f"{o}_double_err"] = ("n", vd), ("n", ed)
        ds[f"{o}_single"], ds[f"{o}_single_err"] = ("n", vs), ("n", es)
        ds[f"{o}_diff"] = ("n", dd, {"long_name": "single − double, same noise"})
        ds[f"{o}_diff_err"] = ("n", de, {"long_name": "paired jackknife error of the difference"})
    ds.attrs.update({"K": K, "g": g, "dt": dt, "integrator": case["integrator"], "realisations": R,
                     "cost_double_s": cost["double"], "cost_single_s": cost["single"],
                     "speedup": cost["double"] / cost["single"]})
    return ds
