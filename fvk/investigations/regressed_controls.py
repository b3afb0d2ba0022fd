"""Are the internal controls' coefficients at their best for Γ^dyn?  A cross-fitted regression on the K = 20 runs
(docs: investigations/regressed_controls).

S_xfit's lag estimate (fvk.sweep.analysis.internal_xfit) weights its two controls — the lag control X(t) − e^{−Γ_s t}
X₀ and the Poisson term S_poisson − P₀ — with coefficients from an OU model (β(t), e^{−Γt}).  If those were not the
best for the fitted rate, regressing Γ^dyn on the two controls' contributions would cut its variance further.  Per
mode and seed: d_lag = Γ(S_xfit) − Γ(S_xfit without the lag control), d_P = Γ(S_xfit) − Γ(S_xfit without the Poisson
term) (Γ = analysis.fit_decay); per shell and seed s, Γ(S_xfit) − c·d with c the least-squares coefficients of
Γ(S_xfit) on (d_lag, d_P) over the *other* seeds' modes (each mode centred on its mean over those seeds), so c does
not use seed s.  Prints var(Γ xfit) / var(Γ regressed) per shell with a 95 % interval (analysis.variance_ratio), and
the coefficients' mean (c = 0: the OU coefficients are already the best multiples).  And, as another candidate, the
same regression on the Poisson control D/S itself (mean zero exactly, the run's deviation of its mean |ξ|² from S):
the last column.  Data: the committed kept runs of config/paper_long.yaml (results/paper/runs).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from fvk.estimators import expand_run
from fvk.investigations import kept_run_files
from fvk.sweep import analysis


def cross_fitted(y, d):
    """y − d·c per seed, c the least-squares coefficients of y on d fitted on the other seeds (each mode centred on
    its mean over them); y: (seed, mode), d: (seed, mode, p).  Returns (adjusted y, c per seed)."""
    N = len(y)
    out, cs = np.empty_like(y), []
    for s in range(N):
        o = np.delete(np.arange(N), s)
        A, b = d[o], y[o]
        c, *_ = np.linalg.lstsq((A - A.mean(0)).reshape(-1, d.shape[-1]), (b - b.mean(0)).ravel(), rcond=None)
        out[s] = y[s] - d[s] @ c
        cs.append(c)
    return out, np.array(cs)


def measure(paths):
    """Rows per shell of the paper's window: (|n|, k modes, variance ratio on the two controls, mean coefficients,
    variance ratio on D/S); and the number of seeds."""
    runs = [expand_run(xr.open_dataset(p)) for p in paths]
    r0 = runs[0]
    nx, ny = np.meshgrid(r0.nx.values, r0.ny.values, indexing="ij")
    one = ((ny > 0) | ((ny == 0) & (nx > 0))) & np.isfinite(r0.S_plain_mode.values[..., 0])
    rad, t = np.sqrt(nx[one] ** 2 + ny[one] ** 2), r0.t.values
    P, C, Pois, D = (np.array([r[v].values[one] for r in runs])
                     for v in ("S_plain_mode", "S_cross_mode", "S_poisson_mode", "S_poisson_control_mode"))
    rate = r0.shadow_rate.values[one]
    S0 = analysis.poisson_xfit(Pois, D, rad ** 2 / (2 * rate))

    def est(cross, pois, s0):
        return analysis.fit_decay(t, analysis.internal_xfit(P, cross, pois, t, rate, rad ** 2, S0=s0))

    G = est(C, Pois, S0)
    d = np.stack([G - est(0 * C, Pois, S0), G - est(C, P[..., 0], P[..., 0])], -1)   # (seed, mode, 2)
    Dn = (D / S0.mean(0))[..., None]                                                   # (seed, mode, 1)
    shells = np.unique(np.round(rad, 9))
    rows = []
    for n in shells[shells <= analysis.PAPER_WINDOW * float(r0.attrs["n_max"]) + 1e-9]:
        m = np.abs(rad - n) < 1e-6
        reg, cs = cross_fitted(G[:, m], d[:, m])
        regD, _ = cross_fitted(G[:, m], Dn[:, m])
        rows.append((n, int(m.sum()), analysis.variance_ratio(G[:, m], reg), cs.mean(axis=0),
                     analysis.variance_ratio(G[:, m], regD)))
    return rows, len(runs)


def run(a) -> int:
    for g in a.g:
        paths = kept_run_files(a.runs, g)
        rows, N = measure(paths)
        print(f"\ng = {g} ({N} seeds of {a.runs}): var(Γdyn xfit) / var(Γdyn regressed), 95 % interval "
              f"(jackknife over seeds, t with {N - 1} dof); mean coefficients c_lag, c_P")
        print("| n | k | ratio [95 %] | c_lag | c_P | on D/S: ratio [95 %] |\n| --- | --- | --- | --- | --- | --- |")
        for n, k, (r, lo, hi), c, (rD, loD, hiD) in rows:
            print(f"| {n:.3f} | {k} | {r:.2f} [{lo:.2f}, {hi:.2f}] | {c[0]:+.2f} | {c[1]:+.2f} | "
                  f"{rD:.2f} [{loD:.2f}, {hiD:.2f}] |")
        for i, what in ((2, "on the two controls"), (4, "on D/S")):
            iv = [r[i] for r in rows]
            print(f"{what}: median {np.median([x[0] for x in iv]):.2f}, {sum(x[1] > 1 for x in iv)} of {len(rows)} "
                  f"shells with the whole interval above 1, {sum(x[2] < 1 for x in iv)} below")
    return 0
