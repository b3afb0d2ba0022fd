"""The paper's four figures and simulation vs SCE, from the merged and fits datasets."""

from __future__ import annotations

import math
import os

import numpy as np

from . import sce

__all__ = ["FIGURES", "make_figures"]

FIGURES = {
    "fig1_S_t": "S_n(t) for the first shells with fits",
    "fig2_gamma_dyn": "Gamma_dyn vs n and Gamma_dyn/n^4 with C(g) fits",
    "fig3_gamma_g0": "Gamma_stat and Gamma_dyn at g = 0",
    "fig4_ratio": "Gamma_stat/Gamma_dyn vs n",
    "fig5_sce": "simulation vs lattice SCE",
}


def _nearest(values, target):
    values = np.asarray(values, float)
    return int(np.argmin(np.abs(values - target)))


def save_figure(fig, outdir, name):
    """Write ``fig`` to outdir/name atomically (temp file + rename), close it; the path."""
    import matplotlib.pyplot as plt

    from .io import atomic_write

    path = os.path.join(outdir, name)
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format=os.path.splitext(name)[1][1:] or "png"))
    finally:
        plt.close(fig)
    return path


def make_figures(merged, fits, outdir: str) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(outdir, exist_ok=True)
    gs = fits["g"].values
    n = fits["n"].values
    n_max = float(fits.attrs["n_max"])
    t = merged["t"].values
    paths = []
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    # 1: S_n(t) at g ≈ 0.1
    ig = _nearest(gs, 0.1)
    S = merged["S"].isel(g=ig).mean("seed").transpose("n", "t").values
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for k in range(min(5, len(n))):
        c = colors[k % len(colors)]
        ax.semilogy(t, S[k], "o", ms=3, color=c, label=f"|n| = {n[k]:.3g}")
        gam = float(fits["gamma_dyn"].isel(g=ig, n=k))
        if math.isfinite(gam):
            ax.semilogy(t, S[k, 0] * np.exp(-gam * t), "-", color=c, lw=1)
    ax.set_xlim(0, t[-1] / 2)
    ax.set_ylim(S[: min(5, len(n)), 0].min() * 1e-2, S[0, 0] * 2)
    ax.set_xlabel("t")
    ax.set_ylabel("S_n(t)")
    ax.set_title(f"g = {gs[ig]:g}: S_n(t) and exponential fits")
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, outdir, "fig1_S_t.png"))

    # 2: Γ_dyn vs n, and Γ_dyn / n^4
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
    nn = np.linspace(n.min(), n.max(), 200)
    for i, g in enumerate(gs):
        y, e = fits["gamma_dyn"].values[i], fits["gamma_dyn_err"].values[i]
        c = colors[i % len(colors)]
        a1.errorbar(n, y, e, fmt="o", ms=3, color=c, label=f"g = {g:g}")
        a2.errorbar(n, y / n**4, e / n**4, fmt="o", ms=3, color=c)
        C = float(fits["C"].values[i])
        if math.isfinite(C) and (abs(g - 0.1) < 1e-12 or abs(g - 1) < 1e-12):
            f = n_max**4 * C * (nn / n_max) ** 4 * np.sqrt(sce.A_series(g) - np.log(nn / n_max))
            a1.plot(nn, f, "-" if abs(g - 0.1) < 1e-12 else ":", color=c, label=f"fit g = {g:g}, C = {C:.3g}")
            a2.plot(nn, f / nn**4, "-" if abs(g - 0.1) < 1e-12 else ":", color=c)
    y0 = np.nanmax(fits["gamma_dyn"].values[:, 0]) if np.isfinite(fits["gamma_dyn"].values[:, 0]).any() else 1
    a1.plot(nn, y0 * (nn / n[0]) ** 4, "--", color="k", lw=0.8, label="∝ n^4")
    a1.set_xscale("log")
    a1.set_yscale("log")
    a1.set_ylabel("Γ_dyn")
    a1.legend(fontsize=7)
    a2.set_xlabel("|n|")
    a2.set_ylabel("Γ_dyn / n^4")
    paths.append(save_figure(fig, outdir, "fig2_gamma_dyn.png"))

    # 3: Γ_stat and Γ_dyn at g = 0 (nearest)
    i0 = _nearest(gs, 0.0)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.errorbar(n, fits["gamma_stat"].values[i0], fits["gamma_stat_err"].values[i0], fmt="s", ms=3,
                label="Γ_stat = n²/(2S(0))")
    ax.errorbar(n, fits["gamma_dyn"].values[i0], fits["gamma_dyn_err"].values[i0], fmt="o", ms=3, mfc="none",
                label="Γ_dyn (fit of S(t))")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("|n|")
    ax.set_ylabel("Γ")
    ax.set_title(f"g = {gs[i0]:g}")
    ax.legend()
    paths.append(save_figure(fig, outdir, "fig3_gamma_g0.png"))

    # 4: ratio
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for i, g in enumerate(gs):
        ax.errorbar(n * (1 + 0.01 * i), fits["ratio_stat_dyn"].values[i], fits["ratio_stat_dyn_err"].values[i],
                    fmt="o", ms=3, label=f"g = {g:g}")
    ax.axhline(1, color="k", lw=0.8)
    ax.set_xlabel("|n|")
    ax.set_ylabel("Γ_stat / Γ_dyn")
    ax.set_ylim(0.5, 1.5)
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, outdir, "fig4_ratio.png"))

    # 5: simulation vs SCE
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
    for i, g in enumerate(gs):
        c = colors[i % len(colors)]
        a1.errorbar(n, fits["gamma_dyn"].values[i], fits["gamma_dyn_err"].values[i], fmt="o", ms=3, color=c,
                    label=f"simulation g = {g:g}")
        a1.plot(n, fits["gamma_sce"].values[i], "-", color=c, lw=1)
        a2.plot(n, fits["ratio_dyn_sce"].values[i], "o", ms=3, color=c)
    a1.set_xscale("log")
    a1.set_yscale("log")
    a1.set_ylabel("Γ (lines: lattice SCE)")
    a1.legend(fontsize=7)
    a2.axhline(1, color="k", lw=0.8)
    a2.set_xlabel("|n|")
    a2.set_ylabel("Γ_dyn / Γ_SCE")
    paths.append(save_figure(fig, outdir, "fig5_sce.png"))
    return paths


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
                     f"{np.nanmax(r):.3f})   Gamma_dyn/Gamma_SCE = {np.nanmean(q):.3f}   C = "
                     f"{float(fits['C'].values[i]):.4g}")
    return "\n".join(lines)


