"""What an aliased cubic term would do to the paper's observables on its 41 x 41 lattice (docs:
investigations/aliasing).

The paper computes the cubic term "as the Fourier transform of its real-space counterpart" (the pseudo-spectral
method of During 2017) without saying on which grid.  fvk's product is exact on a grid M >= 4K + 1 = 81.  This runs
K = 20 with the exact product and with aliased ones (``product: aliased``): M = 62 (a 3/2-padded grid, the 2/3 rule
that de-aliases one quadratic product), M = 48 (light padding) and M = 42 (the smallest grid fvk's real FFTs hold the
41 x 41 lattice on: no padding), each from the SCE start on the same seeds and time step as the production sweep
(etd2, dt = 2.25e-6), and prints per shell of the paper's window Γ^stat and Γ^dyn against the exact run's, with C of
the paper's form (A from its series).  Errors: over the seeds (one realisation each).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from fvk import RunConfig
from fvk.run import run as run_config
from fvk.sweep import analysis
from fvk.theory import sce


def simulate(a):
    """{M: S (seed, n, t) or None where a seed diverged} for the exact grid (None) and each of ``a.grids``; and
    (t, n, n_max)."""
    res = {}
    for M in (None, *a.grids):
        S = []
        for s in range(a.seeds):
            cfg = RunConfig(K=a.K, g=a.g, dt=a.dt, t_total=a.t_total, t_burn=a.t_burn, realisations=1,
                            seed=a.seed + s, integrator="etd2", init="sce", control_variate="sce", grid_M=M,
                            product="exact" if M is None else "aliased")
            t0 = time.monotonic()
            try:
                ds = run_config(cfg, progress=False)
            except Exception as e:                                   # noqa: BLE001 - a divergence is a result
                print(f"M = {M}: seed {a.seed + s}: {e}", file=sys.stderr, flush=True)
                S = None
                break
            print(f"M = {M or 'exact'} seed {a.seed + s}: {cfg.n_steps} steps in {time.monotonic() - t0:.0f} s",
                  file=sys.stderr, flush=True)
            S.append(ds.S.values)
            lattice = ds.t.values, ds.n.values, float(ds.attrs["n_max"])
        res[M] = None if S is None else np.array(S)
    return res, lattice


def ratios(t, n, n_max, S, base, A):
    """Γ^stat and Γ^dyn of the seeds ``S`` over those of ``base`` (both (seed, n, t)) per shell, with jackknife errors
    over the seeds, and C of the paper's form for each: (rs, rs_err, rd, rd_err, C, C_base)."""
    def fits(S):
        f = analysis.fit_decay_seeds(t, S)
        loo0 = (len(S) * S[:, :, 0].mean(axis=0)[None] - S[:, :, 0]) / (len(S) - 1)
        C = analysis.fit_paper_form(n, f.gamma, f.err, n_max, A=A, n_upper=n_max / 4, reps=f.reps,
                                    err_seeds=len(S))
        return f, n**2 / (2 * S[:, :, 0].mean(axis=0)), n**2 / (2 * loo0), C

    (f, stat, stat_r, C), (fb, statb, statb_r, Cb) = fits(S), fits(base)
    return (stat / statb, analysis.jackknife_error(stat_r / statb_r), f.gamma / fb.gamma,
            analysis.jackknife_error(f.reps / fb.reps), C, Cb)


def run(a) -> int:
    res, (t, n, n_max) = simulate(a)
    win = n <= n_max / 4 * (1 + 1e-12)
    A = sce.A_series(a.g)
    print(f"\nK = {a.K}, g = {a.g:g}, etd2, dt = {a.dt:g}, T = {a.t_total:g} after t_burn = {a.t_burn:g}, "
          f"{a.seeds} seeds x 1 realisation; per shell of n <= n_max/4: Gamma(M)/Gamma(exact) for "
          "Gamma_stat | Gamma_dyn (errors over seeds)")
    for M in a.grids:
        if res[M] is None:
            print(f"  M = {M}: diverged (see above)")
            continue
        rs, rs_e, rd, rd_e, C, Cb = ratios(t, n, n_max, res[M], res[None], A)
        print(f"  M = {M}:")
        for k in np.nonzero(win)[0]:
            print(f"    |n| = {n[k]:5.2f}   {rs[k]:.4f} +- {rs_e[k]:.4f}  |  {rd[k]:.4f} +- {rd_e[k]:.4f}")
        print(f"    mean over the window: Gamma_stat x {np.nanmean(rs[win]):.4f}, Gamma_dyn x {np.nanmean(rd[win]):.4f}; "
              f"C = {C.C:.4f} +- {C.C_err:.4f} (exact grid: {Cb.C:.4f} +- {Cb.C_err:.4f})")
    return 0
