"""The K ladder of the paper's experiment (README, "The K ladder"): its tables and figures from the
published fits of each lattice.

    python benchmarks/k_ladder.py [--fits F.nc ...] [--figures results/ladder/figures]     (seconds)

Inputs: one ``gamma.nc`` per K (``fvk publish`` of each ladder sweep; K = 20 is the paper's own,
results/paper/gamma.nc); a missing file is named and left out.  Printed, per g and K: the seeds, the
paper's form fitted over n <= n_max/4 with A from its series (C, errors: jackknife over seeds ± fit
window, χ²/dof and its small-sample null median), with A free, along the axes and the diagonals alone,
and Γ^dyn = κ Γ^SCE (the lattice SCE's shape); then the test of the ln(n/n_max) term that needs no C: at
a fixed n, Γ^dyn(K)/Γ^dyn(K = 20) against the paper's sqrt((A − ln(n/n_max(K)))/(A − ln(n/n_max(20))))
with the series A, and against the lattice SCE's own ratio.  Figures: Γ^dyn/n⁴ against n for every K,
and the fitted A, C and κ against n_max.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np
import xarray as xr

DEFAULT_FITS = ["results/ladder/k10/gamma.nc", "results/ladder/k14/gamma.nc", "results/paper/gamma.nc",
                "results/ladder/k28/gamma.nc"]
#: the fixed shells of the C-free test (on every lattice of the ladder)
FIXED_N = (1.0, 2.0, 3.0, 5.0)
REF_K = 20


def load(paths):
    """{K: gamma dataset} of the files that exist (the others named on stderr)."""
    out = {}
    for p in paths:
        if not os.path.exists(p):
            print(f"k_ladder: {p} not found, left out", file=sys.stderr)
            continue
        d = xr.load_dataset(p)
        out[int(d.attrs["K"])] = d
    return dict(sorted(out.items()))


def _v(d, key):
    return float(d[key]) if key in d else math.nan


def fit_table(fits) -> str:
    rows = ["| g | K | n_max | seeds | C ± stat ± window, χ²/dof (null) | A free ± err (series), C | "
            "C axes / diagonals, χ²/dof | κ = Γ^dyn/Γ^SCE ± err, χ²/dof | Γ^stat/Γ^dyn (n ≤ n_max/4) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    gs = sorted({float(g) for f in fits.values() for g in f.g.values})
    for g in gs:
        for K, f in fits.items():
            if g not in f.g.values:
                continue
            d = f.sel(g=g)
            v = lambda k: _v(d, k)           # noqa: E731
            rows.append(
                f"| {g:g} | {K} | {f.attrs['n_max']:.2f} | {f.attrs['seeds']} | {v('C'):.4f} ± {v('C_err'):.4f} ± "
                f"{v('C_syst'):.4f}, {v('C_chi2'):.0f} ({v('C_chi2_null'):.2f}) | {v('A_freeA'):.3f} ± "
                f"{v('A_freeA_err'):.3f} ({v('A_paper'):.3f}), {v('C_freeA'):.4f} | {v('C_axis'):.4f} / "
                f"{v('C_diag'):.4f}, {v('C_axis_chi2'):.1f} / {v('C_diag_chi2'):.1f} | {v('sce_scale'):.4f} ± "
                f"{v('sce_scale_err'):.4f}, {v('sce_scale_chi2'):.0f} | {v('qlin_ratio'):.4f} ± "
                f"{math.hypot(v('qlin_ratio_err'), v('qlin_ratio_syst')):.4f} |")
    return "\n".join(rows)


def _at(d, var, n):
    """d[var] at the shell |n| = n (NaN where the lattice has no such shell)."""
    i = np.flatnonzero(np.isclose(d.n.values, n))
    return float(d[var].values[i[0]]) if len(i) else math.nan


def fixed_n_table(fits) -> str:
    """Γ^dyn(n; K)/Γ^dyn(n; K = 20) at fixed n: measured (± its error: both lattices' errors, stat and
    window, in quadrature), the paper's form with the series A (C cancels), the lattice SCE."""
    if REF_K not in fits:
        return f"(no K = {REF_K} fits: no fixed-n table)"
    ref = fits[REF_K]
    nref = float(ref.attrs["n_max"])
    rows = ["| g | n | " + " | ".join(f"K = {K}: measured / paper / SCE" for K in fits if K != REF_K) + " |",
            "| --- | --- | " + " | ".join("---" for K in fits if K != REF_K) + " |"]
    for g in ref.g.values:
        A = float(ref.sel(g=g).A_paper)
        for n in FIXED_N:
            cells = []
            for K, f in fits.items():
                if K == REF_K:
                    continue
                if g not in f.g.values:
                    cells.append("—")
                    continue
                d, r = f.sel(g=g), ref.sel(g=g)
                y, y0 = _at(d, "gamma_dyn", n), _at(r, "gamma_dyn", n)
                e = math.hypot(*(math.hypot(_at(x, "gamma_dyn_err", n), _at(x, "gamma_dyn_syst", n)) / _at(x, "gamma_dyn", n)
                                 for x in (d, r)))
                nm = float(f.attrs["n_max"])
                paper = math.sqrt((A - math.log(n / nm)) / (A - math.log(n / nref)))
                sce_r = _at(d, "gamma_sce", n) / _at(r, "gamma_sce", n)
                cells.append(f"{y / y0:.4f} ± {y / y0 * e:.4f} / {paper:.4f} / {sce_r:.4f}")
            rows.append(f"| {g:g} | {n:g} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def figures(fits, outdir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(outdir, exist_ok=True)
    gs = sorted({float(g) for f in fits.values() for g in f.g.values})
    colors = dict(zip(fits, plt.cm.viridis(np.linspace(0, 0.9, len(fits)))))
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), sharex=True)
    for ax, g in zip(axes.flat, gs):
        for K, f in fits.items():
            if g not in f.g.values:
                continue
            d = f.sel(g=g)
            n = d.n.values
            w = n <= 10.5
            err = np.hypot(d.gamma_dyn_err.values, np.nan_to_num(d.gamma_dyn_syst.values))
            ax.errorbar(n[w], d.gamma_dyn.values[w] / n[w] ** 4, err[w] / n[w] ** 4, fmt="o", ms=3,
                        color=colors[K], label=f"K = {K} ({f.attrs['seeds']} seeds)")
            ax.plot(n[w], d.gamma_sce.values[w] / n[w] ** 4, "-", lw=0.8, color=colors[K], alpha=0.6)
            ax.axvline(float(f.attrs["n_max"]) / 4, color=colors[K], ls=":", lw=0.8)
        ax.set_xscale("log")
        ax.set_title(f"g = {g:g}")
        ax.set_ylabel("Γ^dyn / n⁴  (lines: lattice SCE; dotted: n_max/4)")
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("|n|")
    fig.suptitle("Γ^dyn/n⁴ on the K ladder (errors: jackknife over seeds ⊕ fit window)")
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "k_ladder_gamma.png"), dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    marks = dict(zip(gs, "osD^v"))
    for g in gs:
        Ks = [K for K, f in fits.items() if g in f.g.values]
        nm = np.array([float(fits[K].attrs["n_max"]) for K in Ks])
        col = lambda key: np.array([_v(fits[K].sel(g=g), key) for K in Ks])          # noqa: E731
        tot = lambda key: np.hypot(col(key + "_err"), np.nan_to_num(col(key + "_syst")))    # noqa: E731
        axes[0].errorbar(nm, col("A_freeA"), col("A_freeA_err"), marker=marks[g], label=f"g = {g:g}")
        axes[0].axhline(col("A_paper")[0], ls=":", lw=0.8, color=axes[0].lines[-1].get_color())
        axes[1].errorbar(nm, col("C"), tot("C"), marker=marks[g], label=f"C, g = {g:g}")
        axes[1].errorbar(nm, col("C_axis"), tot("C_axis"), marker=marks[g], ls="--", mfc="none", alpha=0.7)
        axes[1].errorbar(nm, col("C_diag"), tot("C_diag"), marker=marks[g], ls=":", mfc="none", alpha=0.7)
        axes[2].errorbar(nm, col("sce_scale"), tot("sce_scale"), marker=marks[g], label=f"g = {g:g}")
    axes[0].set_title("A fitted with C (dotted: the paper's series)")
    axes[1].set_title("C, A from the series (dashed: axes, dotted: diagonals)")
    axes[2].set_title("κ: Γ^dyn = κ Γ^SCE (lattice)")
    for ax in axes:
        ax.set_xlabel("n_max = K√2")
        ax.set_xscale("log")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "k_ladder_fits.png"), dpi=110)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fits", nargs="+", default=DEFAULT_FITS, help="gamma.nc per K")
    p.add_argument("--figures", default="results/ladder/figures", help="folder for the figures ('' : none)")
    a = p.parse_args(argv)
    fits = load(a.fits)
    if not fits:
        sys.exit("k_ladder: no fits found")
    print(fit_table(fits))
    print()
    print(fixed_n_table(fits))
    if a.figures:
        figures(fits, a.figures)


if __name__ == "__main__":
    main()
