"""What an aliased cubic term would do to the paper's observables on its 41 x 41 lattice (K = 20).

The paper computes the cubic term "as the Fourier transform of its real-space counterpart" (the
pseudo-spectral method of During 2017) without saying on which grid.  fvk's product is exact on a grid
M >= 4K + 1 = 81.  This runs K = 20 with the exact product and with aliased ones (``product: aliased``):
M = 62 (a 3/2-padded grid, the 2/3 rule that de-aliases one quadratic product), M = 48 (light padding)
and M = 42 (the smallest grid fvk's real FFTs hold the 41 x 41 lattice on: no padding), each from the
SCE start on the same seeds and time step as the production sweep (etd2, dt = 2.25e-6), and prints per shell of the paper's window Γ^stat and Γ^dyn against the exact
run's, with C of the paper's form (A from its series).  Errors: over the seeds (one realisation each).

    python docs/investigations/aliasing.py [--seeds 3] [--t-total 0.5] [--g 0]     (~15 min on one core)
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from fvk import RunConfig
from fvk.run import run
from fvk.sweep import analysis
from fvk.theory import sce

GRIDS = (None, 62, 48, 42)          # None: the exact default grid


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--t-total", type=float, default=0.5)
    p.add_argument("--t-burn", type=float, default=0.1)
    p.add_argument("--g", type=float, default=0.0)
    a = p.parse_args(argv)
    res = {}
    for M in GRIDS:
        S = []
        for s in range(a.seeds):
            cfg = RunConfig(K=20, g=a.g, dt=2.25e-6, t_total=a.t_total, t_burn=a.t_burn, realisations=1, seed=31 + s,
                            integrator="etd2", init="sce", control_variate="sce", grid_M=M,
                            product="exact" if M is None else "aliased")
            t0 = time.monotonic()
            try:
                ds = run(cfg, progress=False)
            except Exception as e:                                   # noqa: BLE001 - a divergence is a result
                print(f"M = {M}: seed {31 + s}: {e}", file=sys.stderr, flush=True)
                S = None
                break
            print(f"M = {M or 'exact'} seed {31 + s}: {cfg.n_steps} steps in {time.monotonic() - t0:.0f} s",
                  file=sys.stderr, flush=True)
            S.append(ds.S.values)
            t, n, n_max = ds.t.values, ds.n.values, float(ds.attrs["n_max"])
        res[M] = None if S is None else np.array(S)
    win = n <= n_max / 4 * (1 + 1e-12)
    A = sce.A_series(a.g)
    print(f"\nK = 20, g = {a.g:g}, etd2, dt = 2.25e-6, T = {a.t_total:g} after t_burn = {a.t_burn:g}, "
          f"{a.seeds} seeds x 1 realisation; per shell of n <= n_max/4: Gamma(M)/Gamma(exact) for "
          "Gamma_stat | Gamma_dyn (errors over seeds)")
    fits = {}
    for M, S in res.items():
        if S is None:
            continue
        f = analysis.fit_decay_seeds(t, S)
        stat = n**2 / (2 * S[:, :, 0].mean(axis=0))
        loo0 = (len(S) * S[:, :, 0].mean(axis=0)[None] - S[:, :, 0]) / (len(S) - 1)
        fits[M] = (f, stat, n**2 / (2 * loo0),
                   analysis.fit_paper_form(n, f.gamma, f.err, n_max, A=A, n_upper=n_max / 4, reps=f.reps))
    base = fits[None]
    for M in GRIDS[1:]:
        if M not in fits:
            print(f"  M = {M}: diverged (see above)")
            continue
        f, stat, stat_r, C = fits[M]
        rs = stat / base[1]
        rd = f.gamma / base[0].gamma
        rs_e = analysis.jackknife_error(stat_r / base[2])
        rd_e = analysis.jackknife_error(f.reps / base[0].reps)
        print(f"  M = {M}:")
        for k in np.nonzero(win)[0]:
            print(f"    |n| = {n[k]:5.2f}   {rs[k]:.4f} +- {rs_e[k]:.4f}  |  {rd[k]:.4f} +- {rd_e[k]:.4f}")
        print(f"    mean over the window: Gamma_stat x {np.nanmean(rs[win]):.4f}, Gamma_dyn x {np.nanmean(rd[win]):.4f}; "
              f"C = {C.C:.4f} +- {C.C_err:.4f} (exact grid: {base[3].C:.4f} +- {base[3].C_err:.4f})")


if __name__ == "__main__":
    main()
