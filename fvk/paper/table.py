"""The paper's result per g from the published fits (docs/results/paper.md; README's headline table).

    fvk paper table [--fits results/paper/gamma.nc] [--headline]          (a second)

Per g: the error-weighted mean of Γ^stat/Γ^dyn over n <= n_max/4 with its statistical (jackknife over
seeds) and fit-window errors and z with both in quadrature, the per-shell range, Γ^dyn/Γ^SCE, C of the
paper's form (A from its series) with errors and χ²/dof (its null median), the free-A fit, and Γ^dyn over
the same direction's SCE along the axes and the diagonals (n <= n_max/2).  Where the fits were corrected to
dt -> 0 (``fvk fit --dt-bias``), a second table of the same at dt -> 0.
"""

from __future__ import annotations

import numpy as np


from fvk.paper import FITS, PaperError


def _per_g(f):
    """(g, its fits, a float getter) for each g of the fits ``f``."""
    for g in f.g.values:
        d = f.sel(g=g)
        yield g, d, (lambda k, d=d: float(d[k]))


def _z(v, key):
    """(key − 1) over its error and window systematic in quadrature."""
    return (v(key) - 1) / np.hypot(v(f"{key}_err"), v(f"{key}_syst"))


def table(f) -> str:
    n = f.n.values
    n_max = float(f.attrs["n_max"])
    w = n <= n_max / 4 * (1 + 1e-12)
    rows = ["| g | Γ^stat/Γ^dyn, n ≤ n_max/4: weighted mean ± stat ± window (z with both) | per-shell range | "
            "Γ^dyn/Γ^SCE mean (range) | C ± stat ± window, χ²/dof (null) | A free: A, C | "
            "Γ^dyn ÷ SCE axes / diagonals (n ≤ n_max/2) |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for g, d, v in _per_g(f):
        r, q = d.ratio_stat_dyn.values[w], d.ratio_dyn_sce.values[w]
        ax = np.nanmean((d.gamma_dyn_axis / d.gamma_sce_axis).values[f.n_axis.values <= n_max / 2])
        dg = np.nanmean((d.gamma_dyn_diag / d.gamma_sce_diag).values[f.n_diag.values <= n_max / 2])
        zt = _z(v, "qlin_ratio")
        rows.append(f"| {g:g} | {v('qlin_ratio'):.4f} ± {v('qlin_ratio_err'):.4f} ± {v('qlin_ratio_syst'):.4f} "
                    f"({zt:+.0f}) | {np.nanmin(r):.3f}–{np.nanmax(r):.3f} | {np.nanmean(q):.3f} "
                    f"({np.nanmin(q):.3f}–{np.nanmax(q):.3f}) | {v('C'):.4f} ± {v('C_err'):.4f} ± {v('C_syst'):.4f}, "
                    f"{v('C_chi2'):.0f} ({v('C_chi2_null'):.2f}) | {v('A_freeA'):.3f} ± {v('A_freeA_err'):.3f}, "
                    f"{v('C_freeA'):.4f} | {ax:.3f} / {dg:.3f} |")
    if "C_dt0" in f:
        rows += ["", "At dt → 0 (`fvk fit --dt-bias`; errors: the seeds' jackknife and the dt pair's in quadrature):", "",
                 "| g | Γ^stat/Γ^dyn, n ≤ n_max/4: weighted mean ± err ± window (z with both) | C ± err | "
                 "κ = Γ^dyn/Γ^SCE ± err | rates' correction, window mean: Γ^stat / Γ^dyn |",
                 "| --- | --- | --- | --- | --- |"]
        for g, d, v in _per_g(f):
            zt = _z(v, "qlin_ratio_dt0")
            cs = np.nanmean((d.gamma_stat_dt0 / d.gamma_stat).values[w]) - 1
            cd = np.nanmean((d.gamma_dyn_dt0 / d.gamma_dyn).values[w]) - 1
            rows.append(f"| {g:g} | {v('qlin_ratio_dt0'):.4f} ± {v('qlin_ratio_dt0_err'):.4f} ± "
                        f"{v('qlin_ratio_dt0_syst'):.4f} ({zt:+.0f}) | {v('C_dt0'):.4f} ± {v('C_dt0_err'):.4f} | "
                        f"{v('sce_scale_dt0'):.4f} ± {v('sce_scale_dt0_err'):.4f} | {100 * cs:+.2f} % / {100 * cd:+.2f} % |")
    return "\n".join(rows)


def headline(f) -> str:
    """README's headline table: per g, Γ^stat/Γ^dyn over n <= n_max/4 (± the seeds' jackknife and the dt pair's in
    quadrature ± the fit window), κ = Γ^dyn/Γ^SCE and C of the paper's form, all at dt -> 0."""
    if "C_dt0" not in f:
        raise PaperError("the fits have no dt -> 0 correction (fvk fit --dt-bias): no headline table")
    rows = ["| g | Γ^stat/Γ^dyn, n ≤ n_max/4 | κ = Γ^dyn/Γ^SCE | C of the paper's fit form |",
            "| --- | --- | --- | --- |"]
    for g, _, v in _per_g(f):
        rows.append(f"| {g:g} | {v('qlin_ratio_dt0'):.4f} ± {v('qlin_ratio_dt0_err'):.4f} ± "
                    f"{v('qlin_ratio_dt0_syst'):.4f} | {v('sce_scale_dt0'):.4f} ± {v('sce_scale_dt0_err'):.4f} | "
                    f"{v('C_dt0'):.4f} ± {v('C_dt0_err'):.4f} |")
    return "\n".join(rows)


def run(a) -> int:
    from fvk.io import open_input

    with open_input(a.fits, "--fits", FITS) as f:
        print(headline(f) if a.headline else table(f))
    return 0
