"""Where Γ^stat/Γ^dyn < 1 comes from in the paper's window (n <= n_max/4), from the kept K = 20 runs (docs:
investigations/early_transient).

Γ^stat is the initial decay rate of S_n(t) (stationarity: −dS/dt(0⁺) = n²/2 = Γ^stat S(0)); Γ^dyn the fitted rate
over ~2 relaxation times.  This prints, per shell of the window, the local decay rate −Δ ln S/Δt between consecutive
lags divided by Γ^stat at a few lags (in steps of dt), with jackknife errors over seeds, next to Γ^stat/Γ^dyn of the
sweep's fit.  Data: the seed mean of S_xfit of the committed run files (results/paper/runs), no simulation.

Is the transient physics or time step?  ``--dt-check`` runs the lattice short from the SCE start at three dt and
prints the mean rate over (0, t), −ln(S(t)/S(0))/(t Γ^stat), at the same times t for every dt: a transient that keeps
its shape in t is the dynamics', one that keeps it in steps the integrator's.
"""

from __future__ import annotations

import time

import numpy as np

from fvk.investigations import kept_run_files
from fvk.sweep import analysis
from fvk.sweep.merge import merge_runs

#: the lags (in steps of dt) of the table's columns
STEPS = (1, 2, 5, 10, 20, 50, 200, 1000)


def local_rates(t, n, S, steps=STEPS):
    """−Δ ln S/Δt ÷ Γ^stat (S: (..., n, t)) at the lags nearest ``steps`` × dt, and those lags in steps."""
    dt = float(t[1])
    with np.errstate(invalid="ignore", divide="ignore"):
        gs = n**2 / (2 * S[..., 0])
        r = -np.diff(np.log(S), axis=-1) / np.diff(t)
    idx = [int(np.argmin(np.abs(t[1:] - k * dt))) for k in steps]
    return r[..., idx] / gs[..., None], [int(round(t[1:][i] / dt)) for i in idx]


def mean_rates(t, n, S, times):
    """−ln(S(t)/S(0)) / (t Γ^stat) per shell (rows of S) at ``times`` (interpolated in t)."""
    gs = n**2 / (2 * S[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        lnr = np.log(S / S[:, :1])
    return np.array([[-np.interp(tt, t, lnr[k]) / (tt * gs[k]) for tt in times] for k in range(len(n))])


def kept_runs(a) -> int:
    for g in a.g:
        paths = kept_run_files(a.runs, g)
        m, _ = merge_runs(paths)
        t, n = m.t.values, m.n.values
        S = m["S_xfit"].isel(g=0).transpose("seed", "n", "t").values
        N = S.shape[0]
        mean_r, lags = local_rates(t, n, S.mean(axis=0))
        err_r = analysis.jackknife_error(local_rates(t, n, (N * S.mean(axis=0)[None] - S) / (N - 1))[0])
        ratio = (n**2 / (2 * S.mean(axis=0)[:, 0])) / analysis.fit_decay_seeds(t, S).gamma
        print(f"\ng = {g}: {N} seeds, dt = {float(t[1]):.3g}; local rate / Gamma_stat at lag (steps; the lag's step "
              f"since the previous one is the sampling, so later columns average over more): "
              + ", ".join(map(str, lags)) + "; then Gamma_stat/Gamma_dyn (fit); errors: jackknife over seeds")
        for k in np.nonzero(n <= float(m.attrs["n_max"]) / 4 * (1 + 1e-12))[0]:
            cells = " ".join(f"{mean_r[k, j]:6.4f}({1e4 * err_r[k, j]:3.0f})" for j in range(len(lags)))
            print(f"  |n| = {n[k]:5.2f}  Gamma_stat dt = {n[k] ** 2 / (2 * S.mean(axis=0)[k, 0]) * float(t[1]):7.1e}  "
                  f"{cells}   {ratio[k]:.4f}")
        print("  (numbers in brackets: error in units of 1e-4)")
    return 0


def dt_check(a) -> int:
    from fvk import RunConfig
    from fvk.run import run as run_config

    out = {}
    for dt in a.dts:
        cfg = RunConfig(K=a.K, g=0.0, dt=dt, t_total=a.t_total, t_burn=a.t_burn, realisations=1, seed=a.seed,
                        integrator="etd2", init="sce", control_variate="sce")
        t0 = time.monotonic()
        ds = run_config(cfg, progress=False)
        n = ds.n.values
        rows = [int(np.argmin(np.abs(n - x))) for x in a.shells]
        out[dt] = mean_rates(ds.t.values, n[rows], ds.S.values[rows], a.times)
        print(f"dt = {dt:.4g}: {cfg.n_steps} steps in {time.monotonic() - t0:.0f} s", flush=True)
    print(f"\nK = {a.K}, g = 0, etd2, T = {a.t_total - a.t_burn:g}, one realisation: -ln(S(t)/S(0)) / (t Gamma_stat) "
          "at t = " + ", ".join(f"{tt:.3g}" for tt in a.times))
    for j, x in enumerate(a.shells):
        for dt in a.dts:
            print(f"  |n| = {x:5.2f}  dt = {dt:9.4g}  " + " ".join(f"{v:7.4f}" for v in out[dt][j]))
    return 0


def run(a) -> int:
    return dt_check(a) if a.dt_check else kept_runs(a)
