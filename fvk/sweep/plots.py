"""The paper's four figures and simulation vs SCE, from the merged and fits datasets."""

from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np

from fvk.sweep import analysis
from fvk.theory import sce

__all__ = ["FIGURES", "FORMATS", "make_figures", "select_g", "footer"]

FIGURES = {
    "fig1_S_t": "S_n(t) for the first shells with fits",
    "fig2_gamma_dyn": "Gamma_dyn vs n and Gamma_dyn/n^4 with C(g) fits",
    "fig3_gamma_g0": "Gamma_stat and Gamma_dyn at g = 0",
    "fig4_ratio": "Gamma_stat/Gamma_dyn vs n",
    "fig5_sce": "simulation vs lattice SCE",
    "fig6_anisotropy": "Gamma along the axes and the diagonals vs the lattice SCE",
}


def _nearest(values, target):
    values = np.asarray(values, float)
    return int(np.argmin(np.abs(values - target)))


def save_figure(fig, outdir, name):
    """Write ``fig`` to outdir/name atomically (temp file + rename), close it; the path."""
    import matplotlib.pyplot as plt

    from fvk.io import atomic_write

    path = os.path.join(outdir, name)
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format=os.path.splitext(name)[1][1:] or "png"))
    finally:
        plt.close(fig)
    return path


GAMMA_DYN = r"$\Gamma^{\rm dyn}_{n}$"
GAMMA_STAT = r"$\Gamma^{\rm stat}_{n}$"
NLABEL = r"$|\mathbf{n}|$"


def _window(ax, n_max, label=True):
    """Mark the paper's fit window n <= n_max/4."""
    ax.axvline(n_max / 4, color="0.5", lw=0.8, ls="--")
    if label:
        ax.text(n_max / 4, 0.02, r" $n_{\max}/4$", transform=ax.get_xaxis_transform(), color="0.4", fontsize=8)


def _logx(ax):
    """Log x axis with plain-number tick labels (1, 2, 5, 10 rather than 2 x 10^0)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def _seed_sem(da):
    """Seed-to-seed standard error of a (..., seed, ...) DataArray (NaN with one seed)."""
    ns = da.sizes["seed"]
    return da.std("seed", ddof=1) / math.sqrt(ns) if ns > 1 else da.isel(seed=0) * np.nan


def _file(name: str, fmt: str) -> str:
    """The file name of a declared figure (FIGURES is the one list: the Snakemake rule builds its outputs from it)."""
    if name not in FIGURES:
        raise KeyError(f"{name} is not in fvk.sweep.plots.FIGURES")
    return f"{name}.{fmt}"


class _Figure(NamedTuple):
    """What every figure function reads."""
    plt: object
    gs: np.ndarray
    n: np.ndarray
    n_max: float
    t: np.ndarray
    colors: list
    markers: str
    merged: object
    fits: object
    outdir: str
    fmt: str = "png"
    fit_gs: tuple = (0.1, 1.0)


#: file formats of the figures (matplotlib writes each by its extension)
FORMATS = ("png", "pdf", "svg")


def footer(merged) -> str:
    """What every figure states about its data: lattice, seeds, integrator, dt (from the merged file)."""
    a = merged.attrs
    seeds = merged.sizes.get("seed", 0)
    bits = [f"K = {int(a['K'])}" if "K" in a else None, f"{seeds} seed{'s' * (seeds != 1)}",
            f"{a['integrator']}" if "integrator" in a else None, f"dt = {float(a['dt']):.3g}" if "dt" in a else None]
    return "fvk: " + ", ".join(b for b in bits if b)


def _save(ctx, fig, name):
    """Stamp ``fig`` with the data's footer and write it as outdir/name.<fmt>."""
    fig.text(0.995, 0.005, footer(ctx.merged), ha="right", va="bottom", fontsize=6, color="0.4")
    return save_figure(fig, ctx.outdir, _file(name, ctx.fmt))


def select_g(merged, fits, gs):
    """(merged, fits) at the bending parameters ``gs`` of the sweep only; ValueError naming the sweep's g for one
    it does not hold."""
    have = [float(g) for g in fits["g"].values]
    idx = []
    for g in gs:
        hit = [i for i, h in enumerate(have) if abs(h - g) <= 1e-9 * max(1.0, abs(g))]
        if not hit:
            raise ValueError(f"--g: {g:g} is not a g of this sweep ({', '.join(f'{h:g}' for h in have)})")
        idx += [i for i in hit if i not in idx]
    return merged.isel(g=idx), fits.isel(g=idx)


