"""Study: variance reduction of the SCE control variate, and statistical error per CPU-second.

One ensemble per case (K, g) with ``control_variate="sce"`` and ``init="sce"`` runs its measured
time in B consecutive blocks; after each block the correlator's cumulative sums are read, so the
block means of S^ξ(t) (plain), S^ζ(t) (shadow) are differences of cumulative sums.  The R × B
block means are the samples (independent when a block is long against the slowest correlation
time, 1/(2Γ_1) ≈ 0.2 at K = 10–20; the attribute ``block_over_tau`` says how long they are).

Per shell:

* ``f_beta1`` = Var(S^ξ(0)) / Var(S^ξ(0) − S^ζ(0)): the variance reduction of S(0) (and Γ^stat,
  whose relative error is that of S(0)) with β = 1, the estimator the run files carry;
* ``f_opt`` = 1/(1 − ρ²) with ρ the correlation of S^ξ(0) and S^ζ(0): the optimal-β reduction;
* ``gamma_dyn_f`` = the same ratio for Γ^dyn fitted block by block from S and from S_plain;
* ``v_plain``, ``v_cv`` = block variance × block length: the variance of a mean over simulated
  time T is v/T (for blocks ≫ the correlation time), so the statistical error per CPU-second is
  sqrt(v · cost) with ``cost`` the CPU seconds per unit simulated time (measured with and without
  the shadow, interleaved in this process).
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from fvk.sweep.analysis import fit_decay
from fvk.run.config import RunConfig
from fvk.run.engine import Ensemble, predicted_dt_max
from fvk.studies.common import interleaved

__all__ = ["cv_case", "cv_study"]


def _cumulative(ens):
    """Cumulative (lags (L, p), sums (L, p, R, 2·w), counts (L, p)) of the ensemble's correlator (w: its columns,
    whole compact layouts: Ensemble.independent picks the modes)."""
    return ens.estimator.totals()


def _cost(cfg, steps=128, repeats=5):
    """Median CPU seconds per realisation-step with and without the shadow, interleaved."""
    ens = {cv: Ensemble(dataclasses.replace(cfg, control_variate=cv, t_total=cfg.dt * steps * (repeats + 2),
                                            t_burn=0.0), range(cfg.realisations)) for cv in ("none", "sce")}
    for e in ens.values():
        e.advance(steps // 4)
    return interleaved(ens, steps, repeats)


def cv_case(K, g, dt, t_burn, block, blocks, R, seed=0, integrator="eem", progress=True):
    """Block statistics of one case; dict of per-shell arrays and scalars (see the module doc)."""
    cfg = RunConfig(K=K, g=g, dt=dt, t_total=t_burn + block * blocks, t_burn=t_burn, realisations=R, seed=seed,
                    integrator=integrator, control_variate="sce", init="sce").validate()
    ens = Ensemble(cfg, range(R))
    lat, m = ens.lat, ens.m
    W, n = lat.shell_matrix(ens.sel)
    per_block = int(round(block / dt))
    t0 = time.monotonic()
    ens.advance(cfg.burn_steps)
    lag, prev, cprev = _cumulative(ens)
    diffs = []
    for b in range(blocks):
        ens.advance(per_block)
        ens.check()
        lag, cur, ccur = _cumulative(ens)
        diffs.append((cur - prev, ccur - cprev))
        prev, cprev = cur, ccur
        if progress:
            print(f"  cv K={K} g={g:g}: block {b + 1}/{blocks} ({time.monotonic() - t0:.0f} s)", file=sys.stderr,
                  flush=True)
    use = (lag >= 0) & np.all([c > 0 for _, c in diffs], axis=0)      # lags seen in every block
    plain, shadow = [], []
    for d, c in diffs:
        lags, sums, counts = ens.estimator.arrange(lag, d, c, use)
        Sb = ens.independent(sums) / counts[None, :, None]          # (R, Q, 2m)
        plain.append(np.einsum("sm,rqm->rqs", W, Sb[..., :m]))
        shadow.append(np.einsum("sm,rqm->rqs", W, Sb[..., m:2 * m]))     # (the cross sums follow)
    # samples: (R*B, Q, n_sh)
    P = np.concatenate(plain, axis=0)
    Z = np.concatenate(shadow, axis=0)
    t = lags * dt
    rate = ens.shadow_rate
    exact = ens.shadow_exact(t)[:, ens.sel] @ W.T                      # (Q, n_sh)
    C = P - (Z - exact[None])
    var_p = P[:, 0].var(axis=0, ddof=1)
    var_c = C[:, 0].var(axis=0, ddof=1)
    rho = np.array([np.corrcoef(P[:, 0, s], Z[:, 0, s])[0, 1] for s in range(P.shape[2])])
    gd_p = fit_decay(t, np.moveaxis(P, 1, 2))                         # (N, n_sh)
    gd_c = fit_decay(t, np.moveaxis(C, 1, 2))
    with np.errstate(invalid="ignore"):
        gvar_p = np.nanvar(gd_p, axis=0, ddof=1)
        gvar_c = np.nanvar(gd_c, axis=0, ddof=1)
    cost = _cost(cfg)
    return {"n": n, "S0": P[:, 0].mean(axis=0), "S0_cv": C[:, 0].mean(axis=0), "exact_S0": exact[0],
            "f_beta1": var_p / var_c, "f_opt": 1.0 / (1.0 - rho**2), "rho": rho,
            "v_plain": var_p * block, "v_cv": var_c * block,
            "gamma_dyn_plain": np.nanmean(gd_p, axis=0), "gamma_dyn_cv": np.nanmean(gd_c, axis=0),
            "gamma_dyn_f": gvar_p / gvar_c,
            "gamma_dyn_sd_plain": np.sqrt(gvar_p), "gamma_dyn_sd_cv": np.sqrt(gvar_c),
            "cost_plain": cost["none"] / dt, "cost_cv": cost["sce"] / dt,
            "samples": P.shape[0], "block_over_tau": block * 2 * float(rate[1, 0]),
            "wall_s": time.monotonic() - t0}


def cv_study(spec, progress=True):
    """Dataset over (K, g, shell) from ``spec["cv"]`` of config/studies.yaml."""
    import xarray as xr

    case = spec["cv"]
    rows = {}
    for c in case["cases"]:
        K = int(c["K"])
        for g in c["g"]:
            g = float(g)
            dt = float(c.get("dt") or c["dt_fraction"] * predicted_dt_max(RunConfig(K=K, g=g)))
            rows[(K, g)] = cv_case(K, g, dt, float(c["t_burn"]), float(c["block"]), int(c["blocks"]),
                                   int(c["realisations"]), seed=int(spec.get("seed", 0)), progress=progress)
            rows[(K, g)]["dt"] = dt
            rows[(K, g)]["block"] = float(c["block"])
    Ks = sorted({k for k, _ in rows})
    gs = sorted({g for _, g in rows})
    n_sh_max = max(len(r["n"]) for r in rows.values())
    per_shell = ("n", "S0", "S0_cv", "exact_S0", "f_beta1", "f_opt", "rho", "v_plain", "v_cv", "gamma_dyn_plain",
                 "gamma_dyn_cv", "gamma_dyn_f", "gamma_dyn_sd_plain", "gamma_dyn_sd_cv")
    scalars = ("cost_plain", "cost_cv", "samples", "block_over_tau", "dt", "block", "wall_s")
    data = {k: np.full((len(Ks), len(gs), n_sh_max), np.nan) for k in per_shell}
    sc = {k: np.full((len(Ks), len(gs)), np.nan) for k in scalars}
    for (K, g), r in rows.items():
        a, b = Ks.index(K), gs.index(g)
        S = len(r["n"])
        for k in per_shell:
            data[k][a, b, :S] = r[k]
        for k in scalars:
            sc[k][a, b] = r[k]
    long = {
        "n": ("shell radius |n|", "1"), "S0": ("plain S(0), mean of the blocks", "1"),
        "S0_cv": ("control-variate S(0) (beta = 1), mean of the blocks", "1"),
        "exact_S0": ("exact S(0) of the shadow, |n|^2/(2 Gamma_SCE)", "1"),
        "f_beta1": ("variance reduction of S(0) with beta = 1: Var(plain)/Var(cv)", "1"),
        "f_opt": ("variance reduction of S(0) with the optimal beta: 1/(1 - rho^2)", "1"),
        "rho": ("correlation of the block means of S^xi(0) and S^zeta(0)", "1"),
        "v_plain": ("block variance x block length of plain S(0): Var of a T-long mean = v/T", "1"),
        "v_cv": ("block variance x block length of control-variate S(0)", "1"),
        "gamma_dyn_plain": ("Gamma_dyn fitted per block from S_plain, mean", "1"),
        "gamma_dyn_cv": ("Gamma_dyn fitted per block from S (control variate), mean", "1"),
        "gamma_dyn_f": ("variance reduction of the per-block Gamma_dyn fits", "1"),
        "gamma_dyn_sd_plain": ("block-to-block standard deviation of Gamma_dyn from S_plain", "1"),
        "gamma_dyn_sd_cv": ("block-to-block standard deviation of Gamma_dyn from S", "1"),
    }
    ds = xr.Dataset(coords={"K": Ks, "g": gs, "shell": np.arange(n_sh_max)})
    for k in per_shell:
        ds[k] = (("K", "g", "shell"), data[k], {"long_name": long[k][0], "units": long[k][1]})
    units = {"cost_plain": "s", "cost_cv": "s", "samples": "1", "block_over_tau": "1", "dt": "1", "block": "1",
             "wall_s": "s"}
    names = {"cost_plain": "CPU seconds per unit simulated time per realisation, plain",
             "cost_cv": "CPU seconds per unit simulated time per realisation, with the shadow",
             "samples": "block means (realisations x blocks)",
             "block_over_tau": "block length x 2 Gamma_SCE(n=1): block over the slowest |xi|^2 correlation time",
             "dt": "time step", "block": "block length (simulated time)", "wall_s": "wall time of the case"}
    for k in scalars:
        ds[k] = (("K", "g"), sc[k], {"long_name": names[k], "units": units[k]})
    ds.attrs.update({"method": "block means of one control-variate ensemble per case; see fvk/studies/cv.py",
                     "integrator": str(case["cases"][0].get("integrator", "eem"))})
    return ds


def burnin_case(K, g, dt, t_total, block, R, init, seed=0, integrator="eem", progress=True):
    """Relaxation of S_n(0) from the start: block means of |ξ_n|² (realisation mean and its standard
    error) per shell, for blocks of ``block`` from t = 0 to ``t_total``.  Returns (t_mid, mean, err, n)."""
    cfg = RunConfig(K=K, g=g, dt=dt, t_total=t_total, t_burn=0.0, realisations=R, seed=seed, integrator=integrator,
                    observables="static", init=init, control_variate="none").validate()
    ens = Ensemble(cfg, range(R))
    W, n = ens.lat.shell_matrix(ens.sel)
    per_block = int(round(block / dt))
    blocks = int(cfg.n_steps // per_block)
    prev = ens.estimator.acc.copy()
    nprev = ens.estimator.n
    means, errs = [], []
    t0 = time.monotonic()
    for b in range(blocks):
        ens.advance(per_block)
        ens.check()
        cur = ens.estimator.acc.copy()
        S_r = ens.independent((cur - prev).reshape(R, -1, 2).sum(-1)) / (ens.estimator.n - nprev)       # (R, m)
        sh = S_r @ W.T                                                                 # (R, n_sh)
        means.append(sh.mean(axis=0))
        errs.append(sh.std(axis=0, ddof=1) / np.sqrt(R))
        prev, nprev = cur, ens.estimator.n
        if progress and (b + 1) % 10 == 0:
            print(f"  burn-in K={K} g={g:g} init={init}: block {b + 1}/{blocks} ({time.monotonic() - t0:.0f} s)",
                  file=sys.stderr, flush=True)
    t_mid = (np.arange(blocks) + 0.5) * per_block * dt
    return t_mid, np.array(means), np.array(errs), n


def burnin_study(spec, progress=True):
    """Dataset over (init, t, shell): relaxation of S(0) from a flat and from an SCE-stationary start."""
    import xarray as xr

    c = spec["burnin"]
    K, g = int(c["K"]), float(c["g"])
    dt = float(c.get("dt") or c["dt_fraction"] * predicted_dt_max(RunConfig(K=K, g=g)))
    res = {init: burnin_case(K, g, dt, float(c["t_total"]), float(c["block"]), int(c["realisations"]), init,
                             seed=int(spec.get("seed", 0)), progress=progress) for init in c["inits"]}
    t, _, _, n = next(iter(res.values()))
    ds = xr.Dataset(coords={"init": list(res), "t": t, "n": n})
    ds["S0"] = (("init", "t", "n"), np.array([r[1] for r in res.values()]),
                {"long_name": "block mean of S_n(0) at time t after the start (realisation mean)", "units": "1"})
    ds["S0_err"] = (("init", "t", "n"), np.array([r[2] for r in res.values()]),
                    {"long_name": "standard error over realisations", "units": "1"})
    ds.attrs.update({"K": K, "g": g, "dt": dt, "block": float(c["block"]), "realisations": int(c["realisations"])})
    return ds


def cv_report(ds, outdir):
    """Figure control_variate.png and the markdown table of the control-variate study; returns the text."""
    import os

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fvk.sweep.plots import save_figure

    os.makedirs(outdir, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    lines = ["## Control variate (SCE shadow): variance reduction and error per CPU-second", "",
             "| K | g | block / slowest τ | f(S0), β = 1: low / median | f, optimal β: low / median | "
             "f(Γdyn) low / median | CPU time for equal error, plain / cv (median shell) |",
             "|---|---|---|---|---|---|---|"]
    for K in ds.K.values:
        for g in ds.g.values:
            d = ds.sel(K=K, g=g)
            ok = np.isfinite(d.n.values)
            if not ok.any():
                continue
            n = d.n.values[ok]
            f1, fo, fg = d.f_beta1.values[ok], d.f_opt.values[ok], d.gamma_dyn_f.values[ok]
            work = (d.v_plain.values[ok] * float(d.cost_plain)) / (d.v_cv.values[ok] * float(d.cost_cv))
            lab = f"K = {int(K)}, g = {float(g):g}"
            axes[0].loglog(n, f1, "o-", ms=3, label=lab)
            axes[1].loglog(n, work, "o-", ms=3, label=lab)
            lines.append(f"| {int(K)} | {float(g):g} | {float(d.block_over_tau):.2f} | {f1[0]:.1f} / {np.median(f1):.1f} | "
                         f"{fo[0]:.1f} / {np.median(fo):.1f} | {fg[0]:.1f} / {np.nanmedian(fg):.1f} | "
                         f"{np.median(work):.1f} |")
    axes[0].set_ylabel(r"Var(plain) / Var(control variate) of $S_n(0)$")
    axes[1].set_ylabel("CPU time for equal statistical error: plain / cv")
    for ax in axes:
        ax.axhline(1, color="k", lw=0.8)
        ax.set_xlabel(r"$|\mathbf{n}|$")
        ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, outdir, "control_variate.png")
    return "\n".join(lines)
