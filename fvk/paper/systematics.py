"""Systematics that cover the analysis' own choices (issue 35 item 5): Γ^stat/Γ^dyn's window mean over n <= n_max/4
and C of the paper's form, re-made from a published shells file under each choice the headline makes, one at a
time, and the largest move of each choice as its own systematic.

    fvk paper systematics [--shells results/paper/S.nc] [--fits results/paper/gamma.nc]        (seconds)

The headline (``fvk fit``): weights 1/err² over the shells, Γ^dyn fitted from t = 0 over the lags before S̄(t)/S̄(0)
falls below e⁻².  The choices varied:

* **weights**: the ratio's window mean unweighted; C with equal *relative* weights (err ∝ Γ, every shell counting
  alike in log Γ) and unweighted (equal absolute weights, the top shells dominate);
* **fit start**: Γ^dyn fitted from t = 10⁻⁴ and from 10⁻³ on (the paper saved a state every 10⁻³; fvk.paper.localrate);
* **window floor**: e⁻¹ and e⁻³ instead of e⁻².

Errors: jackknife over the N seeds (N − 1 dof) of plain leave-one-out means of the published S_xfit (it keeps no
S_xfit_loo), so the headline column differs from ``fvk paper table``'s in the last digit where the cross-fitted
replicas give other weights.  The fit start's move is itself a measurement with an error: it is quoted with the
jackknife error of the difference (the same seeds), and counted as a systematic only where it exceeds 2σ of it.
"""

from __future__ import annotations

import math

import numpy as np

from fvk.paper import FITS, PaperError
from fvk.paper.localrate import fit_from, loo_means, window_mean

FLOORS = (math.exp(-1.0), math.exp(-3.0))
STARTS = (1e-4, 1e-3)
#: every single change of the headline: (its column, the choice it moves, the keyword arguments of the refit)
CHOICES = (("unweighted", "weights", {"weighted": False, "cweights": "equal"}),
           ("relative weights", "weights", {"cweights": "relative"}),
           *((f"from {s:g}", "start", {"start": s}) for s in STARTS),
           *((f"floor e^{round(math.log(f)):d}", "floor", {"floor": f}) for f in FLOORS))
GROUPS = ("weights", "start", "floor")


def paper_C(n, gamma, reps, n_max, A, weights="1/err²"):
    """C of the paper's form at A over n <= n_max/4 with the weights named, and its replicas' Cs."""
    from fvk.sweep.analysis import fit_paper_form, jackknife_error

    err = {"1/err²": jackknife_error(reps), "relative": gamma, "equal": np.ones_like(gamma)}[weights]
    N = len(reps) if weights == "1/err²" else None            # the headline's weights as fvk fit makes them
    f = fit_paper_form(n, gamma, err, n_max, A=A, n_upper=n_max / 4, reps=reps, n_ref=0, err_seeds=N)
    reps_C = np.array([fit_paper_form(n, r, err, n_max, A=A, n_upper=n_max / 4, n_ref=0, err_seeds=N).C
                       for r in reps])
    return f.C, reps_C


def variants(t, n, S, n_max, A) -> dict:
    """{choice: (ratio mean, its replicas, C, its replicas)} for the headline and every single change of it
    (:data:`CHOICES`)."""
    gstat = n**2 / (2 * S.mean(axis=0)[:, 0])
    gstat_reps = n[None] ** 2 / (2 * loo_means(S)[:, :, 0])
    use = n <= n_max / 4 * (1 + 1e-12)

    def one(start=0.0, floor=math.exp(-2.0), weighted=True, cweights="1/err²"):
        g, reps = fit_from(t, S, start, floor)
        with np.errstate(invalid="ignore", divide="ignore"):
            m, m_reps = window_mean(gstat / g, gstat_reps / reps, use, n, weighted)
        return (m, m_reps, *paper_C(n, g, reps, n_max, A, cweights))

    return {"headline": one(), **{label: one(**kw) for label, _, kw in CHOICES}}


def moves(v) -> dict:
    """The largest move from the headline of the ratio's mean and of C per choice (weights, start, floor), the
    start's counted only where it exceeds twice the jackknife error of the difference."""
    from fvk.sweep.analysis import jackknife_error

    h = v["headline"]
    out = {}
    for group in GROUPS:
        for i, q in ((0, "ratio"), (2, "C")):
            d = [(v[k][i] - h[i], float(jackknife_error((v[k][i + 1] - h[i + 1])[:, None])[0]))
                 for k, of, _ in CHOICES if of == group and np.isfinite(v[k][i])]
            if group == "start":
                d = [(x, e) for x, e in d if abs(x) > 2 * e]
            out[(group, q)] = max((abs(x) for x, _ in d), default=0.0)
    return out


def tables(shells, fits) -> str:
    """Both tables (the ratio's window mean, C): every g's choices fitted once."""
    from fvk.sweep.analysis import jackknife_error

    t, n = shells.t.values, shells.n.values
    n_max = float(fits.attrs["n_max"])
    N = shells.sizes["seed"]
    cols = ["headline", *(label for label, _, _ in CHOICES)]
    per_g = []
    for g in shells.g.values:
        S = shells["S_xfit"].sel(g=g).transpose("seed", "n", "t").values.astype(float)
        v = variants(t, n, S, n_max, float(fits["A_paper"].sel(g=g)))
        per_g.append((g, v, moves(v)))
    lines = []
    for q, name, label, quoted in ((0, "ratio", "Γ^stat/Γ^dyn, window mean n ≤ n_max/4", "qlin_ratio_syst"),
                                   (2, "C", "C of the paper's form", "C_syst")):
        lines += [f"\n{label} ({N} seeds; ± jackknife, {N - 1} dof; 'relative weights' applies to C alone):\n",
                  "| g | " + " | ".join(cols) + " | syst: weights / start / floor | quadrature | fvk fit's window syst |",
                  "| --- " * (len(cols) + 4) + "|"]
        for g, v, mv in per_g:
            sy = [mv[(c, name)] for c in GROUPS]
            err = float(jackknife_error(v["headline"][q + 1][:, None])[0])
            cells = [f"{v['headline'][q]:.4f} ± {err:.4f}"] + [f"{v[c][q]:.4f}" for c in cols[1:]]
            if q == 0:
                cells[cols.index("relative weights")] = "—"
            lines.append(f"| {float(g):g} | " + " | ".join(cells) + f" | {sy[0]:.4f} / {sy[1]:.4f} / {sy[2]:.4f} | "
                         f"{math.sqrt(sum(x * x for x in sy)):.4f} | {float(fits[quoted].sel(g=g)):.4f} |")
    return "\n".join(lines).lstrip("\n") + "\n"


def run(a) -> int:
    from fvk.io import open_input

    with open_input(a.shells, "--shells") as s, open_input(a.fits, "--fits", FITS) as f:
        if int(s.attrs["K"]) != int(f.attrs["K"]) or "S_xfit" not in s:
            raise PaperError(f"--shells {a.shells} (K = {s.attrs['K']}) is not a published shells file of --fits "
                             f"{a.fits} (K = {f.attrs['K']})")
        print(tables(s.load(), f.load()))
    return 0
