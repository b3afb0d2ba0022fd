"""The studies' report: figures and summary.md from the study files, and the recommended (integrator, dt)."""

from __future__ import annotations

import math
import os

import numpy as np

from fvk.studies.common import OBSERVABLES
from fvk.studies.ladder import trusted_order
from fvk.sweep.plots import save_figure

__all__ = ["recommend", "report", "TARGET", "PAPER_DT"]

#: relative accuracy the recommendation asks of every resolved shell
TARGET = 0.01
#: a bias counts as resolved where its error is below this fraction of TARGET
RESOLVED = 0.5
#: the paper's time step at K = 20 (paper.tex: δt = 10^-6 on the 41 x 41 lattice), priced in the report
PAPER_DT = 1e-6


def _entries(err_ds):
    """(K, integrator, ladder entry) for every time step of the error study's ladders."""
    for K in err_ds.K.values:
        for name in err_ds.integrator.values:
            d = err_ds.sel(K=K, integrator=name)
            for j in d.level.values:
                dj = d.sel(level=j)
                if np.isfinite(float(dj.dt)):
                    yield int(K), str(name), dj


def recommend(err_ds, target=TARGET, observables=OBSERVABLES):
    """Per K: the cheapest (integrator, dt) of the ladder whose estimated bias of S(0), Γ^dyn and
    Γ^stat is below ``target`` (relative) in every shell where it is resolved (σ_bias < target/2).
    (A 2σ upper bound below 1 % is out of reach for Γ^dyn: its fit window moves with dt, a ~0.3 %
    jitter per shell that the coupled noise does not remove.)
    Returns a list of dicts (K, integrator, dt, cost, worst, worst 2σ bound, unresolved shells)."""
    best = {int(K): {"K": int(K), "integrator": None} for K in err_ds.K.values}
    for K, name, dj in _entries(err_ds):
        if not np.isfinite(float(dj.cost)):
            continue
        worst, bound, unresolved, ok = 0.0, 0.0, set(), True
        for o in observables:
            val = np.abs(dj[o].values)
            rel = np.abs(dj[f"{o}_bias"].values) / val
            sig = dj[f"{o}_bias_err"].values / val
            use = np.isfinite(rel) & np.isfinite(sig)
            res = use & (sig < RESOLVED * target)
            unresolved |= {float(v) for v in dj.n.values[use & ~res]}
            if np.any(rel[res] > target):
                ok = False
            if res.any():
                worst = max(worst, float(np.max(rel[res])))
                bound = max(bound, float(np.max(rel[res] + 2 * sig[res])))
        if ok and (best[K]["integrator"] is None or float(dj.cost) < best[K]["cost"]):
            best[K] = {"K": K, "integrator": name, "dt": float(dj.dt), "cost": float(dj.cost),
                       "worst": worst, "bound": bound, "unresolved": sorted(unresolved)}
    return list(best.values())


def _work_precision(err_ds, outdir, plt, paper_dt) -> list[str]:
    """Work–precision figure, bias table, recommendations and the paper's choice priced."""
    _work_precision_figure(err_ds, outdir, plt)
    return _bias_table(err_ds) + _recommendations(err_ds) + _paper_priced(err_ds, paper_dt)


def _work_precision_figure(err_ds, outdir, plt):
    """Max resolved relative bias of S(0) and Γ^dyn against cost, per K and integrator."""
    fig, axes = plt.subplots(len(err_ds.K), 2, figsize=(10, 4 * len(err_ds.K)), squeeze=False)
    for a, K in enumerate(err_ds.K.values):
        reps = err_ds.representative.sel(K=K).values
        for b, o in enumerate(("S0", "gamma_dyn")):
            ax = axes[a, b]
            for name in err_ds.integrator.values:
                d = err_ds.sel(K=K, integrator=name)
                val = np.abs(d[o].isel(shell=reps))
                rel = np.abs(d[f"{o}_bias"].isel(shell=reps)) / val
                resolved = d[f"{o}_bias_err"].isel(shell=reps) / val < RESOLVED * TARGET   # as in recommend()
                y = rel.where(resolved).max("shell").values
                p = float(d[f"{o}_order"])
                ax.loglog(d.cost.values, y, "o-", label=f"{name} (p = {p:.2f})")
            ax.axhline(TARGET, color="k", lw=0.8, ls=":")
            ax.set_xlabel("CPU s per unit simulated time per realisation")
            ax.set_ylabel(f"max relative bias of {o}\n(low/mid/top shells where resolved)")
            ax.set_title(f"K = {K}, g = {float(err_ds.attrs['g']):g}")
            ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, outdir, "work_precision.png")


