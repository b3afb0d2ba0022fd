"""The continuum limit of the K ladder (docs/results/k-ladder.md): at fixed shells |n|, Γ^stat/Γ^dyn extrapolated
in K → ∞, and κ = Γ^dyn/Γ^SCE and C the same, with a verdict per g.

    fvk paper continuum [--fits F.nc ...]          (seconds; default: the square ladder's published fits)

Each lattice's value y_K carries the seeds' jackknife error and the fit-window systematic in quadrature, made a 68 %
half-width with Student's t for its own N_K − 1 degrees of freedom (e_K = t_68(N_K − 1) · sqrt(stat² + syst²)): a
lattice of 3 seeds counts 1.32 × its jackknife error, one of 10 seeds 1.06 ×.  A lattice of fewer than 10 seeds has
its per-shell jackknife error raised to at least its value pooled across shells (:func:`pooled_error`): one shell's
error from 3 seeds is itself uncertain by ~50 %, a median over tens of shells is not; its κ and C errors likewise,
through its shells' Γ^dyn errors (:func:`pooled_scalar_error`).  The forms, each a weighted least-squares
line y = y_∞ + a·x(K) with weights 1/e_K²: ``1/K`` (a cutoff effect ∝ n/n_max), ``1/lnK`` (a logarithmic one, as the
SCE's ln(n/n_max)), and ``const`` (no K dependence, the null).  y_∞'s error is the fit's, from the e_K (not scaled by
χ²); χ² and its p-value say whether the form describes the ladder.  Verdict for Γ^stat/Γ^dyn at a shell: "→ 1" where
|y_∞ − 1| ≤ 2σ, else "< 1" or "> 1"; for κ and C the limit with its error.
"""

from __future__ import annotations

import math

import numpy as np

from fvk.paper import PaperError
from fvk.paper.ladder import combine, seed_count, seeds
from fvk.sweep.analysis import FEW_SEEDS

#: the fixed shells of the extrapolation (issue 35 item 3)
SHELLS = (1.0, math.sqrt(2), 2.0, math.sqrt(5), 3.0, 4.0, 5.0)
#: x(K) of each form
FORMS = {"1/K": lambda K: 1.0 / K, "1/lnK": lambda K: 1.0 / np.log(K), "const": lambda K: np.zeros_like(K)}


def line_fit(x, y, e):
    """Weighted least squares y = c + a x, weights 1/e²: (c, its error, a, χ², dof); a constant where x is all zero
    (the ``const`` form).  Errors from the e alone."""
    x, y, e = (np.asarray(v, float) for v in (x, y, e))
    w = 1.0 / e ** 2
    if not np.any(x):
        c = float(np.sum(w * y) / w.sum())
        return c, float(1 / math.sqrt(w.sum())), 0.0, float(np.sum(w * (y - c) ** 2)), len(y) - 1
    A = np.stack([np.ones_like(x), x], axis=1)
    cov = np.linalg.inv(A.T @ (w[:, None] * A))
    c, a = cov @ (A.T @ (w * y))
    return float(c), float(math.sqrt(cov[0, 0])), float(a), float(np.sum(w * (y - c - a * x) ** 2)), len(y) - 2


def student_error(stat, syst, seeds):
    """The 68 % half-width of a jackknife error over ``seeds`` seeds with its window systematic: Student's t."""
    from fvk.sweep.analysis import t_quantile

    return t_quantile(int(seeds)) * math.hypot(stat, syst if np.isfinite(syst) else 0.0)


def _reference(fits, g):
    """The lattice few-seed errors are regularised against: the most seeds for g, the largest K among them."""
    return max(fits, key=lambda k: (seed_count(fits[k], g), k))


