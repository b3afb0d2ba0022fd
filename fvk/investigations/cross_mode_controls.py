"""Do other modes' Poisson controls cut what is left of a mode's S(0) and Γ^dyn variance after S_xfit?
(docs: investigations/regressed_controls)

The nonlinear force on mode n grows with the other modes' amplitudes, so a run whose slow modes happened to be large
might relax mode n faster.  The Poisson control D_q of mode q (``S0_poisson_control``, D/N per mode) is, up to its
endpoint terms, minus the run's fluctuation of q's time-averaged |ξ_q|²: if such a coupling drove what is left of
mode n's fluctuation, regressing S_xfit_n (and Γ^dyn xfit_n) on the D_q of slow shells would take it out.
Predictors, relative to S_SCE: the sum of D/S over every mode ("total"), over |q| <= 2.3, and the sums over each
shell |q| <= 3 apart (6 predictors).  Coefficients by least squares on the other seeds (leave one seed out),
applied to the left-out seed; per shell the ratio of the seed-to-seed variances, summed over the shell's modes,
xfit / regressed (> 1: the regression helps).  Data: the committed per-mode values of config/paper.yaml's S(0)
target (`fvk paper cv --save`; 40 seeds at g = 0 and 0.1).
"""

from __future__ import annotations

import os

import numpy as np
import xarray as xr

from fvk.paper import cv as cv_production


def loo_ratio(y, X):
    """(var(y), var(y − X β₋ᵢ)) over the seeds, β₋ᵢ fitted without seed i (y: (N,), X: (N, p))."""
    N = len(y)
    adj = np.empty(N)
    for i in range(N):
        m = np.arange(N) != i
        b = np.linalg.lstsq(X[m] - X[m].mean(0), y[m] - y[m].mean(), rcond=None)[0]
        adj[i] = y[i] - X[i] @ b
    return y.var(ddof=1), adj.var(ddof=1)


def predictors(ds):
    """The three predictor sets (name: (seed, p)) of the page, from the per-mode Poisson controls."""
    n = np.hypot(ds.nx.values, ds.ny.values)
    Dn = ds.S0_poisson_control.values.astype(float) / ds.S0_sce.values.astype(float)[0]
    return {"total": Dn.sum(1, keepdims=True), "|q| <= 2.3": Dn[:, n <= 2.3].sum(1, keepdims=True),
            "shells |q| <= 3 apart": np.stack([Dn[:, np.isclose(n, s)].sum(1)
                                               for s in np.unique(np.round(n[n <= 3.01], 6))], 1)}


def run(a) -> int:
    print("var(xfit)/var(regressed) per shell n <= n_max/4, coefficients from the other seeds (leave one seed out):\n")
    print("| g | seeds | estimate | regressed on | median over the shells | range | shells |\n"
          "| --- | --- | --- | --- | --- | --- | --- |")
    for g in a.g:
        ds = cv_production.combine([xr.open_dataset(os.path.join(a.dir, f"paper_cv_g{g}{part}.nc"))
                                    for part in ("", "_seeds90-99")])
        n = np.hypot(ds.nx.values, ds.ny.values)
        shells = np.unique(np.round(n[n <= ds.attrs["n_max"] / 4 * (1 + 1e-12)], 6))
        for name, var in (("S(0)", "S0_xfit"), ("Γ^dyn", "gamma_dyn_xfit")):
            Y = ds[var].values.astype(float)
            for pname, X in predictors(ds).items():
                r = np.array([np.divide(*np.sum([loo_ratio(Y[:, j], X) for j in np.flatnonzero(np.isclose(n, s))],
                                                axis=0)) for s in shells])
                print(f"| {g} | {ds.sizes['seed']} | {name} | {pname.replace('|', chr(92) + '|')} | "
                      f"{np.median(r):.2f} | {r.min():.2f}-{r.max():.2f} | {len(r)} |")
    return 0