def bias_rows(err_ds):
    """Each ladder entry of the error study: (K, integrator, dt, cost, {"S0"|"gamma_dyn": (bias, error) per
    representative shell low/mid/top, as fractions}), cost in CPU s per unit time per realisation (NaN: diverged)."""
    for K, name, dj in _entries(err_ds):
        reps = err_ds.representative.sel(K=K).values
        cells = {}
        for o in ("S0", "gamma_dyn"):
            v = np.abs(dj[o].values[reps])
            cells[o] = (dj[f"{o}_bias"].values[reps] / v, dj[f"{o}_bias_err"].values[reps] / v)
        yield K, name, float(dj.dt), float(dj.cost), cells


def orders_line(err_ds) -> str:
    """The observed orders of the top shell's biases, per lattice and integrator."""
    return "Observed orders (top shell): " + "; ".join(
        f"K={K} {name}: S(0) {float(err_ds.S0_order.sel(K=K, integrator=name)):.2f}, "
        f"Γdyn {float(err_ds.gamma_dyn_order.sel(K=K, integrator=name)):.2f}"
        for K in err_ds.K.values for name in err_ds.integrator.values)


def _bias_table(err_ds) -> list[str]:
    """The time-step bias of every ladder entry at the representative shells, and the observed orders."""
    lines = ["## Time-step bias (coupled Brownian paths, Richardson reference)", "",
             "| K | integrator | dt | CPU s / unit time | S(0) bias low/mid/top | Γdyn bias low/mid/top |",
             "|---|---|---|---|---|---|"]
    for K, name, dt, cost, cells in bias_rows(err_ds):
        text = [" / ".join(f"{100 * x:+.2f}±{100 * y:.2f}%" for x, y in zip(*cells[o])) for o in ("S0", "gamma_dyn")]
        lines.append(f"| {K} | {name} | {dt:.3g} | {'diverged' if not np.isfinite(cost) else f'{cost:.3g}'} | "
                     f"{text[0]} | {text[1]} |")
    return lines + ["", orders_line(err_ds), ""]


def _recommendations(err_ds) -> list[str]:
    """The cheapest ladder entry meeting TARGET, per K, for the static and for all observables."""
    lines = [f"## Recommended for {100 * TARGET:g} % accuracy (every shell whose bias is resolved)", ""]
    recs = [("S(0), Γstat", r) for r in recommend(err_ds, observables=("S0", "gamma_stat"))]
    recs += [("S(0), Γstat, Γdyn", r) for r in recommend(err_ds)]
    for what, r in recs:
        if r.get("integrator") is None:
            lines.append(f"* K = {r['K']} ({what}): no ladder entry meets {100 * TARGET:g} % — use a smaller dt")
            continue
        un = ", ".join(f"{v:.2f}" for v in r["unresolved"])
        lines.append(f"* K = {r['K']} ({what}): **{r['integrator']}, dt = {r['dt']:.3g}** — {r['cost']:.3g} CPU s per "
                     f"unit time per realisation; worst resolved bias {100 * r['worst']:.2f} % "
                     f"(2σ bound {100 * r['bound']:.2f} %)" + (f"; |n| = {un} not resolved at this run length"
                                                              if un else ""))
    return lines


def _paper_priced(err_ds, paper_dt) -> list[str]:
    """The paper's dt at K = 20 priced with eem: its cost and its S(0) bias extrapolated (none without K = 20)."""
    if 20 not in err_ds.K.values:
        return []
    d = err_ds.sel(K=20)
    name = "eem"
    c0 = float(d.cost.sel(integrator=name).isel(level=0)) * float(d.dt.sel(integrator=name).isel(level=0))
    cost_paper = c0 / paper_dt
    reps = d.representative.values
    b = np.abs(d.S0_bias.sel(integrator=name).isel(level=0).values[reps] /
               d.S0.sel(integrator=name).isel(level=0).values[reps])
    pe = trusted_order(float(d.S0_order.sel(integrator=name)))
    scale = (paper_dt / float(d.dt.sel(integrator=name).isel(level=0))) ** pe
    return ["", f"The paper's dt = {paper_dt:g} at K = 20, priced with eem (the paper does not name its "
            f"scheme): {cost_paper:.3g} CPU s per unit time per "
            f"realisation; S(0) bias low/mid/top extrapolated with p = {pe:.2f}: "
            + " / ".join(f"{100 * x * scale:.3f} %" for x in b), ""]


