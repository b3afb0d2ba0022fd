"""The K ladder of the paper's experiment (docs/results/k-ladder.md): its tables and figures from the
published fits of each lattice.

    fvk paper ladder [--fits F.nc ...] [--figures results/ladder/figures]     (seconds)

Inputs: one ``gamma.nc`` per K (``fvk publish`` of each ladder sweep; K = 20 is the paper's own,
results/paper/gamma.nc); a missing file is named and left out.  Printed, per g and K: the seeds, the
paper's form fitted over n <= n_max/4 with A from its series (C, errors: jackknife over seeds ± fit
window, χ²/dof and its small-sample null median), with A free, along the axes and the diagonals alone,
and Γ^dyn = κ Γ^SCE (the lattice SCE's shape); then the test of the ln(n/n_max) term that needs no C: at
a fixed n, Γ^dyn(K)/Γ^dyn(K = 20) against the paper's sqrt((A − ln(n/n_max(K)))/(A − ln(n/n_max(20))))
with the series A, and against the lattice SCE's own ratio; C from the two estimates.  Figures: Γ^dyn/n⁴ against n for every K,
and the fitted A, C and κ against n_max.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import xarray as xr

from fvk.paper import PaperError

#: the fixed shells of the C-free test (on every lattice of the ladder)
FIXED_N = (1.0, 2.0, 3.0, 5.0)


def load(paths):
    """{(cutoff, K): gamma dataset} of the files that exist (the others named on stderr), square first."""
    out = {}
    for p in paths:
        if not os.path.exists(p):
            print(f"fvk paper ladder: {p} not found, left out", file=sys.stderr)
            continue
        d = xr.load_dataset(p)
        shells = os.path.join(os.path.dirname(p), "S.nc")       # the published shells carry the run options
        if "integrator" not in d.attrs and os.path.exists(shells):
            with xr.open_dataset(shells) as s:
                d.attrs.update({k: s.attrs[k] for k in ("integrator", "dt") if k in s.attrs})
        key = (d.attrs.get("cutoff", "square"), int(d.attrs["K"]))
        out[key] = combine(out[key], d) if key in out else d
    return dict(sorted(out.items(), key=lambda kv: (kv[0][0] != "square", kv[0][1])))


def seed_count(f, g) -> int:
    """The seeds behind a lattice's fits at ``g`` (per g where :func:`combine` joined two sweeps)."""
    return int(f["seeds"].sel(g=g)) if "seeds" in f.data_vars else int(f.attrs["seeds"])


def seeds(f, g=None) -> str:
    """The seeds behind a lattice's fits (at ``g``; without it, each count once: '3/10')."""
    if g is not None or "seeds" not in f.data_vars:
        return str(seed_count(f, g))
    return "/".join(str(n) for n in sorted({int(x) for x in f["seeds"].values}))


def combine(a, b):
    """One lattice's fits from two sweeps (K = 28: 3 seeds of four g and 10 of g = 0): per g the sweep with the more
    seeds, their counts per g in a ``seeds`` variable; attrs["seeds"] the fewest (what a lattice-wide rule may rely
    on)."""
    gs = sorted({float(g) for d in (a, b) for g in d.g.values})
    parts = []
    for g in gs:
        best = max((d for d in (a, b) if g in d.g.values), key=lambda d: seed_count(d, g))
        parts.append(best.sel(g=[g]).assign(seeds=("g", [seed_count(best, g)])))
    out = xr.concat(parts, "g", data_vars="all", coords="minimal", compat="override", join="outer",
                    combine_attrs="override")
    out.attrs["seeds"] = int(out["seeds"].min())
    return out


def _v(d, key):
    return float(d[key]) if key in d else math.nan


#: the shells of the ladder's error target (issue 20: ≤ 2 % on Γ^dyn and Γ^stat at n ≤ 7)
ERROR_N = 7.0


def worst_error(d, var) -> str:
    """The largest relative error of ``var`` (its jackknife error ⊕ its window systematic, where it has one) over the
    shells n <= ERROR_N, in %, and the shell it is at."""
    w = d.n.values <= ERROR_N * (1 + 1e-12)
    err = np.hypot(d[var + "_err"].values, d[var + "_syst"].values if var + "_syst" in d else 0.0)
    rel = np.where(w, err / np.abs(d[var].values), -np.inf)
    i = int(np.nanargmax(rel))
    return f"{100 * rel[i]:.1f} % ({d.n.values[i]:.3g})"


