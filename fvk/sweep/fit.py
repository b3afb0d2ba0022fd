"""Fits of a merged sweep (fvk.sweep.merge): decay rates Γ^dyn and Γ^stat per shell with errors, their ratio, the
paper's form and κ = Γ^dyn/Γ^SCE, compared with the SCE theory; optionally corrected to dt -> 0."""

from __future__ import annotations

import math

import numpy as np

from fvk.sweep import analysis
from fvk.sweep.layout import FITS_KIND
from fvk.sweep.dtcorrect import add_dt_correction, check_dt_bias
from fvk.sweep.rates import fit_with_syst, form_fits, rates, sce_scale_fits, window_mean
from fvk.theory import sce
from fvk.io import encoding, provenance

__all__ = ["fit_sweep", "check_dt_bias", "fit_warnings"]

def fit_sweep(merged, theory: dict, dt_bias=None):
    """Decay rates per (g, n) with seed-to-seed errors, SCE Γ, fits of the paper's form and ratios.

    The headline rates come from the best estimate the merged file holds: ``S_xfit`` (the internal controls
    cross-fitted across seeds) when present, else ``S`` (each run's own estimate); the dataset's
    ``estimator`` attribute names it.  Γ^dyn: :func:`analysis.fit_decay_seeds` (weighted fit to the seed
    mean, jackknife errors over seeds, window systematic, the window reached per shell); every error is a
    jackknife standard error with ``seeds`` − 1 degrees of freedom (the ``t68``/``t95`` attributes turn it
    into intervals).  C: :func:`analysis.fit_paper_form`, χ²/dof with its small-sample p-value.

    Parameters
    ----------
    merged : xarray.Dataset from :func:`merge_runs`
    theory : {g: xarray.Dataset from ``fvk theory``} at the sweep's K and cutoff
    dt_bias : xarray.Dataset from ``fvk study dtpair`` for the sweep's K, dt and integrator, or None: the rates,
        the ratio, C and κ also corrected to dt → 0 (:func:`fvk.sweep.dtcorrect.add_dt_correction`)
    """
    pair_g = _check_inputs(merged, dt_bias)                                       # before any work
    estimator = "S_xfit" if "S_xfit" in merged else "S"
    t = merged["t"].values
    n = merged["n"].values
    order = ("g", "seed", "n", "t")
    loo = merged["S_xfit_loo"].transpose(*order).values if estimator == "S_xfit" and "S_xfit_loo" in merged else None
    r = rates(t, n, merged[estimator].transpose(*order).values, loo)
    nseed = r.n_seeds
    gs = merged["g"].values
    K = int(merged.attrs["K"])
    n_max = float(merged.attrs["n_max"])
    gsce = _sce_shells(theory, gs, n)
    n_upper = n_max * analysis.PAPER_WINDOW
    in_window = n <= n_upper * (1 + 1e-12)
    ratio, ratio_reps, ratio_syst, dyn_sce, ratio_err = _ratios(r, gsce)
    qlin = window_mean(ratio, ratio_reps, ratio_syst, ratio_err, in_window, n)
    t68, t95 = analysis.t_quantile(nseed), analysis.t_quantile(nseed, 0.95)
    jack = (f"jackknife standard error over the {nseed} seeds (leave one seed out, same window and weights): "
            f"{nseed - 1} degrees of freedom, 68 % interval +- t68 x err, 95 % +- t95 x err (dataset attributes)")
    ds = _rate_dataset(merged, r, gsce, (ratio, ratio_err, ratio_syst, dyn_sce), estimator, jack)
    _add_qlin(ds, qlin, n_upper, jack)
    _add_form_fits(ds, form_fits(r, n, gs, n_max, n_upper), n_upper, jack)
    _put_fit(ds, "sce_scale", sce_scale_fits(r, gsce, in_window, n), "kappa of Gamma_dyn = kappa Gamma_SCE (lattice)",
             {"window": f"n <= n_max/4 = {n_upper:.4g}", "comment": "one scale times the lattice SCE Gamma's "
              "shell averages (its shape, the lattice anisotropy included); " + _weights("gamma_dyn_err")}, jack)
    if dt_bias is not None:
        add_dt_correction(ds, merged, r, dt_bias, pair_g, gsce, n, in_window, n_max, n_upper)
    if "S_plain" in merged:
        _add_cv_fits(ds, merged, t, n)
    if estimator != "S" and "S" in merged:          # (a published folder keeps S_xfit alone)
        _add_run_rates(ds, merged, t, n)
    if "S_mode" in merged:
        _add_directional(ds, merged, theory, t, n_upper, jack)
    ds.attrs.update(provenance())
    ds.attrs.update({"title": f"fvk {FITS_KIND}", "K": K, "n_max": n_max, "seeds": nseed,
                     "cutoff": merged.attrs.get("cutoff", "square"), "estimator": estimator,
                     # the lag control's zero lags: over each lag's own t0 (S_plain_zero), or over all t0
                     "lag_zero": "own t0" if "S_plain_zero" in merged else "all t0",
                     "t68": t68, "t95": t95})
    enc = encoding(ds)
    return ds, enc