def make_figures(merged, fits, outdir: str, g=None, fmt: str = "png") -> list[str]:
    """Every figure of :data:`FIGURES` that the data allow (fig6 needs the per-mode fits), one function each, as
    ``fmt`` files (png, pdf, svg).  ``g``: the bending parameters to draw (default all; fig1 at the one nearest
    0.1, fig2's C fits at 0.1 and 1), each of the sweep's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if fmt not in FORMATS:
        raise ValueError(f"--format: {fmt!r} is not one of {', '.join(FORMATS)}")
    fit_gs = (0.1, 1.0)
    if g:
        merged, fits = select_g(merged, fits, g)
        fit_gs = tuple(float(x) for x in fits["g"].values)
    os.makedirs(outdir, exist_ok=True)
    c = _Figure(plt, fits["g"].values, fits["n"].values, float(fits.attrs["n_max"]), merged["t"].values,
                plt.rcParams["axes.prop_cycle"].by_key()["color"], "osD^vP*X", merged, fits, outdir, fmt, fit_gs)
    paths = [globals()["_" + name](c) for name in FIGURES]          # _fig1_S_t(c), ...
    return [p for p in paths if p is not None]


def _fig1_S_t(ctx):
    """S_n(t) at g ≈ 0.1, first shells, seed-to-seed error bars and the fits over their windows."""
    plt, gs, n, n_max, t, colors, markers, merged, fits, outdir = ctx[:10]
    ig = _nearest(gs, 0.1)
    Sg = merged[fits.attrs.get("estimator", "S")].isel(g=ig).transpose("seed", "n", "t")   # what the fits used
    S, Se = Sg.mean("seed").values, _seed_sem(Sg).values
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    kmax = min(5, len(n))
    tmax = 0.0
    for k in range(kmax):
        c = colors[k % len(colors)]
        gam = float(fits["gamma_dyn"].isel(g=ig, n=k))
        end = min(3.0 / gam if math.isfinite(gam) and gam > 0 else t[-1], t[np.isfinite(S[k])][-1])
        tmax = max(tmax, end)
        use = (t <= end) & (S[k] > 0)
        ax.errorbar(t[use], S[k][use], Se[k][use], fmt=markers[k % len(markers)], ms=3, color=c, lw=0.8,
                    label=rf"$|\mathbf{{n}}| = {n[k]:.3g}$")
        if math.isfinite(gam):
            tt = np.linspace(0, end, 50)
            ax.plot(tt, S[k, 0] * np.exp(-gam * tt), "-", color=c, lw=1)
    ax.set_yscale("log")
    ax.set_xlim(0, tmax)
    ax.set_xlabel(r"$t$")
    ax.set_ylabel(r"$S_{\mathbf{n}}(t)$")
    ax.set_title(rf"$g = {gs[ig]:g}$: $S_{{\mathbf{{n}}}}(t)$, lines: fits of $\log S$")
    ax.legend(fontsize=8)
    return _save(ctx, fig, "fig1_S_t")


def _fig2_gamma_dyn(ctx):
    """Γ_dyn vs n, and Γ_dyn / n^4, with the paper's fit form in its window."""
    plt, gs, n, n_max, t, colors, markers, merged, fits, outdir = ctx[:10]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 7.4), sharex=True)
    nn = np.linspace(n.min(), n.max(), 200)
    for i, g in enumerate(gs):
        y, e = fits["gamma_dyn"].values[i], fits["gamma_dyn_err"].values[i]
        c = colors[i % len(colors)]
        a1.errorbar(n, y, e, fmt=markers[i % len(markers)], ms=3, color=c, lw=0.8, label=rf"$g = {g:g}$")
        a2.errorbar(n, y / n**4, e / n**4, fmt=markers[i % len(markers)], ms=3, color=c, lw=0.8)
        C = float(fits["C"].values[i])
        if math.isfinite(C) and any(abs(g - h) < 1e-12 for h in ctx.fit_gs):
            f = n_max**4 * C * (nn / n_max) ** 4 * np.sqrt(sce.A_series(g) - np.log(nn / n_max))
            ls = "-" if i % 2 == 0 else ":"
            a1.plot(nn, f, ls, color=c, label=rf"fit $g = {g:g}$: $C = {C:.3g}$")
            a2.plot(nn, f / nn**4, ls, color=c)
    fin = np.isfinite(fits["gamma_dyn"].values[:, 0])
    y0 = np.nanmax(fits["gamma_dyn"].values[:, 0]) if fin.any() else 1
    a1.plot(nn, y0 * (nn / n[0]) ** 4, "--", color="k", lw=0.8, label=r"$\propto n^4$")
    for ax in (a1, a2):
        _logx(ax)
        _window(ax, n_max, label=ax is a2)
    a1.set_yscale("log")
    a1.set_ylabel(GAMMA_DYN)
    a1.legend(fontsize=7)
    a2.set_xlabel(NLABEL)
    a2.set_ylabel(GAMMA_DYN + r"$/n^4$")
    return _save(ctx, fig, "fig2_gamma_dyn")


