"""Variance of the estimators of S(0) = Γ^stat and of Γ^dyn, measured on production run files.

    fvk paper cv --runs 'results/paper_run/runs/g0.1/seed*.nc' [--save c.nc] [--out t.md]
    fvk paper cv --from results/cv_production/g0.1.nc      # from the committed values

Per mode and seed: S(0) from the plain, shadow (S_plain − S_shadow + exact) and Poisson estimators, and
Γ^dyn (fvk.sweep.analysis.fit_decay on the per-mode S(t)) from the plain, shadow and internal ones.  For
each shell the seed-to-seed variance is taken per mode (modes of one shell but different lattice
directions have different means on the square lattice) and averaged over the shell's independent modes;
the table gives plain / estimator ratios of these averages, per shell, for n <= n_max/4.  "cross-fitted +
shadow": the shadow's estimate as a second control on top of the cross-fitted one (β per shell from the other
seeds, :func:`with_shadow`) — does S_shadow add anything to what the fits use?  With N seeds and
k independent modes in a shell a ratio carries ~k (N − 1) degrees of freedom: say which when quoting it.

The second table holds the issue's two targets per shell with a 95 % interval
(:func:`fvk.sweep.analysis.variance_ratio`: the jackknife over seeds of the log of the ratio, Student t with N − 1
dof): S(0) plain / cross-fitted ≥ 15 and Γ^dyn shadow / cross-fitted ≥ 9 (an error 3 × smaller than the shadow's).
A shell counts as below (above) a target only where its whole interval is.  The cross-fitted values of one seed use
the other seeds' S(0); leaving a seed out keeps the values the full set gave them (the interval leaves out that
dependence, which is of order 1/N).
"""

from __future__ import annotations

import glob

import numpy as np
import xarray as xr

from fvk.paper import PaperError
from fvk.sweep import analysis
from fvk.sweep.merge import xfit_modes


def load(paths):
    """The run files, which need the internal controls' fields; the shadow's own estimate ``S_shadow_mode`` is
    optional (runs of ``--controls internal`` have none: the table's shadow columns are then left out)."""
    paths = sorted(paths)
    runs = [xr.open_dataset(p) for p in paths]
    need = ("S_plain_mode", "S_shadow_exact_mode", "S_poisson_mode", "S_internal_mode")
    for p, r in zip(paths, runs):
        missing = [v for v in need if v not in r]
        if missing:
            raise PaperError(f"{p}: no {', '.join(missing)} (a run without the internal control variates)")
    shadow = {"S_shadow_mode" in r for r in runs}
    if len(shadow) > 1:
        raise PaperError("--runs: some runs have the shadow's own estimate S_shadow_mode and some not (--controls "
                         "all and internal mixed): give one kind")
    return runs


def measure(runs):
    """The per-seed, per-mode values the table compares (a compact dataset: seed x mode)."""
    r0 = runs[0]
    nx, ny = np.meshgrid(r0.nx.values, r0.ny.values, indexing="ij")
    one = ((ny > 0) | ((ny == 0) & (nx > 0))) & np.isfinite(r0.S_plain_mode.values[..., 0])
    t = r0.t.values
    get = lambda v: np.array([r[v].values[one] for r in runs])        # (seed, mode[, t])
    P, X, I = (get(v) for v in ("S_plain_mode", "S_shadow_exact_mode", "S_internal_mode"))
    S0x, xfit = xfit_modes(runs, one)
    values = {"S0_plain": P[..., 0], "S0_poisson": get("S_poisson_mode"), "S0_xfit": S0x,
              "S0_poisson_control": get("S_poisson_control_mode"),
              "S0_sce": X[..., 0], "gamma_dyn_plain": analysis.fit_decay(t, P),
              "gamma_dyn_internal": analysis.fit_decay(t, I), "gamma_dyn_xfit": analysis.fit_decay(t, xfit)}
    if "S_shadow_mode" in r0:                                          # --controls all
        sh = P - get("S_shadow_mode") + X
        values.update(S0_shadow=sh[..., 0], gamma_dyn_shadow=analysis.fit_decay(t, sh))
    ds = xr.Dataset({k: (("seed", "mode"), v, {"units": "1"}) for k, v in values.items()},
                    coords={"seed": [int(r.attrs["seed"]) for r in runs], "nx": ("mode", nx[one]),
                            "ny": ("mode", ny[one])})
    ds.attrs.update({k: r0.attrs[k] for k in ("K", "g", "integrator", "dt", "t_total", "t_burn", "realisations",
                                              "n_max", "init")})
    ds.attrs["precision"] = r0.attrs.get("precision", "double")
    ds.attrs["title"] = "fvk benchmark: per-mode estimators of production runs (fvk paper cv)"
    return ds