def fit_table(fits) -> str:
    rows = ["| g | cutoff, K | n_max | seeds | C ± stat ± window, χ²/dof (null) | A free ± err (series), C | "
            "C axes / diagonals, χ²/dof | κ = Γ^dyn/Γ^SCE ± err, χ²/dof | Γ^stat/Γ^dyn (n ≤ n_max/4) | "
            f"largest error of Γ^dyn / Γ^stat, n ≤ {ERROR_N:g} (at \\|n\\|) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    gs = sorted({float(g) for f in fits.values() for g in f.g.values})
    for g in gs:
        for (cut, K), f in fits.items():
            if g not in f.g.values:
                continue
            d = f.sel(g=g)
            v = lambda k: _v(d, k)           # noqa: E731
            rows.append(
                f"| {g:g} | {cut} {K} | {f.attrs['n_max']:.2f} | {seeds(f, g)} | {v('C'):.4f} ± {v('C_err'):.4f} ± "
                f"{v('C_syst'):.4f}, {v('C_chi2'):.0f} ({v('C_chi2_null'):.2f}) | {v('A_freeA'):.3f} ± "
                f"{v('A_freeA_err'):.3f} ({v('A_paper'):.3f}), {v('C_freeA'):.4f} | {v('C_axis'):.4f} / "
                f"{v('C_diag'):.4f}, {v('C_axis_chi2'):.1f} / {v('C_diag_chi2'):.1f} | {v('sce_scale'):.4f} ± "
                f"{v('sce_scale_err'):.4f}, {v('sce_scale_chi2'):.0f} | {v('qlin_ratio'):.4f} ± "
                f"{math.hypot(v('qlin_ratio_err'), v('qlin_ratio_syst')):.4f} | {worst_error(d, 'gamma_dyn')} / "
                f"{worst_error(d, 'gamma_stat')} |")
    return "\n".join(rows)


def estimator_table(fits) -> str:
    """C (series A, n <= n_max/4) from the headline estimate (S_xfit) and from each run's own S
    (gamma_dyn_run; weighted-least-squares error, the replicas of S are not in gamma.nc)."""
    from fvk.sweep.analysis import fit_paper_form

    rows = ["| g | cutoff, K | C from S_xfit ± stat | C from each run's S ± WLS error |", "| --- | --- | --- | --- |"]
    for (cut, K), f in fits.items():
        if "gamma_dyn_run" not in f:
            continue
        nm = float(f.attrs["n_max"])
        for g in f.g.values:
            d = f.sel(g=g)
            c = fit_paper_form(d.n.values, d.gamma_dyn_run.values, d.gamma_dyn_run_err.values, nm,
                               A=float(d.A_paper), n_upper=nm / 4, n_ref=0, err_seeds=int(f.attrs["seeds"]))
            rows.append(f"| {g:g} | {cut} {K} | {_v(d, 'C'):.4f} ± {_v(d, 'C_err'):.4f} | {c.C:.4f} ± {c.C_err:.4f} |")
    return "\n".join(rows)


def _at(d, var, n):
    """d[var] at the shell |n| = n (NaN where the lattice has no such shell)."""
    i = np.flatnonzero(np.isclose(d.n.values, n))
    return float(d[var].values[i[0]]) if len(i) else math.nan


def _rel_err(d, n):
    return math.hypot(_at(d, "gamma_dyn_err", n), _at(d, "gamma_dyn_syst", n)) / _at(d, "gamma_dyn", n)


def fixed_n_table(fits) -> str:
    """Per cutoff, Γ^dyn(n; K)/Γ^dyn(n; K_ref) at fixed n against the largest K_ref of that cutoff that has
    every g of the cutoff's lattices and >= 10 seeds (else the best of those two it can: a lattice with only some g,
    such as K = 34 at g = 0, would leave the other g without rows): measured (± both lattices' errors, stat and
    window, in quadrature), the paper's form with the series A (C cancels), the lattice SCE."""
    blocks = []
    for cut in dict.fromkeys(c for c, _ in fits):
        Ks = [K for c, K in fits if c == cut]
        every_g = set().union(*(set(fits[(cut, K)].g.values.tolist()) for K in Ks))
        kref = max(Ks, key=lambda K: (set(fits[(cut, K)].g.values.tolist()) >= every_g,
                                      int(fits[(cut, K)].attrs["seeds"]) >= 10, K))
        others = [K for K in Ks if K != kref]
        if not others:
            continue
        ref = fits[(cut, kref)]
        nref = float(ref.attrs["n_max"])
        rows = [f"{cut}, against K = {kref}:", "",
                "| g | n | " + " | ".join(f"K = {K}: measured / paper / SCE" for K in others) + " |",
                "| --- | --- | " + " | ".join("---" for _ in others) + " |"]
        for g in ref.g.values:
            A = float(ref.sel(g=g).A_paper)
            for n in FIXED_N:
                cells = []
                for K in others:
                    f = fits[(cut, K)]
                    if g not in f.g.values:
                        cells.append("—")
                        continue
                    d, r = f.sel(g=g), ref.sel(g=g)
                    q = _at(d, "gamma_dyn", n) / _at(r, "gamma_dyn", n)
                    e = q * math.hypot(_rel_err(d, n), _rel_err(r, n))
                    nm = float(f.attrs["n_max"])
                    paper = math.sqrt((A - math.log(n / nm)) / (A - math.log(n / nref)))
                    sce_r = _at(d, "gamma_sce", n) / _at(r, "gamma_sce", n)
                    cells.append(f"{q:.4f} ± {e:.4f} / {paper:.4f} / {sce_r:.4f}")
                rows.append(f"| {g:g} | {n:g} | " + " | ".join(cells) + " |")
        blocks.append("\n".join(rows))
    return "\n\n".join(blocks)


def _provenance(fits) -> str:
    """The lattices, their seeds and the integrator, for a figure's title."""
    parts = [f"{c} K = {K}: {seeds(f)} seeds" for (c, K), f in fits.items()]
    integ = sorted({str(f.attrs["integrator"]) for f in fits.values() if "integrator" in f.attrs})
    return "; ".join(parts) + (f"; integrator {', '.join(integ)}" if integ else "")


def _gamma_figure(fits, cut, outdir, plt):
    sub = {K: f for (c, K), f in fits.items() if c == cut}
    gs = sorted({float(g) for f in sub.values() for g in f.g.values})
    colors = dict(zip(sub, plt.cm.viridis(np.linspace(0, 0.9, len(sub)))))
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), sharex=True)
    for ax, g in zip(axes.flat, gs):
        for K, f in sub.items():
            if g not in f.g.values:
                continue
            d = f.sel(g=g)
            n = d.n.values
            w = n <= 10.5
            err = np.hypot(d.gamma_dyn_err.values, np.nan_to_num(d.gamma_dyn_syst.values))
            ax.errorbar(n[w], d.gamma_dyn.values[w] / n[w] ** 4, err[w] / n[w] ** 4, fmt="o", ms=3,
                        color=colors[K], label=f"K = {K} ({seeds(f)} seeds)")
            ax.plot(n[w], d.gamma_sce.values[w] / n[w] ** 4, "-", lw=0.8, color=colors[K], alpha=0.6)
            ax.axvline(float(f.attrs["n_max"]) / 4, color=colors[K], ls=":", lw=0.8)
        ax.set_xscale("log")
        ax.set_title(f"g = {g:g}")
        ax.set_ylabel("Γ^dyn / n⁴  (lines: lattice SCE; dotted: n_max/4)")
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("|n|")
    fig.suptitle(f"Γ^dyn/n⁴ on the K ladder, {cut} cutoff (errors: jackknife over seeds ⊕ fit window)\n"
                 + _provenance({k: f for k, f in fits.items() if k[0] == cut}), fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, f"k_ladder_gamma_{cut}.png"), dpi=110)
    plt.close(fig)