#: a free A this far above the largest ln(n/n_max) of its fit is its search's upper bound (fvk.sweep.analysis._form_fit)
A_BOUND = 900.0


def fit_warnings(fits) -> list[str]:
    """What a reader of the fits must not take at face value, one line per g and fit: a free A at the bound of its
    search (the data do not determine it), and a C, κ or quasi-linearity mean that came out NaN (too few shells or
    seeds), or a χ² with no degree of freedom."""
    out = []
    for i, g in enumerate(fits["g"].values):
        v = lambda k: float(fits[k].values[i]) if k in fits else math.nan          # noqa: E731
        if "A_freeA" in fits and np.isfinite(v("A_freeA")) and v("A_freeA") > A_BOUND:
            out.append(f"g = {g:g}: the free-A fit sits at the bound of its search (A = {v('A_freeA'):.4g}): A is "
                       "not determined by these shells; C_freeA with it means little")
        for k, what in (("C", "C of the paper's form"), ("sce_scale", "kappa"), ("qlin_ratio", "the quasi-linearity mean")):
            if k in fits and not np.isfinite(v(k)):
                out.append(f"g = {g:g}: {what} is NaN (too few shells with finite rates and errors)")
        if "C_chi2" in fits and np.isfinite(v("C")) and not np.isfinite(v("C_chi2")):
            out.append(f"g = {g:g}: C's chi2/dof is NaN (no degree of freedom: as many shells as parameters)")
    return out


def _check_inputs(merged, dt_bias):
    """Refuse a merged file of one seed (no jackknife); the dt pair's index of each g (:func:`check_dt_bias`)."""
    if merged.sizes["seed"] < 2:
        raise ValueError(f"--merged: {merged.sizes['seed']} seed; the fits' errors are a jackknife over seeds and need "
                         "at least 2")
    return check_dt_bias(merged, dt_bias) if dt_bias is not None else None


def _ratios(r, gsce):
    """Γ^stat/Γ^dyn per (g, n) with its jackknife replicas, window systematic and error, and Γ^dyn/Γ^SCE."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = r.stat / r.dyn
        ratio_reps = r.stat_reps / r.dyn_reps
        ratio_syst = analysis.nanmax(np.abs(r.stat[:, None] / r.by_floor - ratio[:, None]), axis=1)
        dyn_sce = r.dyn / gsce
    return ratio, ratio_reps, ratio_syst, dyn_sce, analysis.jackknife_error(np.moveaxis(ratio_reps, 1, 0))


def _add_run_rates(ds, merged, t, n):
    """Γ^dyn and Γ^stat from each run's own estimate S (beside the headline ones from S_xfit), with errors."""
    run = rates(t, n, merged["S"].transpose("g", "seed", "n", "t").values)
    for name, v, what in (("gamma_dyn_run", run.dyn, "gamma_dyn"), ("gamma_stat_run", run.stat, "gamma_stat"),
                          ("gamma_dyn_run_err", run.dyn_err, "statistical error of gamma_dyn"),
                          ("gamma_stat_run_err", run.stat_err, "statistical error of gamma_stat")):
        ds[name] = (("g", "n"), v, {"units": "1", "long_name": f"{what} from S (each run's own estimate, beta = 1)"})


