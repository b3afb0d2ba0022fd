"""Can a drift correlator cut Γ^dyn's variance?  (docs: investigations/drift_rate)

For a stationary process C(τ) = Re<ξ(t0) conj ξ(t0 + τ)> has C'(τ) = D(τ) = Re<ξ(t0) conj b(t0 + τ)>, b the drift,
and the noise that enters after t0 does not appear in D at all; in the linear OU scene D = −Γ C sample by sample, so
−ΣD/ΣC over the fit window would be Γ with no variance.  Two drifts on one trajectory:

* ``drift``: the instantaneous b = −g|n|⁴ξ_k − F(ξ_k) (etd2's first stage);
* ``chain``: the step's own increment without its noise, b_k = (ξ_{k+1} − ξ_k − σZ_k)/dt, for which
  C(τ + dt) − C(τ) = dt D(τ) holds exactly in the chain's stationary law (Z_k is independent of ξ at every earlier
  step).

Runs (``fvk investigate drift-rate run``): config/paper.yaml's lattice, integrator, dt and scaled start at g = 0.1,
with every control (the shadow's Γ^dyn for the issue's target), T = 0.07 after t_burn 0.02 (≥ 6 relaxation times of
the shells |n| ≥ 3, whose windows end by t = 0.02 = max_lag), one realisation per seed; a second correlator takes
[ξ_k, b_k] every step.  Per mode and seed (``table``): Γ^dyn of the shadow and of S_xfit (fvk paper cv), and from D
and the second correlator's C on the window of the seeds' mean C (lags from 0 to before C/C(0) < e⁻²): Γ_ratio =
−ΣD/ΣC over the window's lags, and Γ_quad = the same straight-line fit to log C as fvk's fit, with log C(τ) − log C(0)
taken as the trapezoidal integral of D/C (the fit's own functional, for any shape of the decay).
"""

from __future__ import annotations

import glob
import os
import time
import types

import numpy as np
import xarray as xr

from fvk import RunConfig
from fvk.io import write_dataset
from fvk.numerics.correlator import MultiTau
from fvk.run.configfile import read_yaml
from fvk.run.driver import ensemble_dataset
from fvk.run.engine import Ensemble
from fvk.sweep import analysis

MODES = ("drift", "chain")


def paper_config(path, g, seed, T, t_burn, K=None):
    """The run of ``path`` (config/paper.yaml) at ``g`` with every control, one realisation (``K``: another lattice)."""
    from fvk.paper import constants

    paper = read_yaml(path, "--config")
    return RunConfig(K=int(K or paper["K"]), g=g, dt=float(paper["dt"]), integrator=paper["integrator"], init="sce",
                     init_scale=constants.start_scales(paper, [g])[g], control_variate="sce", controls="all",
                     t_total=T, t_burn=t_burn, seed=seed, realisations=1, max_lag=min(0.02, (T - t_burn) / 2))


def run_seed(cfg, out):
    """One run of ``cfg`` (one realisation, etd2) with a drift correlator per kind in MODES beside the engine's own;
    writes ``out``, returns the wall time."""
    ens = Ensemble(cfg, [0])
    st, scheme, idx, m = ens.stepper, ens.scheme, ens.sel_idx, ens.m
    lam = np.broadcast_to(np.asarray(st.lam), ens.lat.shape).reshape(-1)[idx]
    sigma = np.broadcast_to(np.asarray(st.sigma), ens.lat.shape).reshape(-1)[idx]
    cors = {k: MultiTau(1, 2 * m, ens.estimator.L, ens.estimator.p, cross=(slice(m, 2 * m), slice(0, m)), auto=m)
            for k in MODES}
    buf = {k: np.zeros((1, 2 * m), complex) for k in MODES}
    k_step = [0]

    def step(s, xi, normals):
        sampled = k_step[0] >= cfg.burn_steps
        if sampled:
            x0 = xi.reshape(-1)[idx]                    # fancy indexing: copies
            z = normals.reshape(-1)[idx]
        scheme.step(s, xi, normals)
        if sampled:
            b = {"drift": -lam * x0 - s.f0.reshape(-1)[idx],                    # etd2: f0 = F(ξ_k) after the step
                 "chain": (xi.reshape(-1)[idx] - x0 - sigma * z) / cfg.dt}
            for k in MODES:
                buf[k][0, :m], buf[k][0, m:] = x0, b[k]
                cors[k].push(buf[k].view(np.float64))
        k_step[0] += 1

    ens.scheme = types.SimpleNamespace(step=step, predictor=scheme.predictor, name=scheme.name)
    t0 = time.monotonic()
    ens.advance(cfg.n_steps)
    ds, _ = ensemble_dataset(cfg, ens, time.monotonic() - t0)
    for k in MODES:
        _, sums, cnt = cors[k].result()
        ds[f"C_{k}"] = (("lag", "sel"), sums[0, :, :m] / cnt[:, None])
        ds[f"D_{k}"] = (("lag", "sel"), sums[0, :, m:] / cnt[:, None])
    ds["sel_nx"], ds["sel_ny"] = ("sel", ens.modes[:, 0]), ("sel", ens.modes[:, 1])
    write_dataset(ds, out, {})
    return time.monotonic() - t0