def _median_ratio(d_o, e_o, d_r, e_r):
    """The median over the shells both lattices' fits ``d_o``, ``d_r`` have of the ratio of their per-shell values
    ``e_o`` / ``e_r`` (errors; positive ones only), or None where no shell has both."""
    io, ir = np.nonzero(np.isclose(d_o.n.values[:, None], d_r.n.values[None, :]))
    a, b = e_o[io], e_r[ir]
    ok = (a > 0) & (b > 0)
    return float(np.median(a[ok] / b[ok])) if ok.any() else None


def pooled_error(fits, g, var, K, n):
    """A few-seed lattice's error at shell n regularised across shells: the reference lattice's (the most seeds, the
    largest K among them) error at n times the median over the shells both have of the two lattices' error ratio —
    a median over tens of shells, where one shell's error from 3 seeds is itself uncertain by ~50 %."""
    d_o, d_r = fits[K].sel(g=g), fits[_reference(fits, g)].sel(g=g)
    e_r = d_r[f"{var}_err"].values
    ratio = _median_ratio(d_o, d_o[f"{var}_err"].values, d_r, e_r)
    i = np.flatnonzero(np.isclose(d_r.n.values, n))
    return 0.0 if ratio is None or not len(i) else float(e_r[i[0]] * ratio)


def pooled_scalar_error(fits, g, var, K, via="gamma_dyn"):
    """A few-seed lattice's error of a per-g scalar (κ, C: fits of Γ^dyn over the shells) regularised as its shells'
    are: the reference lattice's error of it times the median over the shells both have of the two lattices'
    relative error of ``via`` — 2 or 3 seeds' jackknife of a scalar is itself uncertain by 50-70 %, and with the
    cross-fitted estimate at 2 seeds degenerate (each seed's controls come from the other alone)."""
    ref_K = _reference(fits, g)
    if ref_K == K or f"{via}_err" not in fits[K] or f"{via}_err" not in fits[ref_K]:
        return 0.0
    d_o, d_r = fits[K].sel(g=g), fits[ref_K].sel(g=g)

    def rel(d):                                # relative errors, NaN where not finite (a rate of 0)
        r = d[f"{via}_err"].values / np.abs(d[via].values)
        return np.where(np.isfinite(r), r, np.nan)

    ratio = _median_ratio(d_o, rel(d_o), d_r, rel(d_r))
    return 0.0 if ratio is None else float(d_r[f"{var}_err"]) * ratio


#: lattices with fewer seeds have their errors regularised across shells (:func:`pooled_error`,
#: :func:`pooled_scalar_error`)
POOL_BELOW = FEW_SEEDS


def ladder_values(fits, g, var, n=None):
    """[(K, value, its error)] of ``var`` (per shell at |n| = n, or a per-g scalar) over the lattices: the seeds'
    error, for a lattice of fewer than POOL_BELOW seeds at least its across-shell pooled value (per shell, or for a
    scalar through the shells' Γ^dyn errors), with the window systematic in quadrature, times Student's t for the
    lattice's seeds."""
    out = []
    for K, f in sorted(fits.items()):
        if g not in f.g.values:
            continue
        d = f.sel(g=g)
        if n is not None:
            i = np.flatnonzero(np.isclose(d.n.values, n))
            if not len(i):
                continue
            d = d.isel(n=int(i[0]))
        v, stat = float(d[var]), float(d[f"{var}_err"])
        if seed_count(f, g) < POOL_BELOW:
            stat = max(stat, pooled_error(fits, g, var, K, n) if n is not None else pooled_scalar_error(fits, g, var, K))
        syst = float(d[f"{var}_syst"]) if f"{var}_syst" in d else 0.0
        out.append((K, v, student_error(stat, syst, seed_count(f, g))))
    return out


def extrapolate(values):
    """{form: (y_∞, err, χ², dof, p)} of [(K, y, e)] (at least 3 lattices for the two-parameter forms)."""
    from scipy import stats

    K = np.array([k for k, _, _ in values], float)
    y = np.array([v for _, v, _ in values])
    e = np.array([x for _, _, x in values])
    out = {}
    for name, x in FORMS.items():
        c, ce, _, chi2, dof = line_fit(x(K), y, e)
        out[name] = (c, ce, chi2, dof, float(stats.chi2.sf(chi2, dof)) if dof > 0 else math.nan)
    return out