def _fig3_gamma_g0(ctx):
    """Γ_stat and Γ_dyn at g = 0 (nearest)."""
    plt, gs, n, n_max, t, colors, markers, merged, fits, outdir = ctx[:10]
    i0 = _nearest(gs, 0.0)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.errorbar(n, fits["gamma_stat"].values[i0], fits["gamma_stat_err"].values[i0], fmt="+", ms=6, lw=0.8,
                label=GAMMA_STAT + r"$= n^2/(2S_{\mathbf{n}}(0))$")
    ax.errorbar(n, fits["gamma_dyn"].values[i0], fits["gamma_dyn_err"].values[i0], fmt="o", ms=4, mfc="none",
                lw=0.8, label=GAMMA_DYN + r" (fit of $S_{\mathbf{n}}(t)$)")
    _logx(ax)
    ax.set_yscale("log")
    ax.set_xlabel(NLABEL)
    ax.set_ylabel(r"$\Gamma_n$")
    ax.set_title(rf"$g = {gs[i0]:g}$")
    ax.legend()
    return _save(ctx, fig, "fig3_gamma_g0")


def _fig4_ratio(ctx):
    """Ratio, every g, the y range from the data; beside it the paper's window n <= n_max/4 zoomed, with each g's
    window mean and its band of ± (statistical ⊕ window systematic)."""
    plt, gs, n, n_max, t, colors, markers, merged, fits, outdir = ctx[:10]
    fig, (ax, az) = plt.subplots(1, 2, figsize=(10.4, 4.4), gridspec_kw={"width_ratios": [1.25, 1]})
    lo, hi = 1.0, 1.0
    win = n <= n_max / 4 * (1 + 1e-12)
    for i, g in enumerate(gs):
        r, e = fits["ratio_stat_dyn"].values[i], fits["ratio_stat_dyn_err"].values[i]
        style = dict(fmt=markers[i % len(markers)], ms=3, lw=0.8, color=colors[i % len(colors)])
        ax.errorbar(n * (1 + 0.012 * i), r, e, label=rf"$g = {g:g}$", **style)
        az.errorbar(n[win] * (1 + 0.012 * i), r[win], e[win], **style)
        ok = np.isfinite(r)
        if ok.any():
            lo, hi = min(lo, np.nanmin(r[ok] - np.nan_to_num(e[ok]))), max(hi, np.nanmax(r[ok] + np.nan_to_num(e[ok])))
        if "qlin_ratio" in fits:
            m = float(fits["qlin_ratio"].values[i])
            band = math.hypot(float(fits["qlin_ratio_err"].values[i]), float(fits["qlin_ratio_syst"].values[i]))
            az.axhline(m, color=colors[i % len(colors)], lw=0.8)
            az.axhspan(m - band, m + band, color=colors[i % len(colors)], alpha=0.15, lw=0)
    for a in (ax, az):
        a.axhline(1, color="k", lw=0.8)
        _logx(a)
        a.set_xlabel(NLABEL)
    _window(ax, n_max)
    pad = 0.05 * max(hi - lo, 0.1)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_ylabel(GAMMA_STAT + r"$/$" + GAMMA_DYN)
    ax.legend(fontsize=8)
    az.set_title(r"$n \leq n_{\max}/4$: window means, bands $\pm$ (stat $\oplus$ window syst.)", fontsize=9)
    return _save(ctx, fig, "fig4_ratio")