def _rate_dataset(merged, r, gsce, ratios, estimator, jack):
    """The headline variables per (g, n): Γ^dyn with its error, systematic and window, Γ^stat, the SCE Γ,
    the ratios, A(g)."""
    import xarray as xr

    ratio, ratio_err, ratio_syst, dyn_sce = ratios
    gs = merged["g"].values
    u = {"units": "1"}
    floors = np.array(analysis.WINDOW_FLOORS)
    ds = xr.Dataset(
        {
            "gamma_dyn": (("g", "n"), r.dyn, {**u, "long_name": "decay rate from exponential fits of S(t)",
                                             "comment": f"fit of log S over t from 0 to the lag before S/S(0) < "
                                                        f"{analysis.WINDOW_FLOOR:.4f} (or the largest lag), weighted by "
                                                        f"the per-lag seed-to-seed errors; >= {analysis.MIN_POINTS} lags",
                                             "estimator": estimator}),
            "gamma_dyn_err": (("g", "n"), r.dyn_err, {**u, "long_name": "statistical error of gamma_dyn", "comment": jack}),
            "gamma_dyn_syst": (("g", "n"), r.dyn_syst, {**u, "long_name": "fit-window systematic of gamma_dyn: its largest "
                                                                       "move with the window floor at e^-1 or e^-3"}),
            "gamma_dyn_floor": (("g", "floor", "n"), r.by_floor, {**u, "long_name": "gamma_dyn with the window floor at "
                                                                               "S/S(0) = floor"}),
            "gamma_dyn_window_end": (("g", "n"), r.t_end, {"units": "1", "long_name": "last lag of the gamma_dyn window"}),
            "gamma_dyn_window_reached": (("g", "n"), r.reached, {**u, "long_name": "S/S(0) of the seed mean at the last "
                                                                                "lag of the window",
                                                                 "comment": f"{analysis.WINDOW_FLOOR:.4f} or a little "
                                                                            "above where the window reaches its floor; "
                                                                            "larger where the largest lag ends it"}),
            "gamma_stat": (("g", "n"), r.stat, {**u, "long_name": "static rate n^2/(2 S(0))", "estimator": estimator}),
            "gamma_stat_err": (("g", "n"), r.stat_err, {**u, "long_name": "statistical error of gamma_stat",
                                                       "comment": jack}),
            "gamma_sce": (("g", "n"), gsce, {**u, "long_name": "lattice SCE Gamma (shell average)"}),
            "ratio_stat_dyn": (("g", "n"), ratio, {**u, "long_name": "gamma_stat / gamma_dyn"}),
            "ratio_stat_dyn_err": (("g", "n"), ratio_err, {**u, "long_name": "statistical error of ratio_stat_dyn",
                                                           "comment": jack + "; the ratio of each replica, so the "
                                                                             "correlation of the two rates counts"}),
            "ratio_stat_dyn_syst": (("g", "n"), ratio_syst, {**u, "long_name": "fit-window systematic of "
                                                                               "ratio_stat_dyn"}),
            "ratio_dyn_sce": (("g", "n"), dyn_sce, {**u, "long_name": "gamma_dyn / gamma_sce"}),
            "A_paper": (("g",), np.array([sce.A_series(float(g)) for g in gs]), {**u, "long_name": "A(g) series"}),
        },
        coords={"g": merged["g"], "n": merged["n"], "floor": ("floor", floors, {"units": "1", "long_name":
                                                                           "S/S(0) that ends the gamma_dyn window"})},
    )
    return ds


def _sce_shells(theory, gs, n):
    """The lattice SCE Γ per (g, shell) from the theory files, on the merged shells."""
    gsce = np.full((len(gs), len(n)), np.nan)
    for i, g in enumerate(gs):
        th = theory.get(float(g))
        if th is None:
            raise ValueError(f"no theory file for g = {g}")
        gsce[i] = th["gamma_shell"].reindex(n=n, method="nearest", tolerance=1e-9).values
    return gsce


