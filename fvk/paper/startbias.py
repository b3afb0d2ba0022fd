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


def rows(ds, measured: str):
    """Per g: (g, the production file or None, [(window, estimator, shells' (bias, err), (mean, err))]), the bias
    relative, the model's rows with err None."""
    n_max = float(Lattice(int(ds.attrs["K"])).n_max)
    t_max = ds.sizes["block"] * float(ds.attrs["block"])
    out = []
    for g in ds.g.values:
        d = ds.sel(g=g)
        f = os.path.join(measured, f"g{float(g):g}.nc")
        mc = budget.measured_constants(f, n_max) if os.path.exists(f) else None
        w = d.n.values <= n_max / 4 * (1 + 1e-12)
        S = np.interp(d.n.values, mc["n"], mc[("S0", "mean")]) if mc is not None else None
        scale = budget.study_scale(ds, float(g))         # the study's start: S_start/S = scale S_SCE/S
        lines = []
        for tb, T in WINDOWS:
            if tb + T > t_max * (1 + 1e-6):                     # past the study's end
                continue
            for est in ("plain", "poisson", "xfit"):
                b, e = window_bias(d, tb, T, est, S)
                lines.append(((tb, tb + T), est, list(zip(b[:SHOW], e[:SHOW])),
                              (float(np.mean(b[w])), float(np.sqrt(np.sum(e[w] ** 2)) / w.sum()))))
            if mc is not None:
                d0 = budget.start_deficit(mc, scale)
                mod = np.sign(d0) * burnin_bias(d0, mc["gamma"], tb, T)
                lines.append(((tb, tb + T), "model", [(x, None) for x in mod[:SHOW]], (float(np.mean(mod)), None)))
        out.append((float(g), f if mc is not None else None, d.n.values[:SHOW], lines))
    return out


def _pm(x, e, width=(7, 5), digits=2):
    return f"{100 * x:+{width[0]}.{digits}f}" + ("" if e is None else f" ± {100 * e:{width[1]}.{digits}f}")


def run(a) -> int:
    ds = xr.open_dataset(a.file)
    if a.seed is not None:
        ds = ds.isel(pair=pairs_of_seed(ds, a.seed))
    print(f"{a.file}: K = {int(ds.attrs['K'])}, {ds.sizes['pair']} pairs per g (jackknife, {ds.sizes['pair'] - 1} "
          f"dof), blocks of {float(ds.attrs['block']):g}, t_max {ds.sizes['block'] * float(ds.attrs['block']):g}; "
          "relative bias in %")
    for g, f, n, lines in rows(ds, a.measured):
        print(f"\ng = {g:g}" + ("" if f is None else f" (S, b0 and Γ from {f})"))
        if a.table:
            print("\n| window | estimator | " + " | ".join(f"\\|n\\| = {x:.3g}" for x in n) + " | mean n ≤ n_max/4 |")
            print("| --- | --- |" + " --- |" * (len(n) + 1))
            for (t0, t1), est, shells, (m, me) in lines:
                print(f"| [{t0:g}, {t1:g}] | {est} | " + " | ".join(_pm(x, e, (0, 0)) for x, e in shells)
                      + f" | {_pm(m, me, (0, 0), 3)} |")
            continue
        print(f"  {'window':>12s} {'estimator':>9s} | " + " ".join(f"{'n = %.3g' % x:>15s}" for x in n)
              + f" | {'mean n <= n_max/4':>17s}")
        for (t0, t1), est, shells, (m, me) in lines:
            label = "" if est == "model" else f"[{t0:g}, {t1:g}]"
            print(f"  {label:>12s} {est:>9s} | "
                  + " ".join(_pm(x, e) + ("" if e is not None else " " * 8) for x, e in shells)
                  + f" | {100 * m:+8.3f}" + ("" if me is None else f" ± {100 * me:5.3f}"))
    return 0
