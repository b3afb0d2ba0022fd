"""Why Γ^stat/Γ^dyn rises above 1 at the top shells of the K = 20 lattice (README, paper preview).

For the continuous process the initial decay rate of S_n(t) is exactly Γ^stat: stationarity of
<|ξ_n|²> gives Re<ξ_n F_n*> = n²/2, so −dS/dt(0+) = n²/2 = Γ^stat S(0).  The fitted Γ^dyn (log S
over S/S(0) > e^−2) is an average rate over ~2 relaxation times.  Two explanations of Γ^stat > Γ^dyn:
(a) a time-step effect (it would shrink with dt), or (b) a decay that is not one exponential (it
would stay).  This runs K = 20 at three time steps, short runs (the top shells relax in ~1e-4)
from the stationary SCE start with the SCE control variate, and prints per shell the ratio, the
local decay rate over the first lag and at the end of the fit window, each over Γ^stat.

    python docs/investigations/top_shells.py [--R 4] [--integrator etd2]      (~3 min on 2 cores)
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from fvk import RunConfig
from fvk.run import run
from fvk.sweep import analysis


def rates(ds):
    t, n, S = ds.t.values, ds.n.values, ds.S.values              # S: shell average (n, t)
    out = []
    for i in range(len(n)):
        s = S[i]
        gs = n[i] ** 2 / (2 * s[0])
        gd = float(analysis.fit_decay(t, s))
        below = np.nonzero(~(s / s[0] >= analysis.WINDOW_FLOOR))[0]
        end = below[0] if len(below) else len(s)
        loc = -np.diff(np.log(s[:end])) / np.diff(t[:end])
        out.append((n[i], gs, gd, loc[0] / gs if len(loc) else np.nan, loc[-1] / gs if len(loc) else np.nan))
    return np.array(out)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--R", type=int, default=4)
    p.add_argument("--integrator", default="etd2")
    p.add_argument("--g", type=float, nargs="+", default=[0.0, 0.1])
    p.add_argument("--dts", type=float, nargs="+", default=[4.5e-6, 2.25e-6, 1.125e-6])
    p.add_argument("--t-meas", type=float, default=0.012)
    a = p.parse_args(argv)
    shells = (8.0, 10.0, 12.17, 14.14, 16.28, 18.03, 20.4, 24.08, 28.28)
    for g in a.g:
        res = {}
        for dt in a.dts:
            cfg = RunConfig(K=20, g=g, dt=dt, t_total=a.t_meas + 0.002, t_burn=0.002, realisations=a.R, seed=11,
                            integrator=a.integrator, init="sce", control_variate="sce")
            t0 = time.monotonic()
            res[dt] = rates(run(cfg, progress=False))
            print(f"g = {g:g} {a.integrator} dt = {dt:.4g}: {cfg.n_steps} steps x {a.R} in {time.monotonic() - t0:.0f} s",
                  file=sys.stderr, flush=True)
        print(f"\ng = {g:g}, {a.integrator}, K = 20, T = {a.t_meas:g}, R = {a.R}: per shell and dt: "
              "Γstat·dt, Γstat/Γdyn, local rate over the first lag / Γstat, at the window's end / Γstat")
        print("   |n|  " + "  ".join(f"{'dt = %.3g' % dt:^29s}" for dt in a.dts))
        n = res[a.dts[0]][:, 0]
        for x in shells:
            i = int(np.argmin(np.abs(n - x)))
            cells = []
            for dt in a.dts:
                _, gs, gd, first, last = res[dt][i]
                cells.append(f"{gs * dt:5.3f} {gs / gd:5.3f} {first:5.3f} {last:5.3f}")
            print(f"{n[i]:6.2f}  " + "   ".join(cells))


if __name__ == "__main__":
    main()