def _weights(err):
    """What a fit's or mean's comment says of its weights (:func:`analysis.shell_weights`; the summary finds
    SMOOTHED_WEIGHTS in it)."""
    return (f"weights 1/{err}^2, below {analysis.FEW_SEEDS} seeds with the {analysis.SMOOTHED_WEIGHTS} (a line in "
            "ln err against ln n)")


def _add_qlin(ds, qlin, n_upper, jack):
    """The quasi-linearity summary per g (:func:`window_mean`'s five rows)."""
    u = {"units": "1"}
    key = "qlin_ratio"
    mean, err, syst, z, nout = qlin
    ds[key] = (("g",), mean, {**u, "long_name": "error-weighted mean of ratio_stat_dyn over n <= n_max/4",
                              "window": f"n <= n_max/4 = {n_upper:.4g}",
                              "comment": _weights("ratio_stat_dyn_err") + "; error the jackknife of the weighted "
                                         "mean with the same weights"})
    ds[key + "_err"] = (("g",), err, {**u, "long_name": f"statistical error of {key}", "comment": jack})
    ds[key + "_syst"] = (("g",), syst, {**u, "long_name": f"fit-window systematic of {key}"})
    ds[key + "_z"] = (("g",), z, {**u, "long_name": f"({key} - 1) / {key}_err"})
    ds[key + "_outliers"] = (("g",), nout, {**u, "long_name": "shells of the window with |ratio - 1| > 2 "
                                                              "(err^2 + syst^2)^(1/2)"})


def _add_form_fits(ds, forms, n_upper, jack):
    """The paper's form fitted three ways: A from the series over n <= n_max/4 (C), over all shells (C_all),
    A and C both fitted over n <= n_max/4 (C_freeA, A_freeA)."""
    win = f"n <= n_max/4 = {n_upper:.4g} (the range of the paper's Fig. 2)"
    for key, window, how in (("C", win, "A(g) from the paper's series, only C fitted"),
                             ("C_all", "all shells with a finite gamma_dyn", "A(g) from the paper's series"),
                             ("C_freeA", win, "A and C both fitted")):
        _put_fit(ds, key, forms[key], "C of Gamma_dyn/n_max^4 = C (n/n_max)^4 sqrt(A - ln(n/n_max))",
                 {"window": window, "comment": how + "; " + _weights("gamma_dyn_err")}, jack)
        if key == "C_freeA":
            fits = [f for f, _ in forms[key]]
            u = {"units": "1"}
            ds["A_freeA"] = (("g",), np.array([f.A for f in fits], float),
                             {**u, "long_name": "A fitted with C_freeA", "window": window})
            ds["A_freeA_err"] = (("g",), np.array([f.A_err for f in fits], float),
                                 {**u, "long_name": "statistical error of A_freeA", "comment": jack})


def _put_fit(ds, key, fits, long_name, attrs, jack):
    """The columns of a one-scale fit per g (``fits``: [(FormFit, window systematic)]): ``key`` (its C),
    ``_err``, ``_syst``, ``_chi2``, ``_chi2_null``, ``_p``."""
    u = {"units": "1"}
    col = lambda name: np.array([getattr(f, name) for f, _ in fits], float)     # noqa: E731
    ds[key] = (("g",), col("C"), {**u, "long_name": long_name, **attrs})
    ds[key + "_err"] = (("g",), col("C_err"), {**u, "long_name": f"statistical error of {key}", "comment": jack})
    ds[key + "_syst"] = (("g",), np.array([s for _, s in fits], float),
                         {**u, "long_name": f"fit-window systematic of {key} (gamma_dyn at the other floors)"})
    ds[key + "_chi2"] = (("g",), col("chi2"), {**u, "long_name": f"chi^2 per degree of freedom of the {key} fit"})
    ds[key + "_chi2_null"] = (("g",), col("chi2_null"),
                              {**u, "long_name": f"median chi^2/dof of the {key} fit if the form held, with errors "
                                                 "from this many seeds (Monte Carlo; 1 for known errors)"})
    ds[key + "_p"] = (("g",), col("p_value"), {**u, "long_name": f"p-value of {key}_chi2 against that law"})


