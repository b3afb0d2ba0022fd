"""Where Γ^stat/Γ^dyn < 1 comes from in the paper's window (n <= n_max/4), from the kept K = 20 runs.

Γ^stat is the initial decay rate of S_n(t) (stationarity: −dS/dt(0⁺) = n²/2 = Γ^stat S(0)); Γ^dyn the
fitted rate over ~2 relaxation times.  This prints, per shell of the window, the local decay rate
−Δ ln S/Δt between consecutive lags divided by Γ^stat at a few lags (in steps of dt), with jackknife
errors over seeds, next to Γ^stat/Γ^dyn of the sweep's fit.  Data: the seed mean of S_xfit of the
committed run files (results/paper/runs), no simulation.

    python docs/investigations/early_transient.py [--g 0 0.1] [--runs results/paper/runs]     (~20 s)

Is the transient physics or time step?  ``--dt-check`` runs K = 20, g = 0, etd2 short (T = 0.06 after
t_burn = 0.01 from the SCE start, one realisation, seed 21) at dt = 2.25, 1.125, 0.5625 × 10⁻⁶ and prints
the mean rate over (0, t), −ln(S(t)/S(0))/(t Γ^stat), at the same times t for every dt: a transient
that keeps its shape in t is the dynamics', one that keeps it in steps the integrator's.

    python docs/investigations/early_transient.py --dt-check              (~4 min on one busy core)
"""

from __future__ import annotations

import argparse
import glob
import os

import numpy as np

from fvk.sweep import analysis
from fvk.sweep.merge import merge_runs

STEPS = (1, 2, 5, 10, 20, 50, 200, 1000)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--g", nargs="+", default=["0", "0.1"])
    p.add_argument("--runs", default="results/paper/runs")
    p.add_argument("--dt-check", action="store_true", help="short runs at three dt instead (see above)")
    a = p.parse_args(argv)
    if a.dt_check:
        return dt_check()
    for g in a.g:
        paths = sorted(glob.glob(os.path.join(a.runs, f"g{g}", "seed*.nc")))
        if len(paths) < 3:
            print(f"g = {g}: {len(paths)} runs under {a.runs}; need 3")
            continue
        m, _ = merge_runs(paths)
        t, n = m.t.values, m.n.values
        dt = float(t[1])
        S = m["S_xfit"].isel(g=0).transpose("seed", "n", "t").values
        N = S.shape[0]
        fit = analysis.fit_decay_seeds(t, S)
        loo = (N * S.mean(axis=0)[None] - S) / (N - 1)

        def local(x):                                   # (..., n, t): −Δ ln S/Δt ÷ Γ^stat, at the STEPS lags
            with np.errstate(invalid="ignore", divide="ignore"):
                gs = n**2 / (2 * x[..., 0])
                r = -np.diff(np.log(x), axis=-1) / np.diff(t)
            idx = [int(np.argmin(np.abs(t[1:] - k * dt))) for k in STEPS]
            return r[..., idx] / gs[..., None], [int(round(t[1:][i] / dt)) for i in idx]

        mean_r, lags = local(S.mean(axis=0))
        err_r = analysis.jackknife_error(local(loo)[0])
        ratio = (n**2 / (2 * S.mean(axis=0)[:, 0])) / fit.gamma
        n_max = float(m.attrs["n_max"])
        print(f"\ng = {g}: {N} seeds, dt = {dt:.3g}; local rate / Gamma_stat at lag (steps; the lag's step "
              f"since the previous one is the sampling, so later columns average over more): "
              + ", ".join(map(str, lags)) + "; then Gamma_stat/Gamma_dyn (fit); errors: jackknife over seeds")
        for k in np.nonzero(n <= n_max / 4 * (1 + 1e-12))[0]:
            cells = " ".join(f"{mean_r[k, j]:6.4f}({1e4 * err_r[k, j]:3.0f})" for j in range(len(lags)))
            print(f"  |n| = {n[k]:5.2f}  Gamma_stat dt = {n[k] ** 2 / (2 * S.mean(axis=0)[k, 0]) * dt:7.1e}  "
                  f"{cells}   {ratio[k]:.4f}")
        print("  (numbers in brackets: error in units of 1e-4)")


def dt_check(dts=(2.25e-6, 1.125e-6, 0.5625e-6), times=(2.25e-6, 4.5e-6, 1.125e-5, 2.25e-5, 4.5e-5, 1.125e-4),
             shells=(2.0, 3.0, 4.0, 5.0, 6.0, 7.07)):
    import time

    from fvk import RunConfig
    from fvk.run import run

    out = {}
    for dt in dts:
        cfg = RunConfig(K=20, g=0.0, dt=dt, t_total=0.07, t_burn=0.01, realisations=1, seed=21, integrator="etd2",
                        init="sce", control_variate="sce")
        t0 = time.monotonic()
        ds = run(cfg, progress=False)
        t, n, S = ds.t.values, ds.n.values, ds.S.values
        gs = n**2 / (2 * S[:, 0])
        with np.errstate(invalid="ignore", divide="ignore"):
            lnr = np.log(S / S[:, :1])
        out[dt] = np.array([[-np.interp(tt, t, lnr[k]) / (tt * gs[k]) for tt in times]
                            for k in [int(np.argmin(np.abs(n - x))) for x in shells]])
        print(f"dt = {dt:.4g}: {cfg.n_steps} steps in {time.monotonic() - t0:.0f} s", flush=True)
    print("\nK = 20, g = 0, etd2, T = 0.06, one realisation: -ln(S(t)/S(0)) / (t Gamma_stat) at t = "
          + ", ".join(f"{tt:.3g}" for tt in times))
    for j, x in enumerate(shells):
        for dt in dts:
            print(f"  |n| = {x:5.2f}  dt = {dt:9.4g}  " + " ".join(f"{v:7.4f}" for v in out[dt][j]))
    return 0


if __name__ == "__main__":
    main()
