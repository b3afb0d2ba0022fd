"""The start's bias of S(0) measured by coupled starts at K = 20, beside the plain estimator's burn-in model.

    fvk paper startbias [--file results/studies/start_bias.nc] [--measured results/cv_production] [--seed S]

Per g of the study (``fvk study startbias``) and window [t_burn, t_burn + T]: the relative start bias in % of the
plain mean of |ξ|², the Poisson estimator (β = 1, the run files' S_poisson) and the cross-fitted one (β = S/S_SCE,
fvk merge's S_xfit), ± the jackknife error over the study's pairs (N − 1 degrees of freedom), at the slowest
shells and as the mean over n <= n_max/4; and the budget's model for the plain estimator, b0 e^{−2Γt} averaged
over the window (b0 = scale S_SCE/S − 1 of the study's start, S and Γ from the production runs, ``--measured``);
windows past the study's t_max are left out.  Seconds.
"""

from __future__ import annotations

import os

import numpy as np
import xarray as xr

from fvk.numerics.lattice import Lattice
from fvk.paper import PaperError, pairs
from fvk.paper import constants as budget
from fvk.studies.budget import burnin_bias
from fvk.studies.startbias import window_bias

WINDOWS = ((0.0, 0.3), (0.05, 0.4), (0.1, 0.5), (0.25, 0.55), (0.1, 0.7))
SHOW = 3


def pairs_of_seed(ds, seed):
    """The pair indices of ``seed`` in a start-bias study (its seed, or a joined file's seeds_pairs "S: N, ...")."""
    parts = pairs.seed_parts(ds)
    start = 0
    for s, n in parts:
        if s == seed:
            return slice(start, start + n)
        start += n
    raise PaperError(f"no pairs of seed {seed} (seeds: {', '.join(str(s) for s, _ in parts)})")


def run(a) -> int:
    ds = xr.open_dataset(a.file)
    if a.seed is not None:
        ds = ds.isel(pair=pairs_of_seed(ds, a.seed))
    K = int(ds.attrs["K"])
    n_max = float(Lattice(K).n_max)
    print(f"{a.file}: K = {K}, {ds.sizes['pair']} pairs per g (jackknife, {ds.sizes['pair'] - 1} dof), blocks of "
          f"{float(ds.attrs['block']):g}, t_max {ds.sizes['block'] * float(ds.attrs['block']):g}; relative bias in %")
    for g in ds.g.values:
        d = ds.sel(g=g)
        f = os.path.join(a.measured, f"g{float(g):g}.nc")
        mc = budget.measured_constants(f, n_max) if os.path.exists(f) else None
        n = d.n.values
        w = n <= n_max / 4 * (1 + 1e-12)
        S = np.interp(n, mc["n"], mc[("S0", "mean")]) if mc is not None else None
        print(f"\ng = {float(g):g}" + ("" if mc is None else f" (S, b0 and Γ from {f})"))
        print(f"  {'window':>12s} {'estimator':>9s} | " + " ".join(f"{'n = %.3g' % x:>15s}" for x in n[:SHOW])
              + f" | {'mean n <= n_max/4':>17s}")
        t_max = ds.sizes["block"] * float(ds.attrs["block"])
        scale = budget.study_scale(ds, float(g))         # the study's start: S_start/S = scale S_SCE/S
        for tb, T in WINDOWS:
            if tb + T > t_max * (1 + 1e-6):                     # past the study's end
                continue
            for est in ("plain", "poisson", "xfit"):
                b, e = window_bias(d, tb, T, est, S)
                m = float(np.mean(b[w]))
                me = float(np.sqrt(np.sum(e[w] ** 2)) / w.sum())
                print(f"  {f'[{tb:g}, {tb + T:g}]':>12s} {est:>9s} | "
                      + " ".join(f"{100 * x:+7.2f} ± {100 * y:5.2f}" for x, y in zip(b[:SHOW], e[:SHOW]))
                      + f" | {100 * m:+8.3f} ± {100 * me:5.3f}")
            if mc is not None:
                d0 = budget.start_deficit(mc, scale)
                mod = np.sign(d0) * burnin_bias(d0, mc["gamma"], tb, T)
                print(f"  {'':>12s} {'model':>9s} | " + " ".join(f"{100 * x:+7.2f}        " for x in mod[:SHOW])
                      + f" | {100 * float(np.mean(mod)):+8.3f}")
    return 0