def _fig5_sce(ctx):
    """Simulation vs lattice SCE."""
    plt, gs, n, n_max, t, colors, markers, merged, fits, outdir = ctx[:10]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 7.4), sharex=True)
    for i, g in enumerate(gs):
        c = colors[i % len(colors)]
        y, e, gs_ = fits["gamma_dyn"].values[i], fits["gamma_dyn_err"].values[i], fits["gamma_sce"].values[i]
        a1.errorbar(n, y, e, fmt=markers[i % len(markers)], ms=3, color=c, lw=0.8, label=rf"simulation $g = {g:g}$")
        a1.plot(n, gs_, "-", color=c, lw=1, label=rf"lattice SCE $g = {g:g}$")
        a2.errorbar(n * (1 + 0.012 * i), y / gs_, e / gs_, fmt=markers[i % len(markers)], ms=3, color=c, lw=0.8)
    _logx(a1)
    a1.set_yscale("log")
    a1.set_ylabel(r"$\Gamma_n$")
    a1.legend(fontsize=6, ncol=2)
    a2.axhline(1, color="k", lw=0.8)
    _window(a2, n_max)
    a2.set_xlabel(NLABEL)
    a2.set_ylabel(GAMMA_DYN + r"$/\Gamma^{\rm SCE}_n$")
    return _save(ctx, fig, "fig5_sce")


def _fig6_anisotropy(ctx):
    """Anisotropy: along the axes against the diagonals, relative to the lattice SCE's own values."""
    plt, gs, n, n_max, t, colors, markers, merged, fits, outdir = ctx[:10]
    if "gamma_dyn_axis" not in fits:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    for ax, kind, lab in ((axes[0], "dyn", GAMMA_DYN), (axes[1], "stat", GAMMA_STAT)):
        for i, g in enumerate(gs):
            c = colors[i % len(colors)]
            for name, mk, fill in (("axis", "o", c), ("diag", "s", "none")):
                dim = f"n_{name}"
                x = fits[dim].values
                y = fits[f"gamma_{kind}_{name}"].values[i] / fits[f"gamma_sce_{name}"].values[i]
                e = fits[f"gamma_{kind}_{name}_err"].values[i] / fits[f"gamma_sce_{name}"].values[i]
                ax.errorbar(x, y, e, fmt=mk, ms=3, color=c, mfc=fill, lw=0.8,
                            label=rf"$g = {g:g}$, {'axes' if name == 'axis' else 'diagonals'}")
        ax.axhline(1, color="k", lw=0.8)
        _window(ax, n_max)
        _logx(ax)
        ax.set_xlabel(NLABEL)
        ax.set_ylabel(lab + r"$/\Gamma^{\rm SCE}$ (same direction)")
    axes[0].legend(fontsize=6, ncol=2)
    return _save(ctx, fig, "fig6_anisotropy")


def _qlin_lines(fits) -> list[str]:
    """The summary's quasi-linearity block: the window mean per g with both errors and z; at few seeds a line on
    what their errors are worth."""
    if "qlin_ratio" not in fits:
        return []
    seeds = int(fits.attrs.get("seeds", 0))
    lines = [f"Quasi-linearity over n <= n_max/4: error-weighted mean of Gamma_stat/Gamma_dyn +- stat "
             f"(jackknife, {seeds} seeds) +- window systematic; shells off 1 by > 2 sigma:"]
    for i, g in enumerate(fits["g"].values):
        q = {k: float(fits[k].values[i]) for k in ("qlin_ratio", "qlin_ratio_err", "qlin_ratio_syst",
                                                    "qlin_ratio_outliers")}
        z = (q["qlin_ratio"] - 1) / math.hypot(q["qlin_ratio_err"], q["qlin_ratio_syst"])
        lines.append(f"  g = {g:<5g} {q['qlin_ratio']:.4f} +- {q['qlin_ratio_err']:.4f} +- "
                     f"{q['qlin_ratio_syst']:.4f}   (z = {z:+.1f} with both; {q['qlin_ratio_outliers']:.0f} shells off)")
    lines.append("  (the window systematic moves the floor only: the fit's start and the shells' weights move the "
                 "mean more, fvk paper systematics)")
    if 1 < seeds < analysis.FEW_SEEDS:
        # fits from before fvk fit smoothed the few-seed weights say what they took (each fit's comment)
        weights = _few_seed_weights(fits)
        lines.append(f"  ({seeds} seeds: every error here has {seeds - 1} degrees of freedom, itself uncertain by "
                     f"~{100 / math.sqrt(2 * (seeds - 1)):.0f} % and a 68 % interval {analysis.t_quantile(seeds):.2f} x "
                     f"wide; {weights}fvk paper continuum pools such errors across shells)")
    return lines