def verdict(c, ce, target=1.0):
    z = (c - target) / ce
    return "→ 1" if abs(z) <= 2 else ("< 1" if z < 0 else "> 1")


def _cell(res, form, with_verdict):
    c, ce, chi2, dof, p = res[form]
    return f"{c:.4f} ± {ce:.4f} ({chi2:.1f}/{dof}, p {p:.2f})" + (f" {verdict(c, ce)}" if with_verdict else "")


def table(fits) -> str:
    """Per g and fixed shell the ratio per lattice and its limit in each form; then κ and C the same way.  ``fits``:
    {K: fits} (:func:`load`: two sweeps of one lattice combined per g, fvk.paper.ladder.combine)."""
    Ks = sorted(fits)
    gs = sorted({float(g) for f in fits.values() for g in f.g.values})
    rows = ["| g | quantity | " + " | ".join(f"K = {K} ({seeds(fits[K])} seeds)" for K in Ks)
            + " | K → ∞, 1/K (χ²/dof, p) | K → ∞, 1/lnK | constant |",
            "| --- | --- | " + " | ".join("---" for _ in Ks) + " | --- | --- | --- |"]
    for g in gs:
        for label, var, n, ver in ([(f"Γ^stat/Γ^dyn, \\|n\\| = {n:.3g}", "ratio_stat_dyn", n, True) for n in SHELLS]
                                   + [("κ = Γ^dyn/Γ^SCE", "sce_scale", None, False), ("C", "C", None, False)]):
            vals = ladder_values(fits, g, var, n)
            if len(vals) < 3:
                continue
            have = {K: (v, e) for K, v, e in vals}
            cells = [f"{have[K][0]:.4f} ± {have[K][1]:.4f}" if K in have else "—" for K in Ks]
            res = extrapolate(vals)
            rows.append(f"| {g:g} | {label} | " + " | ".join(cells) + " | "
                        + " | ".join(_cell(res, form, ver) for form in FORMS) + " |")
        rows.append(f"| {g:g} | the fixed shells together (weighted mean of the limits) | " + " | ".join("" for _ in Ks)
                    + " | " + " | ".join(_combined(fits, g, form) for form in FORMS) + " |")
    return "\n".join(rows)


def _combined(fits, g, form):
    """The fixed shells' limits of Γ^stat/Γ^dyn in ``form`` as one weighted mean (shells taken independent), with
    its verdict."""
    lim = [extrapolate(v)[form][:2] for v in (ladder_values(fits, g, "ratio_stat_dyn", n) for n in SHELLS)
           if len(v) >= 3]
    w = np.array([1 / e ** 2 for _, e in lim])
    c = float(np.sum(w * np.array([x for x, _ in lim])) / w.sum())
    ce = float(1 / math.sqrt(w.sum()))
    return f"{c:.4f} ± {ce:.4f} {verdict(c, ce)}"


def load(paths):
    """{K: fits} of the square lattices among ``paths`` (a disk's K is not comparable); two sweeps of one lattice
    combined per g (the one with more seeds: fvk.paper.ladder.combine)."""
    import xarray as xr

    out = {}
    for p in paths:
        d = xr.load_dataset(p)
        if d.attrs.get("cutoff", "square") == "square":
            K = int(d.attrs["K"])
            out[K] = combine(out[K], d) if K in out else d
    if len(out) < 3:
        raise PaperError(f"the continuum limit needs three square lattices or more, got K = {sorted(out)}")
    return out


def run(a) -> int:
    import os

    missing = [p for p in a.fits if not os.path.exists(p)]
    if missing:
        raise PaperError("no such file: " + ", ".join(missing))
    print(table(load(a.fits)))
    return 0