def _add_cv_fits(ds, merged, t, n):
    """With a control variate: the plain estimator's fits and, from 3 seeds, the estimates with β fitted across
    seeds, jackknife errors (leave one seed out, β re-estimated each time): the shadow's (controls "all") and
    the Poisson pieces'."""
    u = {"units": "1"}
    order = ("g", "seed", "n", "t")
    P = merged["S_plain"].transpose(*order).values
    pr = rates(t, n, P)
    dyn, dyn_err, stat, stat_err = pr.dyn, pr.dyn_err, pr.stat, pr.stat_err
    for what, v, err in (("dyn", dyn, dyn_err), ("stat", stat, stat_err)):
        ds[f"gamma_{what}_plain"] = (("g", "n"), v, {**u, "long_name": f"gamma_{what} from the plain estimate S_plain"})
        ds[f"gamma_{what}_plain_err"] = (("g", "n"), err, {**u, "long_name": f"statistical error of gamma_{what}_plain",
                                                           "comment": "jackknife over seeds"})
    if P.shape[1] < 3:
        return
    if "S_shadow" in merged:                     # runs with controls "internal" have no S_shadow
        _add_optbeta_fits(ds, merged, t, n, P)
    if "S_poisson_control" in merged:
        _add_poisson_fits(ds, merged, n)


def _add_optbeta_fits(ds, merged, t, n, P):
    """The shadow's estimate with β fitted across seeds (β re-estimated without the left-out seed)."""
    u = {"units": "1"}
    order = ("g", "seed", "n", "t")
    Z = merged["S_shadow"].transpose(*order).values
    X = merged["S_shadow_exact"].transpose(*order).values[:, 0]          # the same for every seed
    est, reps, beta = analysis.cv_optimal(P, Z, X)
    dfits = [analysis.fit_decay_replicas(t, est[i], reps[:, i]) for i in range(est.shape[0])]   # weighted, as S
    stat = analysis.gamma_stat(n, est[..., 0])
    stat_r = np.array([analysis.gamma_stat(n, r[..., 0]) for r in reps])
    ds["gamma_dyn_optbeta"] = (("g", "n"), np.array([f.gamma for f in dfits]),
                               {**u, "long_name": "gamma_dyn with the optimal beta across seeds"})
    ds["gamma_dyn_optbeta_err"] = (("g", "n"), np.array([f.err for f in dfits]),
                                   {**u, "long_name": "jackknife (leave one seed out) error of gamma_dyn_optbeta"})
    ds["gamma_stat_optbeta"] = (("g", "n"), stat, {**u, "long_name": "gamma_stat with the optimal beta across seeds"})
    ds["gamma_stat_optbeta_err"] = (("g", "n"), analysis.jackknife_error(stat_r),
                                    {**u, "long_name": "jackknife (leave one seed out) error of gamma_stat_optbeta"})
    ds["cv_beta_opt"] = (("g", "n"), beta[..., 0],
                         {**u, "long_name": "optimal beta of S(0): Cov(S_plain, S_shadow)/Var(S_shadow) over seeds"})


def _add_poisson_fits(ds, merged, n):
    """Γ^stat from the Poisson pieces with β fitted across seeds: S = A + β D (A = S_poisson − D, the plain
    mean over the estimator's samples; D its mean-zero control), β = −Cov(A, D)/Var(D), errors from the
    jackknife with β re-fitted without the left-out seed (so every replica is cross-fitted)."""
    u = {"units": "1"}
    D = merged["S_poisson_control"].transpose("g", "seed", "n").values
    A = merged["S_poisson"].transpose("g", "seed", "n").values - D
    est, reps, beta = analysis.cv_optimal(A, -D, np.zeros(A.shape[:1] + A.shape[2:]))
    stat = analysis.gamma_stat(n, est)
    stat_r = np.array([analysis.gamma_stat(n, r) for r in reps])
    ds["gamma_stat_poisson_optbeta"] = (("g", "n"), stat, {**u, "long_name": "gamma_stat from the Poisson pieces "
                                                           "with beta fitted across seeds (A + beta D)"})
    ds["gamma_stat_poisson_optbeta_err"] = (("g", "n"), analysis.jackknife_error(stat_r),
                                            {**u, "long_name": "jackknife (leave one seed out, beta re-fitted) "
                                                               "error of gamma_stat_poisson_optbeta"})
    ds["poisson_beta_opt"] = (("g", "n"), beta, {**u, "long_name": "optimal beta of the Poisson control: "
                                                                  "-Cov(A, D)/Var(D) over seeds (1: the run files' S(0))"})