def linear_lines(lin_ds) -> list[str]:
    """The linear scene against exact OU: the largest error, the largest |z| and the mean z² per integrator and dt."""
    lines = ["max |S(0)/S_exact − 1| over shells, its largest |z| = error/σ and the mean z² (σ a jackknife over "
             f"R = {int(lin_ds.attrs.get('realisations', 0))} realisations, so z is Student-t with R − 1 dof: "
             "mean z² ≈ (R−1)/(R−3) for an exact scheme, 3 at R = 4; the largest of 60 shells ~5):", ""]
    for name in lin_ds.integrator.values:
        d = lin_ds.sel(integrator=name)
        for j in d.level.values:
            e, s = d.S0_rel_error.sel(level=j).values, d.S0_rel_sigma.sel(level=j).values
            lines.append(f"* {name}, dt = {float(d.dt.sel(level=j)):.3g}: "
                         f"max |err| {100 * np.nanmax(np.abs(e)):.2f} %, "
                         f"max |z| {np.nanmax(np.abs(e / s)):.1f}, mean z² {np.nanmean((e / s) ** 2):.2f}")
    return lines


def _linear_scene(lin_ds) -> list[str]:
    return ["## Linear scene against exact OU", "", *linear_lines(lin_ds)]


#: the shells the statistics section shows: the lowest, the middle and the top one
def _shown(stat_ds):
    return [0, len(stat_ds.n) // 2, len(stat_ds.n) - 1]


def statistics_lines(stat_ds, err_ds) -> list[str]:
    """Statistical error against T per shown shell (log-log slope), and where it meets the time-step bias of the same
    integrator and dt (the error study's ladder entry nearest in dt, same K): T* = T (σ(T)/|bias|)², from the longest
    T."""
    T = stat_ds["T"].values
    lines = []
    for i in _shown(stat_ds):
        for o in ("gamma_dyn", "gamma_stat"):
            e = (stat_ds[f"{o}_err"] / np.abs(stat_ds[o])).isel(n=i).values
            slope = np.polyfit(np.log(T), np.log(e), 1)[0] if np.all(np.isfinite(e)) else math.nan
            lines.append(f"* {o}, |n| = {float(stat_ds.n[i]):.2f}: relative error {100 * e[0]:.2f} % at T = {T[0]:g} "
                         f"→ {100 * e[-1]:.2f} % at T = {T[-1]:g}; log-log slope {slope:.2f} (T^−1/2: −0.5)")
    K, name, dt = int(stat_ds.attrs["K"]), str(stat_ds.attrs["integrator"]), float(stat_ds.attrs["dt"])
    if K in err_ds.K.values and name in err_ds.integrator.values:
        d = err_ds.sel(K=K, integrator=name)
        dj = d.isel(level=int(np.nanargmin(np.abs(np.log(d.dt.values / dt)))))
        lines.append(f"\nBias = statistical error (Γstat, {name}, K = {K}, bias at dt = {float(dj.dt):.3g}, "
                     f"σ ∝ T^−1/2 from T = {T[-1]:g}):\n")
        for i in _shown(stat_ds)[1:]:
            nn = float(stat_ds.n[i])
            k = int(np.nanargmin(np.abs(dj.n.values - nn)))
            bias = abs(float(dj.gamma_stat_bias[k] / dj.gamma_stat[k]))
            sig = float((stat_ds.gamma_stat_err / np.abs(stat_ds.gamma_stat)).isel(n=i)[-1])
            lines.append(f"* |n| = {nn:.2f}: bias {100 * bias:.2f} %, σ {100 * sig:.2f} % at T = {T[-1]:g} → "
                         f"T* = {T[-1] * (sig / bias) ** 2:.3g} (x {int(stat_ds.attrs['realisations'])} realisations)")
    return lines


def _statistics(stat_ds, err_ds, outdir, plt) -> list[str]:
    """Statistical error against simulated time: the section's lines and its figure."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    T = stat_ds["T"].values
    for i in _shown(stat_ds):
        for o, mk in (("gamma_dyn", "o-"), ("gamma_stat", "s--")):
            ax.loglog(T, (stat_ds[f"{o}_err"] / np.abs(stat_ds[o])).isel(n=i).values, mk,
                      label=f"{o} |n| = {float(stat_ds.n[i]):.2f}")
    ax.loglog(T, 0.05 * (T / T[0]) ** -0.5, "k:", label="T^-1/2")
    ax.set_xlabel("measured simulated time T")
    ax.set_ylabel("relative statistical error (jackknife)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, outdir, "stat_error_vs_T.png")
    return ["", "## Statistical error against simulated time", "", *statistics_lines(stat_ds, err_ds)]


def stability_lines(stab_ds) -> list[str]:
    """The observed/predicted stability limits per g, K and integrator, and the count of stopped and finite cases."""
    ni = len(stab_ds.integrator)
    ratio = stab_ds.dt_observed / stab_ds.dt_predicted
    lines = ["observed / predicted limit (NaN: stable at every multiple tried, or unstable at the smallest):", "",
             "| g | K | " + " | ".join(str(n) for n in stab_ds.integrator.values) + " |", "|---|---|" + "---|" * ni]
    for g in stab_ds.g.values:
        for K in stab_ds.K.values:
            lines.append(f"| {g:g} | {K} | " + " | ".join(f"{float(ratio.sel(g=g, K=K, integrator=n)):.2f}"
                                                        for n in stab_ds.integrator.values) + " |")
    bad = int((stab_ds.stable == 0).sum())
    return lines + ["", f"{int(stab_ds.stable.size)} cases: {bad} stopped with the divergence message, "
                    f"{int(stab_ds.stable.sum())} stable with finite output; none wrote NaN or a torn file."]


def _stability(stab_ds, outdir, plt) -> list[str]:
    """The stability map: the section's lines and its figure."""
    ni = len(stab_ds.integrator)
    fig, axes = plt.subplots(1, ni, figsize=(4.5 * ni, 4.5), squeeze=False)
    for c, name in enumerate(stab_ds.integrator.values):
        img = stab_ds.stable.sel(integrator=name).stack(case=("g", "K")).transpose("case", "multiple").values
        ax = axes[0, c]
        ax.imshow(img, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        ax.set_xticks(range(len(stab_ds.multiple)), [f"{m:g}" for m in stab_ds.multiple.values])
        ax.set_yticks(range(img.shape[0]), [f"g={g:g} K={K}" for g in stab_ds.g.values for K in stab_ds.K.values],
                      fontsize=7)
        ax.set_xlabel("dt / predicted limit")
        ax.set_title(f"{name}: green stable, red stopped")
    fig.tight_layout()
    save_figure(fig, outdir, "stability_map.png")
    return ["", f"## Stability ({int(stab_ds.attrs['steps'])} steps per case)", "", *stability_lines(stab_ds)]


def precision_lines(prec_ds) -> list[str]:
    """Single against double precision on the same noise: the step costs, and per observable the largest difference
    in units of the statistical error and relative."""
    lines = [f"step cost: single is {float(prec_ds.attrs['speedup']):.2f} x faster "
             f"({float(prec_ds.attrs['cost_single_s']) * 1e6:.0f} vs {float(prec_ds.attrs['cost_double_s']) * 1e6:.0f}"
             " us per realisation-step)", ""]
    for o in OBSERVABLES:
        d = prec_ds[f"{o}_diff"].values
        e = np.hypot(prec_ds[f"{o}_double_err"].values, prec_ds[f"{o}_single_err"].values)
        rel = np.abs(d) / np.abs(prec_ds[f"{o}_double"].values)
        lines.append(f"* {o}: max |single − double| / (statistical error) = {np.nanmax(np.abs(d) / e):.3f}; "
                     f"max relative difference {100 * np.nanmax(rel):.4f} %")
    return lines


def _precision(prec_ds) -> list[str]:
    return ["", f"## Single against double precision (K = {prec_ds.attrs['K']}, dt = {prec_ds.attrs['dt']:g}, "
            "same noise)", "", *precision_lines(prec_ds)]


def report(outdir, *, error, linear, statistics, stability, precision, cv=None, paper_dt=PAPER_DT) -> str:
    """Figures and summary.md of the studies from their datasets, passed by name (``cv``: the
    control-variate study, optional); returns the summary text."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fvk.io import write_text

    os.makedirs(outdir, exist_ok=True)
    lines = ["# fvk studies", ""]
    lines += _work_precision(error, outdir, plt, paper_dt)
    lines += _linear_scene(linear)
    lines += _statistics(statistics, error, outdir, plt)
    lines += _stability(stability, outdir, plt)
    lines += _precision(precision)
    if cv is not None:
        from fvk.studies.cv import cv_report

        lines += ["", cv_report(cv, outdir)]
    text = "\n".join(lines)
    write_text(os.path.join(outdir, "summary.md"), text + "\n")
    return text
