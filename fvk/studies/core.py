"""Studies: error against run time (work–precision) and the numerical-stability map.

Error against run time
----------------------
Runs at a ladder of time steps dt_j = 2^j dt_0 share **one Brownian path**: the noise of a
coarse step is built exactly from the fine steps' noises (:class:`CoupledNoise`; the OU
stochastic convolution over 2h is e^{−λh}·(first half) + (second half)).  The difference of
an observable between two time steps is then nearly free of sampling noise, so the
time-step bias is measured with a small fraction of the run length an independent comparison
would need.  Errors are jackknife estimates over the (independent) realisations, paired across
the ladder.  Costs are CPU seconds per unit simulated time per realisation, from separate
timing runs of the ordinary (uncoupled) engine.

Stability map
-------------
For each (g, K, integrator), dt = m · dt_max^pred (:func:`fvk.run.engine.predicted_dt_max`) over a
geometric ladder of m: each case is run through :func:`fvk.run.run` with an output file; the
outcome is "stable" (output written, all finite) or "diverged" (the divergence message, no
output) — anything else is a failure of the engine.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import tempfile
import time

import numpy as np

from fvk.sweep.analysis import fit_decay
from fvk.run.config import RunConfig
from fvk.run.engine import Divergence, Ensemble, lattice_of, predicted_dt_max
from fvk.numerics.integrators import ou_coefficients
from fvk.numerics.noise import NoiseSource

__all__ = ["CoupledNoise", "ladder", "step_cost", "stability_case", "stability_map", "representative_shells"]


class CoupledNoise:
    """Standard normals for steps of ``factor`` × ``dt_fine``, built from the fine steps' noise.

    With E = e^{−λ dt_f} and σ_f² = n² (1 − E²)/(2λ), the exact OU noise of one coarse step is
    Σ_j E^{f−1−j} σ_f Z_j and has variance σ_c² = n² (1 − E^{2f})/(2λ): dividing by σ_c gives a
    standard normal, the one the coarse run's integrator expects.  λ is the run's exactly
    integrated rate (g n^4, or the SCE Γ for "sce" schemes), so the coupling is exact for each.
    """

    def __init__(self, lattice, seed, indices, lam, dt_fine, factor):
        self.src = NoiseSource(lattice, seed, indices)
        self.factor = int(factor)
        if self.factor < 1 or abs(factor - self.factor) > 1e-9:
            raise ValueError(f"coupling factor must be a positive integer, not {factor}")
        self.E, self.sig = ou_coefficients(lattice, lam, dt_fine)
        _, sig_c = ou_coefficients(lattice, lam, dt_fine * self.factor)
        self.inv = np.divide(1.0, sig_c, out=np.zeros_like(sig_c), where=sig_c > 0)
        self._acc = np.zeros((len(indices),) + lattice.shape, np.complex128)

    def next(self):
        acc = self._acc
        acc[...] = 0
        for _ in range(self.factor):
            acc *= self.E
            acc += self.sig * self.src.next()
        return acc * self.inv


def representative_shells(lat):
    """Indices of the lowest, middle and top shells (|n| = 1, ≈ n_max/2, largest)."""
    n, _, _ = lat.shells()
    n = np.asarray(n, float)
    mid = int(np.argmin(np.abs(n - n.max() / 2)))
    return {"low": 0, "mid": mid, "top": len(n) - 1}


def _observables(ens):
    """Per-realisation shell S(0) (R, S) and, for the realisation mean and its jackknife
    replicas, Γ^dyn and Γ^stat: dict of arrays (R+1, S), row 0 the full mean."""
    lags, sums, counts = ens.result()
    sums = sums[..., :ens.m]                                 # the plain estimate (a shadow follows it)
    S_r = sums / counts[None, :, None]                       # (R, Q, m)
    W, n = ens.lat.shell_matrix(ens.sel)
    S_r = np.einsum("sm,rqm->rqs", W, S_r)                   # (R, Q, S)
    R = S_r.shape[0]
    mean = S_r.mean(axis=0)
    reps = [mean] + [(mean * R - S_r[r]) / (R - 1) for r in range(R)] if R > 1 else [mean]
    t = lags * ens.cfg.dt
    S0 = np.array([x[0] for x in reps])
    gd = np.array([fit_decay(t, x.T) for x in reps])
    return {"S0": S0, "gamma_dyn": gd, "gamma_stat": n**2 / (2 * S0)}, n


def _jackknife(reps):
    """(value, error) from rows [full, leave-one-out...] along axis 0."""
    full, loo = reps[0], reps[1:]
    R = len(loo)
    if R < 2:
        return full, np.full_like(full, np.nan)
    return full, np.sqrt((R - 1) / R * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0))


def _measured(cfg, coupling=None):
    """Run ``cfg``'s ensemble to its end (``coupling(ens)``: a noise source to use instead of the
    ensemble's own); (observables as in _observables, n, wall seconds).  Raises Divergence."""
    ens = Ensemble(cfg, range(cfg.realisations))
    if coupling is not None:
        ens.noise = coupling(ens)
    t0 = time.monotonic()
    ens.advance(cfg.n_steps)
    ens.check()
    reps, n = _observables(ens)
    return reps, n, time.monotonic() - t0