def with_shadow(ds, q, radius):
    """``q``_xfit with the shadow's estimate as a second control: shadow − xfit has mean zero (both are unbiased
    for the same quantity), so xfit − β (shadow − xfit) is unbiased for a β set without the seed's own data:
    per shell, β = Cov/Var pooled over the shell's modes and the *other* seeds.  (seed, mode)."""
    X, C = ds[f"{q}_xfit"].values, ds[f"{q}_shadow"].values - ds[f"{q}_xfit"].values
    out = np.full_like(X, np.nan)
    N = X.shape[0]
    for n in np.unique(np.round(radius, 9)):
        m = np.abs(radius - n) < 1e-6
        for s in range(N):
            o = np.delete(np.arange(N), s)
            x, c = X[o][:, m], C[o][:, m]
            x, c = x - x.mean(0), c - c.mean(0)
            out[s, m] = X[s, m] - np.sum(x * c) / np.sum(c * c) * C[s, m]
    return out


#: what combined compact files must share
SAME = ("K", "g", "integrator", "dt", "t_total", "t_burn", "realisations", "n_max", "init")


def poisson_control(ds):
    """The Poisson control D (seed, mode) of a compact file: its own ``S0_poisson_control``, or, in files written
    before it was kept, recovered from S0_xfit = (S0_poisson − D) + β D with β = the other seeds' mean S0_poisson /
    S0_sce (:func:`fvk.sweep.analysis.poisson_xfit`, the file's own seeds): D = (S0_xfit − S0_poisson)/(β − 1)."""
    if "S0_poisson_control" in ds:
        return ds.S0_poisson_control.values.astype(float)
    P, X, S = (ds[v].values.astype(float) for v in ("S0_poisson", "S0_xfit", "S0_sce"))
    N = P.shape[0]
    beta = ((P.sum(0, keepdims=True) - P) / (N - 1)) / S
    return (X - P) / (beta - 1)


def combine(sets):
    """Compact files of one configuration and disjoint seeds as one (seed, mode) dataset, S0_xfit cross-fitted
    again over all their seeds (with :func:`poisson_control`); Γdyn's cross-fitted values keep each file's own
    cross-fit (the lags are not in compact files), which the S(0) target does not use."""
    if len(sets) == 1:
        return sets[0]
    a0 = sets[0].attrs
    for d in sets[1:]:
        diff = [k for k in SAME if str(d.attrs.get(k)) != str(a0.get(k))]
        if diff:
            raise PaperError(f"--from: the files differ in {', '.join(diff)}: not one configuration")
    seeds = np.concatenate([d.seed.values for d in sets])
    if len(set(seeds.tolist())) < len(seeds):
        raise PaperError("--from: a seed is in more than one file")
    for d in sets[1:]:
        if not (np.array_equal(d.nx.values, sets[0].nx.values) and np.array_equal(d.ny.values, sets[0].ny.values)):
            raise PaperError("--from: the files hold different modes")
    D = np.concatenate([poisson_control(d) for d in sets])
    keys = [k for k in sets[0].data_vars if all(k in d for d in sets)]
    ds = xr.concat([d[keys] for d in sets], dim="seed")
    ds["S0_poisson_control"] = (("seed", "mode"), D, {"units": "1"})
    ds["S0_xfit"] = (("seed", "mode"), analysis.poisson_xfit(ds.S0_poisson.values.astype(float), D,
                                                             ds.S0_sce.values.astype(float)), {"units": "1"})
    ds.attrs = dict(a0)
    ds.attrs["precision"] = ", ".join(sorted({str(d.attrs.get("precision", "double")) for d in sets}))
    return ds