def drift_rates(t, C, D):
    """Γ_ratio = −ΣD/ΣC and Γ_quad (log C as the trapezoidal integral of D/C, fitted as fvk fits log S) per seed and
    mode over the window of the seeds' mean C; C, D: (seed, lag, mode).  NaN where the window is too short."""
    ratio, quad = (np.full(D[:, 0].shape, np.nan) for _ in range(2))
    Cm = C.mean(0)
    for j in range(C.shape[2]):
        end = analysis.window_end(Cm[:, j] / Cm[0, j], analysis.WINDOW_FLOOR)
        if end < analysis.MIN_POINTS:
            continue
        ratio[:, j] = -D[:, :end, j].sum(1) / C[:, :end, j].sum(1)
        r = D[:, :end, j] / C[:, :end, j]
        logC = np.concatenate([np.zeros((len(C), 1)),
                               np.cumsum(0.5 * (r[:, 1:] + r[:, :-1]) * np.diff(t[:end]), axis=1)], axis=1)
        quad[:, j] = -np.polyfit(t[:end], logC.T, 1)[0]
    return ratio, quad


def measure(paths):
    """Per (seed, mode): the shadow's and S_xfit's Γ^dyn (fvk paper cv's measure) and Γ_ratio, Γ_quad, −D(0)/C(0)
    of each drift, and Γ^stat of S_xfit."""
    from fvk.paper import cv as cv_production

    runs = [xr.open_dataset(p) for p in sorted(paths)]
    ds = cv_production.measure(runs)
    r0, t = runs[0], runs[0].t.values
    key = {(a, b): i for i, (a, b) in enumerate(zip(r0.sel_nx.values, r0.sel_ny.values))}
    col = np.array([key.get((a, b), key.get((-a, -b))) for a, b in zip(ds.nx.values, ds.ny.values)])
    out = ds[["gamma_dyn_shadow", "gamma_dyn_xfit"]].copy()
    out["gamma_stat_xfit"] = (("seed", "mode"), analysis.gamma_stat(np.hypot(ds.nx, ds.ny).values, ds.S0_xfit.values))
    for k in MODES:
        D = np.array([r[f"D_{k}"].values[:, col] for r in runs])             # (seed, lag, mode)
        C = np.array([r[f"C_{k}"].values[:, col] for r in runs])
        ratio, quad = drift_rates(t, C, D)
        out[f"gamma_ratio_{k}"] = (("seed", "mode"), ratio)
        out[f"gamma_quad_{k}"] = (("seed", "mode"), quad)
        out[f"rate0_{k}"] = (("seed", "mode"), -D[:, 0] / C[:, 0])
    out.attrs.update(ds.attrs)
    return out


def table(ds, n_min=2.9):
    from fvk.paper import cv as cv_production

    f = lambda r: f"{r[0]:.1f} [{r[1]:.1f}, {r[2]:.1f}]"                    # noqa: E731
    N = ds.sizes["seed"]
    lines = [f"g = {ds.attrs['g']}, {N} seeds of T = {ds.attrs['t_total']} after {ds.attrs['t_burn']}: variance "
             f"ratios with 95 % intervals (jackknife over seeds of the log ratio, t with {N - 1} dof); mean "
             "differences in % (± their s.e. over seeds)\n",
             "| n | k | Γ xfit | −D(0)/C(0) ÷ Γ^stat − 1: drift, chain | Γ_ratio ÷ Γ xfit − 1: drift, chain | "
             "var shadow / xfit | shadow / Γ_ratio (chain) | xfit / Γ_ratio (chain) | xfit / Γ_quad (chain) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for n, m in cv_production.window_shells(ds, analysis.PAPER_WINDOW):
        if n < n_min:
            continue
        a = lambda k: ds[k].values[:, m]                                    # noqa: E731

        def rel(k, ref):
            d = np.nanmean(a(k) / a(ref) - 1, axis=1) * 100
            return f"{d.mean():+.1f} ± {d.std(ddof=1) / np.sqrt(len(d)):.1f}"

        vr = lambda x, y: f(analysis.variance_ratio(a(x), a(y)))           # noqa: E731
        lines.append(f"| {n:.3f} | {int(m.sum())} | {np.mean(a('gamma_dyn_xfit')):.0f} | "
                     f"{rel('rate0_drift', 'gamma_stat_xfit')}, {rel('rate0_chain', 'gamma_stat_xfit')} | "
                     f"{rel('gamma_ratio_drift', 'gamma_dyn_xfit')}, {rel('gamma_ratio_chain', 'gamma_dyn_xfit')} | "
                     f"{vr('gamma_dyn_shadow', 'gamma_dyn_xfit')} | {vr('gamma_dyn_shadow', 'gamma_ratio_chain')} | "
                     f"{vr('gamma_dyn_xfit', 'gamma_ratio_chain')} | {vr('gamma_dyn_xfit', 'gamma_quad_chain')} |")
    return "\n".join(lines) + "\n"


def run(a) -> int:
    if a.drift_command == "run":
        os.makedirs(a.out, exist_ok=True)
        for s in a.seeds:
            cfg = paper_config(a.config, a.g, s, a.t_total, a.t_burn, K=a.K)
            wall = run_seed(cfg, os.path.join(a.out, f"g{a.g:g}_s{s}.nc"))
            print(f"seed {s}: {wall:.0f} s", flush=True)
        return 0
    if a.dir:
        ds = measure(glob.glob(os.path.join(a.dir, "*.nc")))
        if a.save:
            write_dataset(ds, a.save, {k: {"dtype": "float32", "zlib": True} for k in ds.data_vars})
    else:
        ds = xr.open_dataset(a.compact)
    if ds.sizes["seed"] < 3:
        raise ValueError(f"{ds.sizes['seed']} seeds; the variance ratios need >= 3")
    print(table(ds))
    return 0