def _fits_figure(fits, outdir, plt):
    gs = sorted({float(g) for f in fits.values() for g in f.g.values})
    gcol = dict(zip(gs, plt.cm.tab10(np.arange(len(gs)))))
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    panels = (("A_freeA", "A fitted with C (dotted: the paper's series)", "A"),
              ("C", "C, A from the series", "C"),
              ("C_axis", "C along the axes (filled) and the diagonals (crossed)", "C (axes, diagonals)"),
              ("sce_scale", "κ: Γ^dyn = κ Γ^SCE (lattice)", "κ = Γ^dyn / Γ^SCE"))
    for cut, mfc in (("square", None), ("disk", "none")):
        for g in gs:
            Ks = [K for (c, K), f in fits.items() if c == cut and g in f.g.values]
            if not Ks:
                continue
            nm = np.array([float(fits[(cut, K)].attrs["n_max"]) for K in Ks])
            col = lambda key: np.array([_v(fits[(cut, K)].sel(g=g), key) for K in Ks])     # noqa: E731
            tot = lambda key: np.hypot(col(key + "_err"), np.nan_to_num(col(key + "_syst")))   # noqa: E731
            kw = dict(color=gcol[g], mfc=mfc, ls="-" if cut == "square" else "--")
            for ax, (key, title, ylabel) in zip(axes.flat, panels):
                err = col(key + "_err") if key == "A_freeA" else tot(key)
                ax.errorbar(nm, col(key), err, marker="o", label=f"g = {g:g}, {cut}", **kw)
                if key == "C_axis":
                    ax.errorbar(nm, col("C_diag"), tot("C_diag"), marker="x", **kw)
                if key == "A_freeA" and cut == "square":
                    ax.axhline(col("A_paper")[0], ls=":", lw=0.8, color=gcol[g])
                ax.set_title(title)
                ax.set_ylabel(ylabel)
    for ax in axes.flat:
        ax.set_xlabel("n_max (square: K√2; disk: K)")
        ax.legend(fontsize=6, ncol=2)
    fig.suptitle(_provenance(fits), fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "k_ladder_fits.png"), dpi=110)
    plt.close(fig)