def ladder(K, g, integrator, dt0, levels, t_total, t_burn, R, seed=0, scene="full", progress=True,
           init_amplitude=0.0):
    """Coupled runs at dt0 · 2^j, j = 0..levels-1.

    Returns dict with n (S,), dt (J,), per-observable "value" (J, S), "err" (J, S) and
    "diff"/"diff_err" (J, S) = value − value at dt0 with paired jackknife errors, "diverged" (J,).
    """
    out = {"dt": dt0 * 2.0 ** np.arange(levels), "diverged": np.zeros(levels, bool)}
    reps_all = []
    n = None
    for j, dt in enumerate(out["dt"]):
        cfg = RunConfig(
            control_variate="none", K=K, g=g, dt=float(dt), t_total=t_total, t_burn=t_burn, realisations=R, seed=seed,
                        integrator=integrator, scene=scene, init_amplitude=init_amplitude)
        try:
            reps, n, wall = _measured(cfg, lambda ens, j=j: CoupledNoise(ens.lat, seed, range(R), ens.stepper.lam,
                                                                       dt0, 2**j))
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
    base = reps_all[0]
    for name in ("S0", "gamma_dyn", "gamma_stat"):
        val = np.full((levels, len(n)), np.nan)
        err, diff, derr = val.copy(), val.copy(), val.copy()
        for j, reps in enumerate(reps_all):
            if reps is None:
                continue
            val[j], err[j] = _jackknife(reps[name])
            if base is not None:
                diff[j], derr[j] = _jackknife(reps[name] - base[name])
        out[name] = {"value": val, "err": err, "diff": diff, "diff_err": derr}
    return out


def interleaved(ensembles: dict, steps: int, repeats: int) -> dict:
    """Median CPU seconds per realisation-step of each ensemble, advanced ``steps`` at a time in turn
    ``repeats`` times (so machine noise hits all of them alike)."""
    times = {k: [] for k in ensembles}
    for _ in range(repeats):
        for k, e in ensembles.items():
            c0 = time.process_time()
            e.advance(steps)
            times[k].append((time.process_time() - c0) / (steps * e.R))
    return {k: float(np.median(v)) for k, v in times.items()}