def _add_directional(ds, merged, theory, t, n_upper, jack):
    """Γ^dyn and Γ^stat along the lattice axes (±k, 0), (0, ±k) and the diagonals (±k, ±k), from the
    per-mode data (``S_mode``: each run's own estimate; modes of one direction averaged per seed), with the
    lattice SCE's own values, and the paper's form fitted along each direction alone (C_axis, C_diag)."""
    import xarray as xr

    K = int(merged.attrs["K"])
    n_max = float(merged.attrs["n_max"])
    Sm = merged["S_mode"].transpose("g", "seed", "nx", "ny", "t")
    k = np.arange(1, K + 1)
    axis = xr.concat([Sm.sel(nx=k, ny=0).drop_vars("ny").rename(nx="k"),
                      Sm.sel(nx=-k, ny=0).drop_vars("ny").rename(nx="k").assign_coords(k=k),
                      Sm.sel(nx=0, ny=k).drop_vars("nx").rename(ny="k"),
                      Sm.sel(nx=0, ny=-k).drop_vars("nx").rename(ny="k").assign_coords(k=k)], "dir").mean("dir")
    diag = xr.concat([xr.concat([Sm.sel(nx=sx * kk, ny=sy * kk).drop_vars(["nx", "ny"]) for kk in k], "k")
                      .assign_coords(k=k) for sx in (1, -1) for sy in (1, -1)], "dir").mean("dir")
    u = {"units": "1"}
    for name, S, radius in (("axis", axis, k.astype(float)), ("diag", diag, k * math.sqrt(2.0))):
        rr = rates(t, radius, S.transpose("g", "seed", "k", "t").values)
        dim = f"n_{name}"
        where = "along the axes (k, 0), (0, k)" if name == "axis" else "along the diagonals (k, k)"
        for what, v, err in (("dyn", rr.dyn, rr.dyn_err), ("stat", rr.stat, rr.stat_err)):
            ds[f"gamma_{what}_{name}"] = (("g", dim), v, {**u, "long_name": f"gamma_{what} {where}"})
            ds[f"gamma_{what}_{name}_err"] = (("g", dim), err, {**u, "long_name": f"statistical error of "
                                                                f"gamma_{what}_{name}", "comment": jack})
        key = "gamma_axis" if name == "axis" else "gamma_diagonal"
        sce_v = np.array([theory[float(g)][key].values[:K] if key in theory[float(g)] else np.full(K, np.nan)
                          for g in ds["g"].values])
        ds[f"gamma_sce_{name}"] = (("g", dim), sce_v, {**u, "long_name": f"lattice SCE Gamma {where}"})
        ds.coords[dim] = (dim, radius, {"long_name": f"|n| {where}", "units": "1"})
        fits = [fit_with_syst(lambda y, e, A=sce.A_series(float(g)), **o:
                               analysis.fit_paper_form(radius, y, e, n_max, A=A, n_upper=n_upper, **o),
                               rr.dyn[i], rr.dyn_err[i], rr.by_floor[i], rr.dyn_reps[i])
                for i, g in enumerate(ds["g"].values)]
        _put_fit(ds, f"C_{name}", fits, f"C of the paper's form fitted to gamma_dyn_{name} alone",
                 {"window": f"n <= n_max/4 = {n_upper:.4g}", "comment": "A(g) from the paper's series; "
                  + _weights(f"gamma_dyn_{name}_err")}, jack)