def _ratio_figure(fits, outdir, plt):
    """Γ^stat/Γ^dyn of every square lattice against |n| (left) and against n/n_max (right), one row per g: a cutoff
    effect lines the lattices up on the right, a property of the dynamics on the left (issue 35 item 3)."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    sub = {K: f for (c, K), f in fits.items() if c == "square"}
    gs = sorted({float(g) for f in sub.values() for g in f.g.values})
    colors = dict(zip(sub, plt.cm.viridis(np.linspace(0, 0.9, len(sub)))))
    fig, axes = plt.subplots(len(gs), 2, figsize=(10, 2.6 * len(gs) + 1), sharey="row", squeeze=False)
    for row, g in zip(axes, gs):
        for K, f in sub.items():
            if g not in f.g.values:
                continue
            d = f.sel(g=g)
            n, nm = d.n.values, float(f.attrs["n_max"])
            w = n <= nm / 2
            err = np.hypot(d.ratio_stat_dyn_err.values, np.nan_to_num(d.ratio_stat_dyn_syst.values)
                           if "ratio_stat_dyn_syst" in d else 0.0)
            for ax, x in ((row[0], n), (row[1], n / nm)):
                ax.errorbar(x[w], d.ratio_stat_dyn.values[w], err[w], fmt="o", ms=2.5, lw=0.6, color=colors[K],
                            label=f"K = {K} ({seeds(f, g)} seeds)")
        for ax, xl in ((row[0], "|n|"), (row[1], "n / n_max")):
            ax.axhline(1, color="k", lw=0.8)
            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xlabel(xl)
            ax.set_title(f"g = {g:g}", fontsize=9)
        row[1].axvline(0.25, color="0.5", ls="--", lw=0.8)
        row[0].set_ylabel("Γ^stat / Γ^dyn")
        row[0].legend(fontsize=6)
    fig.suptitle("Γ^stat/Γ^dyn on the square K ladder against n and n/n_max, n ≤ n_max/2 (errors: jackknife over "
                 "seeds ⊕ fit window; dashed: n_max/4)\n" + _provenance({k: f for k, f in fits.items()
                                                                         if k[0] == "square"}), fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "k_ladder_ratio.png"), dpi=110)
    plt.close(fig)


def figures(fits, outdir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(outdir, exist_ok=True)
    for cut in dict.fromkeys(c for c, _ in fits):
        _gamma_figure(fits, cut, outdir, plt)
    _fits_figure(fits, outdir, plt)
    _ratio_figure(fits, outdir, plt)


def run(a) -> int:
    fits = load(a.fits)
    if not fits:
        raise PaperError("no fits found: " + ", ".join(a.fits))
    print(fit_table(fits))
    print()
    print(fixed_n_table(fits))
    print()
    print(estimator_table(fits))
    if a.figures:
        figures(fits, a.figures)
        print(f"fvk paper ladder: figures written to {a.figures}", file=sys.stderr)
    return 0