def step_cost(cfg, steps=200, repeats=3):
    """Median CPU seconds per realisation-step of ``cfg``'s ordinary engine (after a warm-up)."""
    cfg = dataclasses.replace(cfg, t_total=cfg.dt * (steps * (repeats + 1) + 1), t_burn=0.0)
    ens = Ensemble(cfg, range(cfg.realisations))
    ens.advance(steps // 4)
    return interleaved({0: ens}, steps, repeats)[0]


# ---------------------------------------------------------------------- stability
def stability_case(K, g, integrator, dt, steps, seed=0, workdir=None):
    """Run one case through fvk.run.run with an output file.

    Returns (outcome, message): "stable" (output written, finite), "diverged" (the message; no
    output written).  Raises AssertionError on a corrupt outcome (NaN written, or a torn file).
    """
    from fvk.run.driver import run

    cfg = RunConfig(
        control_variate="none", K=K, g=g, dt=dt, t_total=dt * (steps + 0.5), t_burn=0.0, realisations=1, seed=seed,
                    integrator=integrator, observables="static")
    with tempfile.TemporaryDirectory(dir=workdir) as d:
        out = os.path.join(d, "case.nc")
        try:
            ds = run(cfg, out=out, checkpoint=None, progress=False)
        except Divergence as e:
            left = os.listdir(d)
            if left:
                raise RuntimeError(f"a divergence left files behind: {left}") from e
            return "diverged", str(e)
        if not os.path.exists(out):
            raise RuntimeError("no output although the run finished")
        on = ~np.isnan(ds.S_mode.values[..., 0])           # NaN marks only the modes off the lattice
        if not (np.isfinite(ds.S_mode.values[on]).all() and np.isfinite(ds.S.values).all()):
            raise RuntimeError("non-finite values in a written output")
        return "stable", ""


def stability_map(gs, Ks, integrators, multiples, steps, progress=True):
    """Outcomes over (g, K, integrator, m); returns a dict of arrays plus the limits."""
    shape = (len(gs), len(Ks), len(integrators), len(multiples))
    stable = np.zeros(shape, bool)
    pred = np.zeros(shape[:3])
    observed = np.full(shape[:3], np.nan)            # geometric midpoint of the bracketing multiples
    messages = np.empty(shape, object)
    for a, g in enumerate(gs):
        for b, K in enumerate(Ks):
            for c, name in enumerate(integrators):
                cfg = RunConfig(K=K, g=g, dt=1.0, t_total=2.0, t_burn=0.0, realisations=1, integrator=name)
                dtp = predicted_dt_max(cfg)
                pred[a, b, c] = dtp
                t0 = time.monotonic()
                for d, m in enumerate(multiples):
                    outcome, msg = stability_case(K, g, name, m * dtp, steps)
                    stable[a, b, c, d] = outcome == "stable"
                    messages[a, b, c, d] = msg
                ok = stable[a, b, c]
                first_bad = np.nonzero(~ok)[0]
                if len(first_bad) and first_bad[0] > 0:
                    i = first_bad[0]
                    observed[a, b, c] = math.sqrt(multiples[i - 1] * multiples[i]) * dtp
                if progress:
                    row = "".join("s" if s else "x" for s in ok)
                    print(f"  g={g:g} K={K} {name}: dt_pred={dtp:.3g} [{row}] ({time.monotonic() - t0:.1f} s)",
                          file=sys.stderr, flush=True)
    return {"stable": stable, "predicted": pred, "observed": observed, "messages": messages}


# ---------------------------------------------------------------------- drivers → datasets
OBSERVABLES = ("S0", "gamma_dyn", "gamma_stat")


def _order(diff1, diff2):
    """Observed order p from X(dt) = X0 + a dt^p: diff2/diff1 = 2^p + 1 (NaN if not resolved)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = diff2 / diff1 - 1.0
        return np.where(r > 0, np.log2(np.where(r > 0, r, 1.0)), np.nan)


def error_study(spec, progress=True):
    """The work–precision study of ``spec`` (see config/studies.yaml): an xarray Dataset."""
    import xarray as xr

    g = float(spec["g"])
    integrators = list(spec["integrators"])
    Ks = [int(c["K"]) for c in spec["cases"]]
    levels = max(int(c["levels"]) for c in spec["cases"])
    S_max = max(len(lattice_of(RunConfig(K=K)).shells()[0]) for K in Ks)
    shape = (len(Ks), len(integrators), levels)
    data = {k: np.full(shape + (S_max,), np.nan) for o in OBSERVABLES
            for k in (o, f"{o}_err", f"{o}_bias", f"{o}_bias_err")}
    dt = np.full(shape, np.nan)
    cost = np.full(shape, np.nan)
    order = {o: np.full(shape[:2], np.nan) for o in OBSERVABLES}
    nval = np.full((len(Ks), S_max), np.nan)
    rep = np.zeros((len(Ks), 3), np.int64)
    for a, case in enumerate(spec["cases"]):
        K, L = int(case["K"]), int(case["levels"])
        lat = lattice_of(RunConfig(K=K))
        rep[a] = list(representative_shells(lat).values())
        for b, name in enumerate(integrators):
            res = ladder(K, g, name, float(case["dt0"]), L, float(case["t_total"]), float(case["t_burn"]),
                         int(case["realisations"]), seed=int(spec.get("seed", 0)), progress=progress)
            S = len(res["n"])
            nval[a, :S] = res["n"]
            dt[a, b, :L] = res["dt"]
            for j in range(L):
                if not res["diverged"][j]:
                    cfg = RunConfig(
                        control_variate="none", K=K, g=g, dt=float(res["dt"][j]), realisations=int(case["realisations"]),
                                    integrator=name)
                    cost[a, b, j] = step_cost(cfg) / res["dt"][j]
            top = rep[a, 2]
            for o in OBSERVABLES:
                r = res[o]
                p = float(_order(r["diff"][1, top], r["diff"][2, top])) if L >= 3 else math.nan
                order[o][a, b] = p
                # Richardson: X(dt0) − X0 ≈ diff(2 dt0)/(2^p − 1); first order assumed when p is unresolved
                pe = p if (math.isfinite(p) and 0.5 <= p <= 3.0) else 1.0
                corr = r["diff"][1] / (2.0**pe - 1.0)
                corr_err = r["diff_err"][1] / (2.0**pe - 1.0)
                data[o][a, b, :L, :S] = r["value"]
                data[f"{o}_err"][a, b, :L, :S] = r["err"]
                data[f"{o}_bias"][a, b, :L, :S] = r["diff"] + corr
                data[f"{o}_bias_err"][a, b, :L, :S] = np.hypot(r["diff_err"], corr_err)
    coords = {"K": Ks, "integrator": integrators, "level": np.arange(levels), "shell": np.arange(S_max),
              "role": ["low", "mid", "top"]}
    ds = xr.Dataset(coords=coords)
    ds["dt"] = (("K", "integrator", "level"), dt, {"long_name": "time step", "units": "1"})
    ds["cost"] = (("K", "integrator", "level"), cost,
                  {"long_name": "CPU seconds per unit simulated time per realisation", "units": "s"})
    ds["n"] = (("K", "shell"), nval, {"long_name": "shell radius |n|"})
    ds["representative"] = (("K", "role"), rep, {"long_name": "shell index of the lowest, middle, top shell"})
    for o in OBSERVABLES:
        ds[o] = (("K", "integrator", "level", "shell"), data[o], {"long_name": f"{o}, realisation mean"})
        ds[f"{o}_err"] = (ds[o].dims, data[f"{o}_err"], {"long_name": f"statistical error of {o} (jackknife)"})
        ds[f"{o}_bias"] = (ds[o].dims, data[f"{o}_bias"],
                           {"long_name": f"time-step bias of {o} against the Richardson-extrapolated dt -> 0 value"})
        ds[f"{o}_bias_err"] = (ds[o].dims, data[f"{o}_bias_err"],
                               {"long_name": f"error of {o}_bias (paired jackknife, coupled noise)"})
        ds[f"{o}_order"] = (("K", "integrator"), order[o], {"long_name": f"observed order of the {o} bias (top shell)"})
    ds.attrs.update({"g": g, "method": "coupled Brownian paths across dt ladders dt0*2^j; see fvk/studies/core.py"})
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
        reps, n, wall = _measured(cfg)
        vals.append([_jackknife(reps[o]) for o in ("gamma_dyn", "gamma_stat")])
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
        reps[prec], n, wall = _measured(cfg)
        cost[prec] = step_cost(cfg, steps=100)
        if progress:
            print(f"  precision {prec}: {cfg.n_steps} steps x {R} in {wall:.1f} s, "
                  f"{cost[prec] * 1e6:.0f} us per realisation-step", file=sys.stderr, flush=True)
    ds = xr.Dataset(coords={"n": n})
    for o in OBSERVABLES:
        vd, ed = _jackknife(reps["double"][o])
        vs, es = _jackknife(reps["single"][o])
        dd, de = _jackknife(reps["single"][o] - reps["double"][o])
        ds[f"{o}_double"], ds[f"{o}_double_err"] = ("n", vd), ("n", ed)
        ds[f"{o}_single"], ds[f"{o}_single_err"] = ("n", vs), ("n", es)
        ds[f"{o}_diff"] = ("n", dd, {"long_name": "single − double, same noise"})
        ds[f"{o}_diff_err"] = ("n", de, {"long_name": "paired jackknife error of the difference"})
    ds.attrs.update({"K": K, "g": g, "dt": dt, "integrator": case["integrator"], "realisations": R,
                     "cost_double_s": cost["double"], "cost_single_s": cost["single"],
                     "speedup": cost["double"] / cost["single"]})
    return ds


def stability_dataset(spec, progress=True):
    import xarray as xr

    m = stability_map(spec["g"], spec["K"], spec["integrators"], spec["multiples"], int(spec["steps"]), progress)
    ds = xr.Dataset(coords={"g": [float(g) for g in spec["g"]], "K": [int(k) for k in spec["K"]],
                            "integrator": list(spec["integrators"]), "multiple": [float(x) for x in spec["multiples"]]})
    ds["stable"] = (("g", "K", "integrator", "multiple"), m["stable"].astype(np.int8),
                    {"long_name": f"1: {spec['steps']} steps, output finite; 0: stopped with the divergence message"})
    ds["message"] = (("g", "K", "integrator", "multiple"), m["messages"].astype(str))
    ds["dt_predicted"] = (("g", "K", "integrator"), m["predicted"], {"long_name": "c / max|Γ_SCE − λ|"})
    ds["dt_observed"] = (("g", "K", "integrator"), m["observed"],
                         {"long_name": "observed limit: geometric mean of the bracketing multiples × dt_predicted"})
    ds.attrs["steps"] = int(spec["steps"])
    return ds


# ---------------------------------------------------------------------- report
def _entries(err_ds):
    """(K, integrator, ladder entry) for every time step of the error study's ladders."""
    for K in err_ds.K.values:
        for name in err_ds.integrator.values:
            d = err_ds.sel(K=K, integrator=name)
            for j in d.level.values:
                dj = d.sel(level=j)
                if np.isfinite(float(dj.dt)):
                    yield int(K), str(name), dj


def recommend(err_ds, target=0.01, observables=OBSERVABLES):
    """Per K: the cheapest (integrator, dt) of the ladder whose estimated bias of S(0), Γ^dyn and
    Γ^stat is below ``target`` (relative) in every shell where it is resolved (σ_bias < target/2).
    (A 2σ upper bound below 1 % is out of reach for Γ^dyn: its fit window moves with dt, a ~0.3 %
    jitter per shell that the coupled noise does not remove.)
    Returns a list of dicts (K, integrator, dt, cost, worst, worst 2σ bound, unresolved shells)."""
    best = {int(K): {"K": int(K), "integrator": None} for K in err_ds.K.values}
    for K, name, dj in _entries(err_ds):
        if not np.isfinite(float(dj.cost)):
            continue
        worst, bound, unresolved, ok = 0.0, 0.0, set(), True
        for o in observables:
            val = np.abs(dj[o].values)
            rel = np.abs(dj[f"{o}_bias"].values) / val
            sig = dj[f"{o}_bias_err"].values / val
            use = np.isfinite(rel) & np.isfinite(sig)
            res = use & (sig < target / 2)
            unresolved |= {float(v) for v in dj.n.values[use & ~res]}
            if np.any(rel[res] > target):
                ok = False
            if res.any():
                worst = max(worst, float(np.max(rel[res])))
                bound = max(bound, float(np.max(rel[res] + 2 * sig[res])))
        if ok and (best[K]["integrator"] is None or float(dj.cost) < best[K]["cost"]):
            best[K] = {"K": K, "integrator": name, "dt": float(dj.dt), "cost": float(dj.cost),
                       "worst": worst, "bound": bound, "unresolved": sorted(unresolved)}
    return list(best.values())


def report(err_ds, lin_ds, stat_ds, stab_ds, prec_ds, outdir, paper_dt=1e-6, cv_ds=None):
    """Figures and summary.md of the studies (with ``cv_ds``, the control-variate study too)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fvk.io import write_text
    from fvk.sweep.plots import save_figure

    os.makedirs(outdir, exist_ok=True)
    lines = ["# fvk studies", ""]
    # --- work-precision
    fig, axes = plt.subplots(len(err_ds.K), 2, figsize=(10, 4 * len(err_ds.K)), squeeze=False)
    for a, K in enumerate(err_ds.K.values):
        reps = err_ds.representative.sel(K=K).values
        for b, o in enumerate(("S0", "gamma_dyn")):
            ax = axes[a, b]
            for name in err_ds.integrator.values:
                d = err_ds.sel(K=K, integrator=name)
                val = np.abs(d[o].isel(shell=reps))
                rel = np.abs(d[f"{o}_bias"].isel(shell=reps)) / val
                resolved = d[f"{o}_bias_err"].isel(shell=reps) / val < 0.005      # as in recommend()
                y = rel.where(resolved).max("shell").values
                p = float(d[f"{o}_order"])
                ax.loglog(d.cost.values, y, "o-", label=f"{name} (p = {p:.2f})")
            ax.axhline(0.01, color="k", lw=0.8, ls=":")
            ax.set_xlabel("CPU s per unit simulated time per realisation")
            ax.set_ylabel(f"max relative bias of {o}\n(low/mid/top shells where resolved)")
            ax.set_title(f"K = {K}, g = {float(err_ds.attrs['g']):g}")
            ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, outdir, "work_precision.png")

    lines += ["## Time-step bias (coupled Brownian paths, Richardson reference)", "",
              "| K | integrator | dt | CPU s / unit time | S(0) bias low/mid/top | Γdyn bias low/mid/top |",
              "|---|---|---|---|---|---|"]
    for K, name, dj in _entries(err_ds):
        reps = err_ds.representative.sel(K=K).values
        cells = []
        for o in ("S0", "gamma_dyn"):
            v = np.abs(dj[o].values[reps])
            b, e = dj[f"{o}_bias"].values[reps] / v, dj[f"{o}_bias_err"].values[reps] / v
            cells.append(" / ".join(f"{100 * x:+.2f}±{100 * y:.2f}%" for x, y in zip(b, e)))
        cost = float(dj.cost)
        lines.append(f"| {K} | {name} | {float(dj.dt):.3g} | "
                     f"{'diverged' if not np.isfinite(cost) else f'{cost:.3g}'} | {cells[0]} | {cells[1]} |")
    lines += ["", "Observed orders (top shell): " + "; ".join(
        f"K={K} {name}: S(0) {float(err_ds.S0_order.sel(K=K, integrator=name)):.2f}, "
        f"Γdyn {float(err_ds.gamma_dyn_order.sel(K=K, integrator=name)):.2f}"
        for K in err_ds.K.values for name in err_ds.integrator.values), ""]
    lines += ["## Recommended for 1 % accuracy (every shell whose bias is resolved)", ""]
    recs = [("S(0), Γstat", r) for r in recommend(err_ds, observables=("S0", "gamma_stat"))]
    recs += [("S(0), Γstat, Γdyn", r) for r in recommend(err_ds)]
    for what, r in recs:
        if r.get("integrator") is None:
            lines.append(f"* K = {r['K']} ({what}): no ladder entry meets 1 % — use a smaller dt")
            continue
        un = ", ".join(f"{v:.2f}" for v in r["unresolved"])
        lines.append(f"* K = {r['K']} ({what}): **{r['integrator']}, dt = {r['dt']:.3g}** — {r['cost']:.3g} CPU s per "
                     f"unit time per realisation; worst resolved bias {100 * r['worst']:.2f} % "
                     f"(2σ bound {100 * r['bound']:.2f} %)" + (f"; |n| = {un} not resolved at this run length"
                                                              if un else ""))
    if 20 in err_ds.K.values:
        d = err_ds.sel(K=20)
        name = "eem"
        c0 = float(d.cost.sel(integrator=name).isel(level=0)) * float(d.dt.sel(integrator=name).isel(level=0))
        cost_paper = c0 / paper_dt
        reps = d.representative.values
        b = np.abs(d.S0_bias.sel(integrator=name).isel(level=0).values[reps] /
                   d.S0.sel(integrator=name).isel(level=0).values[reps])
        p = float(d.S0_order.sel(integrator=name))
        pe = p if math.isfinite(p) and 0.5 <= p <= 3 else 1.0
        scale = (paper_dt / float(d.dt.sel(integrator=name).isel(level=0))) ** pe
        lines += ["", f"Paper's choice (eem, dt = {paper_dt:g} at K = 20): {cost_paper:.3g} CPU s per unit time per "
                  f"realisation; S(0) bias low/mid/top extrapolated with p = {pe:.2f}: "
                  + " / ".join(f"{100 * x * scale:.3f} %" for x in b), ""]
    # --- linear scene
    lines += ["## Linear scene against exact OU", "",
              "max |S(0)/S_exact − 1| over shells, its largest |z| = error/σ and the mean z² (σ a jackknife over "
              f"R = {int(lin_ds.attrs.get('realisations', 0))} realisations, so z is Student-t with R − 1 dof: "
              "mean z² ≈ (R−1)/(R−3) for an exact scheme, 3 at R = 4; the largest of 60 shells ~5):", ""]
    for name in lin_ds.integrator.values:
        d = lin_ds.sel(integrator=name)
        for j in d.level.values:
            e, s = d.S0_rel_error.sel(level=j).values, d.S0_rel_sigma.sel(level=j).values
            lines.append(f"* {name}, dt = {float(d.dt.sel(level=j)):.3g}: "
                         f"max |err| {100 * np.nanmax(np.abs(e)):.2f} %, "
                         f"max |z| {np.nanmax(np.abs(e / s)):.1f}, mean z² {np.nanmean((e / s) ** 2):.2f}")
    # --- statistics
    fig, ax = plt.subplots(figsize=(6, 4.5))
    T = stat_ds["T"].values
    lines += ["", "## Statistical error against simulated time", ""]
    for i in [0, len(stat_ds.n) // 2, len(stat_ds.n) - 1]:
        for o, mk in (("gamma_dyn", "o-"), ("gamma_stat", "s--")):
            e = (stat_ds[f"{o}_err"] / np.abs(stat_ds[o])).isel(n=i).values
            ax.loglog(T, e, mk, label=f"{o} |n| = {float(stat_ds.n[i]):.2f}")
            slope = np.polyfit(np.log(T), np.log(e), 1)[0] if np.all(np.isfinite(e)) else math.nan
            lines.append(f"* {o}, |n| = {float(stat_ds.n[i]):.2f}: relative error {100 * e[0]:.2f} % at T = {T[0]:g} "
                         f"→ {100 * e[-1]:.2f} % at T = {T[-1]:g}; log-log slope {slope:.2f} (T^−1/2: −0.5)")
    # where the statistical error of Γ^stat falls to the time-step bias of the same integrator and dt
    # (the error study's ladder entry nearest in dt, same K): T* = T (σ(T)/|bias|)², from the longest T
    K, name, dt = int(stat_ds.attrs["K"]), str(stat_ds.attrs["integrator"]), float(stat_ds.attrs["dt"])
    if K in err_ds.K.values and name in err_ds.integrator.values:
        d = err_ds.sel(K=K, integrator=name)
        j = int(np.nanargmin(np.abs(np.log(d.dt.values / dt))))
        dj = d.isel(level=j)
        lines.append(f"\nBias = statistical error (Γstat, {name}, K = {K}, bias at dt = {float(dj.dt):.3g}, "
                     f"σ ∝ T^−1/2 from T = {T[-1]:g}):")
        for i in [len(stat_ds.n) // 2, len(stat_ds.n) - 1]:
            nn = float(stat_ds.n[i])
            k = int(np.nanargmin(np.abs(dj.n.values - nn)))
            bias = abs(float(dj.gamma_stat_bias[k] / dj.gamma_stat[k]))
            sig = float((stat_ds.gamma_stat_err / np.abs(stat_ds.gamma_stat)).isel(n=i)[-1])
            lines.append(f"* |n| = {nn:.2f}: bias {100 * bias:.2f} %, σ {100 * sig:.2f} % at T = {T[-1]:g} → "
                         f"T* = {T[-1] * (sig / bias) ** 2:.3g} (x {int(stat_ds.attrs['realisations'])} realisations)")
    ax.loglog(T, 0.05 * (T / T[0]) ** -0.5, "k:", label="T^-1/2")
    ax.set_xlabel("measured simulated time T")
    ax.set_ylabel("relative statistical error (jackknife)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, outdir, "stat_error_vs_T.png")
    # --- stability
    ni = len(stab_ds.integrator)
    fig, axes = plt.subplots(1, ni, figsize=(4.5 * ni, 4.5), squeeze=False)
    for c, name in enumerate(stab_ds.integrator.values):
        d = stab_ds.stable.sel(integrator=name)
        img = d.stack(case=("g", "K")).transpose("case", "multiple").values
        ax = axes[0, c]
        ax.imshow(img, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        ax.set_xticks(range(len(stab_ds.multiple)), [f"{m:g}" for m in stab_ds.multiple.values])
        ax.set_yticks(range(img.shape[0]), [f"g={g:g} K={K}" for g in stab_ds.g.values for K in stab_ds.K.values],
                      fontsize=7)
        ax.set_xlabel("dt / predicted limit")
        ax.set_title(f"{name}: green stable, red stopped")
    fig.tight_layout()
    save_figure(fig, outdir, "stability_map.png")
    ratio = stab_ds.dt_observed / stab_ds.dt_predicted
    lines += ["", f"## Stability ({int(stab_ds.attrs['steps'])} steps per case)", "",
              "observed / predicted limit (NaN: stable at every multiple tried, or unstable at the smallest):", "",
              "| g | K | " + " | ".join(str(n) for n in stab_ds.integrator.values) + " |",
              "|---|---|" + "---|" * ni]
    for g in stab_ds.g.values:
        for K in stab_ds.K.values:
            lines.append(f"| {g:g} | {K} | " + " | ".join(f"{float(ratio.sel(g=g, K=K, integrator=n)):.2f}"
                                                        for n in stab_ds.integrator.values) + " |")
    bad = int((stab_ds.stable == 0).sum())
    lines += ["", f"{int(stab_ds.stable.size)} cases: {bad} stopped with the divergence message, "
              f"{int(stab_ds.stable.sum())} stable with finite output; none wrote NaN or a torn file."]
    # --- precision
    lines += ["", f"## Single against double precision (K = {prec_ds.attrs['K']}, dt = {prec_ds.attrs['dt']:g}, "
              f"same noise)", "",
              f"step cost: single is {float(prec_ds.attrs['speedup']):.2f} x faster "
              f"({float(prec_ds.attrs['cost_single_s']) * 1e6:.0f} vs {float(prec_ds.attrs['cost_double_s']) * 1e6:.0f}"
              " us per realisation-step)", ""]
    for o in OBSERVABLES:
        d = prec_ds[f"{o}_diff"].values
        e = np.hypot(prec_ds[f"{o}_double_err"].values, prec_ds[f"{o}_single_err"].values)
        rel = np.abs(d) / np.abs(prec_ds[f"{o}_double"].values)
        lines.append(f"* {o}: max |single − double| / (statistical error) = {np.nanmax(np.abs(d) / e):.3f}; "
                     f"max relative difference {100 * np.nanmax(rel):.4f} %")
    if cv_ds is not None:
        from fvk.studies.cv import cv_report

        lines += ["", cv_report(cv_ds, outdir)]
    text = "\n".join(lines)
    write_text(os.path.join(outdir, "summary.md"), text + "\n")
    return text


def main(argv=None) -> int:
    import argparse

    import yaml

    from fvk.io import provenance, write_dataset

    p = argparse.ArgumentParser(prog="python -m fvk.studies", description=__doc__.split("\n\n")[0])
    p.add_argument("study", choices=["error", "linear", "statistics", "precision", "stability", "cv", "burnin", "report"])
    p.add_argument("--config", default="config/studies.yaml", help="study parameters (YAML)")
    p.add_argument("--out", required=True, help="NetCDF file to write (report: the output folder)")
    p.add_argument("--inputs", nargs=5, metavar=("ERROR", "LINEAR", "STATISTICS", "STABILITY", "PRECISION"),
                   help="report: the five study files")
    p.add_argument("--cv", metavar="CONTROL_VARIATE.nc", help="report: also the control-variate study")
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    if a.study == "report":
        import xarray as xr

        if not a.inputs:
            p.error("report needs --inputs ERROR LINEAR STATISTICS STABILITY PRECISION")
        dss = [xr.open_dataset(f) for f in a.inputs]
        print(report(*dss, a.out, cv_ds=xr.open_dataset(a.cv) if a.cv else None))
        return 0
    try:
        with open(a.config) as fh:
            spec = yaml.safe_load(fh)
        key = "stability" if a.study == "stability" else "error"
        sub = spec[key]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as e:
        print(f"fvk studies: cannot read the '{a.study}' study from {a.config}: {e}", file=sys.stderr)
        return 2
    from fvk.studies.cv import burnin_study, cv_study

    fn = {"error": error_study, "linear": linear_check, "statistics": stat_error_study,
          "precision": precision_study, "stability": stability_dataset, "cv": cv_study, "burnin": burnin_study}[a.study]
    t0 = time.monotonic()
    ds = fn(sub, progress=not a.quiet)
    for v in ds.data_vars:                 # everything a study writes is dimensionless unless it says so
        if ds[v].dtype.kind in "fiu":
            ds[v].attrs.setdefault("units", "1")
    ds.attrs.update(provenance())
    ds.attrs["wall_time_s"] = time.monotonic() - t0
    write_dataset(ds, a.out)
    print(f"fvk studies: wrote {a.out} ({time.monotonic() - t0:.0f} s)", file=sys.stderr)
    return 0
