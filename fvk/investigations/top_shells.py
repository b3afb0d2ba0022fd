"""Why Γ^stat/Γ^dyn rises above 1 at the top shells of the K = 20 lattice (docs: investigations/top_shells).

For the continuous process the initial decay rate of S_n(t) is exactly Γ^stat: stationarity of <|ξ_n|²> gives
Re<ξ_n F_n*> = n²/2, so −dS/dt(0+) = n²/2 = Γ^stat S(0).  The fitted Γ^dyn (log S over S/S(0) > e^−2) is an
average rate over ~2 relaxation times.  Two explanations of Γ^stat > Γ^dyn: (a) a time-step effect (it would shrink
with dt), or (b) a decay that is not one exponential (it would stay).  This runs the lattice at several time steps,
short runs (the top shells relax in ~1e-4) from the stationary SCE start with the SCE control variate, and prints
per shell Γ^stat·dt, Γ^stat/Γ^dyn, and the local decay rate over the first lag and at the end of the fit window,
each over Γ^stat.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from fvk import RunConfig
from fvk.run import run as run_config
from fvk.sweep import analysis

#: the shells the page's table shows (K = 20)
SHELLS = (8.0, 10.0, 12.17, 14.14, 16.28, 18.03, 20.4, 24.08, 28.28)


def rates(t, n, S):
    """Per shell (rows of ``S``, shell average over ``t``): |n|, Γ^stat, Γ^dyn, the local rate −Δ ln S/Δt over the
    first lag / Γ^stat and over the last lag of the fit window / Γ^stat."""
    out = []
    for i in range(len(n)):
        s = S[i]
        gs = n[i] ** 2 / (2 * s[0])
        gd = float(analysis.fit_decay(t, s))
        end = analysis.window_end(s / s[0], analysis.WINDOW_FLOOR)
        loc = -np.diff(np.log(s[:end])) / np.diff(t[:end])
        out.append((n[i], gs, gd, loc[0] / gs if len(loc) else np.nan, loc[-1] / gs if len(loc) else np.nan))
    return np.array(out)


def run(a) -> int:
    for g in a.g:
        res = {}
        for dt in a.dts:
            cfg = RunConfig(K=a.K, g=g, dt=dt, t_total=a.t_meas + a.t_burn, t_burn=a.t_burn, realisations=a.R,
                            seed=a.seed, integrator=a.integrator, init="sce", control_variate="sce")
            t0 = time.monotonic()
            ds = run_config(cfg, progress=False)
            res[dt] = rates(ds.t.values, ds.n.values, ds.S.values)
            print(f"g = {g:g} {a.integrator} dt = {dt:.4g}: {cfg.n_steps} steps x {a.R} in "
                  f"{time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)
        print(f"\ng = {g:g}, {a.integrator}, K = {a.K}, T = {a.t_meas:g}, R = {a.R}: per shell and dt: "
              "Γstat·dt, Γstat/Γdyn, local rate over the first lag / Γstat, at the window's end / Γstat")
        print("   |n|  " + "  ".join(f"{'dt = %.3g' % dt:^29s}" for dt in a.dts))
        n = res[a.dts[0]][:, 0]
        for x in a.shells:
            i = int(np.argmin(np.abs(n - x)))
            cells = [f"{gs * dt:5.3f} {gs / gd:5.3f} {first:5.3f} {last:5.3f}"
                     for dt, (_, gs, gd, first, last) in ((dt, res[dt][i]) for dt in a.dts)]
            print(f"{n[i]:6.2f}  " + "   ".join(cells))
    return 0