def _few_seed_weights(fits) -> str:
    """The summary's clause on which of the window mean, C and κ weighed their shells by the errors smoothed across
    shells (:data:`analysis.SMOOTHED_WEIGHTS` in the variable's comment) and which by their own few-seed 1/err²."""
    names = {"qlin_ratio": "the window mean", "C": "C", "sce_scale": "kappa"}
    smooth = [name for key, name in names.items()
              if key in fits and analysis.SMOOTHED_WEIGHTS in fits[key].attrs.get("comment", "")]
    own = [name for key, name in names.items() if key in fits and name not in smooth]
    if not smooth:
        return "the 1/err^2 weights come from them too: "
    join = lambda v: v[0] if len(v) == 1 else ", ".join(v[:-1]) + " and " + v[-1]      # noqa: E731
    verb = "weights its" if len(smooth) == 1 else "weight their"
    rest = f" ({join(own)} by {'its' if len(own) == 1 else 'their'} own 1/err^2)" if own else ""
    return f"{join(smooth)} {verb} shells by their errors smoothed across shells{rest}, and "


def summary(fits, n_frac=0.5) -> str:
    """A few lines: Γ_stat/Γ_dyn and Γ_dyn/Γ_SCE averaged over |n| <= n_frac·n_max, per g."""
    n = fits["n"].values
    n_max = float(fits.attrs["n_max"])
    sel = n <= n_frac * n_max
    lines = [f"|n| <= {n_frac:g} n_max = {n_frac * n_max:.3g}: mean ratios over shells (with fits)"]
    for i, g in enumerate(fits["g"].values):
        r = fits["ratio_stat_dyn"].values[i][sel]
        q = fits["ratio_dyn_sce"].values[i][sel]
        lines.append(f"  g = {g:<5g} Gamma_stat/Gamma_dyn = {np.nanmean(r):.3f} (range {np.nanmin(r):.3f}-"
                     f"{np.nanmax(r):.3f})   Gamma_dyn/Gamma_SCE = {np.nanmean(q):.3f}")
    lines += _qlin_lines(fits)
    if "gamma_dyn_window_reached" in fits:
        sel4 = n <= 0.25 * n_max * (1 + 1e-12)
        short = [f"{g:g}: {int(np.sum(fits['gamma_dyn_window_reached'].values[i][sel4] > 0.2))}"
                 for i, g in enumerate(fits["g"].values)]
        lines.append("Gamma_dyn windows that end at the largest lag before S/S(0) = 0.2 (shells n <= n_max/4, per g): "
                     + ", ".join(short))
    lines.append(f"C of the paper's fit form ({fits['C'].attrs.get('window', 'n <= n_max/4')}; all shells separately); "
                 "chi2/dof with its median if the form held and the p-value:")
    for i, g in enumerate(fits["g"].values):
        v = lambda k: float(fits[k].values[i]) if k in fits else math.nan          # noqa: E731
        lines.append(f"  g = {g:<5g} C = {v('C'):.4g} +- {v('C_err'):.2g} +- {v('C_syst'):.2g} "
                     f"(chi2/dof {v('C_chi2'):.3g}, null {v('C_chi2_null'):.2g}, p {v('C_p'):.2g});  all shells: C = "
                     f"{v('C_all'):.4g} +- {v('C_all_err'):.2g} (chi2/dof {v('C_all_chi2'):.3g}, p {v('C_all_p'):.2g})")
        if "C_freeA" in fits:
            lines.append(f"          A free: A = {v('A_freeA'):.3g} +- {v('A_freeA_err'):.2g} (series {v('A_paper'):.3g}), "
                         f"C = {v('C_freeA'):.4g} +- {v('C_freeA_err'):.2g} (chi2/dof {v('C_freeA_chi2'):.3g}, "
                         f"p {v('C_freeA_p'):.2g})")
    if "gamma_dyn_axis" in fits:
        lines.append("Anisotropy: Gamma/Gamma_SCE along the axes | along the diagonals (same direction's SCE), "
                     "mean over |n| <= n_max/2:")
        for i, g in enumerate(fits["g"].values):
            cells = []
            for kind in ("dyn", "stat"):
                for name in ("axis", "diag"):
                    x = fits[f"n_{name}"].values
                    r = fits[f"gamma_{kind}_{name}"].values[i] / fits[f"gamma_sce_{name}"].values[i]
                    cells.append(np.nanmean(r[x <= n_frac * n_max]))
            lines.append(f"  g = {g:<5g} Gamma_dyn {cells[0]:.3f} | {cells[1]:.3f}   Gamma_stat {cells[2]:.3f} | "
                         f"{cells[3]:.3f}")
    from fvk.sweep.fit import fit_warnings

    warn = fit_warnings(fits)
    if warn:
        lines += ["Warnings:"] + [f"  {w}" for w in warn]
    return "\n".join(lines)