#: the issue's targets: (label, numerator, denominator, target ratio of variances)
TARGETS = (("S(0) plain / cross-fitted", "S0_plain", "S0_xfit", 15.0),
           ("Γdyn shadow / cross-fitted", "gamma_dyn_shadow", "gamma_dyn_xfit", 9.0))


def window_shells(ds, window):
    """[(n, mask of its modes)] for the shells n <= window·n_max of a compact file ``ds``."""
    radius = np.sqrt(ds.nx.values ** 2 + ds.ny.values ** 2)
    shells = np.unique(np.round(radius, 9))
    return [(n, np.abs(radius - n) < 1e-6) for n in shells[shells <= window * float(ds.attrs["n_max"]) + 1e-9]]


def target_rows(ds, window=analysis.PAPER_WINDOW):
    """(the TARGETS whose estimators ``ds`` has, [(n, k, [(ratio, low, high) per target]) per shell n <=
    window·n_max])."""
    targets = [t for t in TARGETS if t[1] in ds and t[2] in ds]
    return targets, [(n, int(m.sum()), [analysis.variance_ratio(ds[a].values[:, m], ds[b].values[:, m])
                                         for _, a, b, _ in targets]) for n, m in window_shells(ds, window)]


def render_targets(targets, rows, N):
    lines = [f"95 % intervals (jackknife over the {N} seeds of the log ratio, Student t with {N - 1} dof)\n",
             "| n | k | " + " | ".join(f"{label} (target {t:g})" for label, _, _, t in targets) + " |",
             "| --- | --- |" + " --- |" * len(targets)]
    for n, k, iv in rows:
        lines.append(f"| {n:.3f} | {k} | " + " | ".join(f"{r:.1f} [{lo:.1f}, {hi:.1f}]" for r, lo, hi in iv) + " |")
    for i, (label, _, _, t) in enumerate(targets):
        below = [f"{n:.3f}" for n, _, iv in rows if iv[i][2] < t]
        above = sum(iv[i][1] >= t for _, _, iv in rows)
        lines.append(f"\n{label} >= {t:g}: {above} of {len(rows)} shells above it (whole interval), "
                     f"{len(below)} below it ({', '.join(below) or 'none'}), the others undecided")
    return "\n".join(lines) + "\n"


def table(ds, window=analysis.PAPER_WINDOW):
    """Per shell: (n, k, the ratios of the columns of :func:`render`); a ratio with an estimator ``ds`` lacks (the
    shadow's, in runs of --controls internal) is NaN."""
    radius = np.sqrt(ds.nx.values ** 2 + ds.ny.values ** 2)
    shadow = "S0_shadow" in ds
    both = {q: with_shadow(ds, q, radius) for q in ("S0", "gamma_dyn")} if shadow else {}
    rows = []
    for n, m in window_shells(ds, window):
        v = lambda a: analysis.seed_variance(a[:, m])
        var = lambda k: v(ds[k].values) if k in ds else np.nan
        vb = lambda q: v(both[q]) if shadow else np.nan
        s, d = (lambda k: var("S0_plain") / var("S0_" + k)), (lambda a, b: var("gamma_dyn_" + a) / var("gamma_dyn_" + b))
        rows.append((n, int(m.sum()), s("shadow"), s("poisson"), s("xfit"), var("S0_plain") / vb("S0"),
                     d("plain", "shadow"), d("plain", "internal"), d("plain", "xfit"),
                     var("gamma_dyn_plain") / vb("gamma_dyn"), d("shadow", "internal"), d("shadow", "xfit")))
    return rows


def render(rows, ds):
    a, N = ds.attrs, ds.sizes["seed"]
    head = (f"K = {a['K']}, g = {a['g']}, {a['integrator']} dt = {a['dt']}, t_total = {a['t_total']}, "
            f"{N} seeds x {a['realisations']} realisation(s); per-mode seed-to-seed variances averaged "
            f"over each shell's independent modes (k of them: ~k x {N - 1} degrees of freedom)\n\n")
    lines = ["| n | k | S(0) plain/shadow | S(0) plain/Poisson | S(0) plain/Poisson cross-fitted rate | "
             "S(0) plain/(cross-fitted + shadow) | Γdyn plain/shadow | Γdyn plain/internal | "
             "Γdyn plain/internal cross-fitted | Γdyn plain/(cross-fitted + shadow) | Γdyn shadow/internal | "
             "Γdyn shadow/internal cross-fitted |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    cell = lambda x, f: "—" if not np.isfinite(x) else format(x, f)             # noqa: E731
    for n, k, *r in rows:
        lines.append(f"| {n:.3f} | {k} | " + " | ".join(cell(v, ".1f") for v in r) + " |")
    arr = np.array([r[2:] for r in rows])
    med, lo, hi = (np.full(arr.shape[1], np.nan) for _ in range(3))
    ok = np.isfinite(arr).all(0)
    med[ok], lo[ok], hi[ok] = np.median(arr[:, ok], 0), arr[:, ok].min(0), arr[:, ok].max(0)
    lines.append("| median | | " + " | ".join(cell(v, ".1f") for v in med) + " |")
    lines.append("| min–max | | " + " | ".join("—" if not np.isfinite(a) else f"{a:.1f}–{b:.0f}"
                                                for a, b in zip(lo, hi)) + " |")
    if not ok.all():
        head += "(— : runs of --controls internal, without the shadow's own estimate S_shadow)\n\n"
    return head + "\n".join(lines) + "\n"


#: the estimators of the methods page's summary: (label, the S(0) column, the Γ^dyn column of :func:`table`'s rows)
SUMMARY_ROWS = (("shadow, β = 1 (before)", 2, 6), ("internal, β = 1 (the run file's `S`)", 3, 7),
                ("internal, cross-fitted rate (`S_xfit`)", 4, 8))


def summary(sets) -> str:
    """The methods page's table: per estimator the median (min–max) over the shells n <= n_max/4 of the variance
    ratio plain / estimator, of S(0) then of Γ^dyn, for each g of ``sets`` (one measured set each, in order)."""
    per = [(float(ds.attrs["g"]), np.array(table(ds), float)) for ds in sets]

    def edge(x):
        return f"{x:.1f}" if x < 10 else f"{x:.0f}"

    def cell(col, i, bold):
        c = col[:, i]
        c = c[np.isfinite(c)]
        if not c.size:
            return "—"
        med = f"{np.median(c):.1f}"
        return f"{'**' + med + '**' if bold else med} ({edge(c.min())}–{c.max():.0f})"
    head = ["| estimator | " + " | ".join(
        (f"{q}, g = {g:g}: median (min–max)" if j == 0 else f"g = {g:g}") for q in ("S(0) = Γ^stat", "Γ^dyn")
        for j, (g, _) in enumerate(per)) + " |", "| --- |" + " --- |" * (2 * len(per))]
    rows = [f"| {label} | " + " | ".join(cell(col, i, k == len(SUMMARY_ROWS) - 1) for i in (i_s, i_d) for _, col in per)
            + " |" for k, (label, i_s, i_d) in enumerate(SUMMARY_ROWS)]
    return "\n".join(head + rows)


def run(args) -> int:
    from fvk.io import check_distinct, check_target, encoding, write_dataset, write_text

    for opt in ("save", "out"):
        if getattr(args, opt):
            check_target(getattr(args, opt), f"--{opt}")
    check_distinct({"--save": args.save, "--out": args.out, **{f"--from ({f})": f for f in args.compact or ()}})
    if args.summary:
        print(summary([xr.open_dataset(f) for f in args.summary]))
        return 0
    if args.runs:
        paths = sorted(glob.glob(args.runs))
        if len(paths) < 2:
            raise PaperError(f"--runs: {len(paths)} files match {args.runs!r}; need >= 2 seeds")
        ds = measure(load(paths))
        if args.save:
            write_dataset(ds, args.save, {k: {**v, "dtype": "float32"} for k, v in encoding(ds).items()})
    else:
        ds = combine([xr.open_dataset(f) for f in args.compact])
    text = render(table(ds), ds) + "\n" + render_targets(*target_rows(ds), ds.sizes["seed"])
    print(text)
    if args.out:
        write_text(args.out, text)
    return 0
