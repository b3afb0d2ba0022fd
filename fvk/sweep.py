"""Sweep datasets: merge per-run files into S(g, seed, n, t), fit decay rates, compare with SCE."""

from __future__ import annotations

import json
import math

import numpy as np

from . import analysis, sce
from .io import provenance

__all__ = ["merge_runs", "fit_sweep"]

#: run attributes that may differ between the runs of a sweep
PER_RUN = ("g", "seed", "wall_time_s", "steps", "ranks", "history", "git_commit", "config")


def merge_runs(paths):
    """Merge per-run NetCDF files into one dataset with dims (g, seed, ...).

    All runs must share every setting except g and seed (checked); run facts that
    differ (wall time, steps, ranks) become variables over (g, seed).
    """
    import xarray as xr

    if not paths:
        raise ValueError("no run files to merge")
    runs = []
    for p in paths:
        with xr.open_dataset(p) as ds:
            runs.append(ds.load())
    ref = {k: v for k, v in runs[0].attrs.items() if k not in PER_RUN}
    for p, ds in zip(paths, runs):
        a = {k: v for k, v in ds.attrs.items() if k not in PER_RUN}
        diff = [k for k in set(a) | set(ref) if k not in ("fvk_version", "Conventions", "title") and
                str(a.get(k)) != str(ref.get(k))]
        if diff:
            raise ValueError(f"{p} differs from {paths[0]} in {', '.join(sorted(diff))}: not one sweep")
    gs = sorted({float(ds.attrs["g"]) for ds in runs})
    seeds = sorted({int(ds.attrs["seed"]) for ds in runs})
    if len(runs) != len(gs) * len(seeds):
        raise ValueError(f"{len(runs)} runs do not fill the grid of {len(gs)} g x {len(seeds)} seeds")
    pieces = []
    for ds in runs:
        d = ds[["S_shell", "S"]].rename({"S_shell": "S", "S": "S_mode"})
        d = d.expand_dims(g=[float(ds.attrs["g"])], seed=[int(ds.attrs["seed"])])
        for k in ("wall_time_s", "steps", "ranks"):
            d[k] = (("g", "seed"), np.array([[ds.attrs[k]]]))
        d["n_modes"] = ds["n_modes"]
        d["n_samples"] = ds["n_samples"]
        pieces.append(d)
    m = xr.combine_by_coords(pieces, combine_attrs="drop", data_vars="all", coords="minimal", compat="override",
                             join="exact")
    m["S"].attrs = {"long_name": "shell-averaged dynamic structure factor S(|n|, t)", "units": "1"}
    m["S_mode"].attrs = {"long_name": "per-mode dynamic structure factor S_n(t)", "units": "1"}
    m["wall_time_s"].attrs = {"long_name": "wall time of the stepping loop", "units": "s"}
    m["steps"].attrs = {"long_name": "time steps taken", "units": "1"}
    m["ranks"].attrs = {"long_name": "MPI ranks of the run", "units": "1"}
    m["g"].attrs = {"long_name": "bending parameter g", "units": "1"}
    m["seed"].attrs = {"long_name": "run seed", "units": "1"}
    for c in ("n", "t", "nx", "ny"):
        m[c].attrs = dict(runs[0][c].attrs)
    m["n_modes"].attrs = dict(runs[0]["n_modes"].attrs)
    m["n_samples"].attrs = dict(runs[0]["n_samples"].attrs)
    m.attrs.update(ref)
    m.attrs.update(provenance())
    m.attrs["title"] = "fvk sweep: merged structure factors"
    m.attrs["runs"] = json.dumps([str(p) for p in paths])
    enc = {v: {"zlib": True, "complevel": 4} for v in m.data_vars}
    return m, enc


def fit_sweep(merged, theory: dict):
    """Decay rates per (g, n) with seed-to-seed errors, SCE Γ, C(g) fits and ratios.

    Parameters
    ----------
    merged : xarray.Dataset from :func:`merge_runs`
    theory : {g: xarray.Dataset from ``fvk theory``} at the sweep's K and cutoff
    """
    import xarray as xr

    S = merged["S"].transpose("g", "seed", "n", "t")
    t = merged["t"].values
    n = merged["n"].values
    nseed = S.sizes["seed"]
    mean = S.mean("seed").values                                  # (g, n, t)
    per_seed_dyn = analysis.fit_decay(t, S.values)                # (g, seed, n)
    per_seed_stat = analysis.gamma_stat(n, S.values[..., 0])
    dyn = analysis.fit_decay(t, mean)
    stat = analysis.gamma_stat(n, mean[..., 0])

    def sem(v):
        if nseed < 2:
            return np.full(v.shape[:1] + v.shape[2:], np.nan)
        with np.errstate(invalid="ignore"):
            return np.nanstd(v, axis=1, ddof=1) / np.sqrt(np.sum(np.isfinite(v), axis=1))

    dyn_err, stat_err = sem(per_seed_dyn), sem(per_seed_stat)
    gs = merged["g"].values
    K = int(merged.attrs["K"])
    n_max = float(merged.attrs.get("n_max_lattice", K * math.sqrt(2)))
    gsce = np.full(dyn.shape, np.nan)
    for i, g in enumerate(gs):
        th = theory.get(float(g))
        if th is None:
            raise ValueError(f"no theory file for g = {g}")
        shell = th["gamma_shell"].reindex(n=n, method="nearest", tolerance=1e-9)
        gsce[i] = shell.values
    C = np.full(len(gs), np.nan)
    C_err = np.full(len(gs), np.nan)
    chi2 = np.full(len(gs), np.nan)
    for i, g in enumerate(gs):
        C[i], C_err[i], chi2[i] = analysis.fit_C(n, dyn[i], dyn_err[i], n_max, sce.A_series(float(g)))
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = stat / dyn
        ratio_err = np.abs(ratio) * np.sqrt((stat_err / stat) ** 2 + (dyn_err / dyn) ** 2)
        dyn_sce = dyn / gsce
    u = {"units": "1"}
    ds = xr.Dataset(
        {
            "gamma_dyn": (("g", "n"), dyn, {**u, "long_name": "decay rate from exponential fits of S(t)",
                                           "comment": f"fit of log S over t from 0 to the lag before S/S(0) < "
                                                      f"{analysis.WINDOW_FLOOR:.4f}; >= {analysis.MIN_POINTS} lags"}),
            "gamma_dyn_err": (("g", "n"), dyn_err, {**u, "long_name": "seed-to-seed standard error of gamma_dyn"}),
            "gamma_stat": (("g", "n"), stat, {**u, "long_name": "static rate n^2/(2 S(0))"}),
            "gamma_stat_err": (("g", "n"), stat_err, {**u, "long_name": "seed-to-seed standard error of gamma_stat"}),
            "gamma_sce": (("g", "n"), gsce, {**u, "long_name": "lattice SCE Gamma (shell average)"}),
            "ratio_stat_dyn": (("g", "n"), ratio, {**u, "long_name": "gamma_stat / gamma_dyn"}),
            "ratio_stat_dyn_err": (("g", "n"), ratio_err, {**u, "long_name": "standard error of ratio_stat_dyn"}),
            "ratio_dyn_sce": (("g", "n"), dyn_sce, {**u, "long_name": "gamma_dyn / gamma_sce"}),
            "C": (("g",), C, {**u, "long_name": "C of Gamma_dyn/n_max^4 = C (n/n_max)^4 sqrt(A(g) - ln(n/n_max))"}),
            "C_err": (("g",), C_err, {**u, "long_name": "standard error of C"}),
            "C_chi2": (("g",), chi2, {**u, "long_name": "chi^2 per degree of freedom of the C fit"}),
            "A_paper": (("g",), np.array([sce.A_series(float(g)) for g in gs]), {**u, "long_name": "A(g) series"}),
        },
        coords={"g": merged["g"], "n": merged["n"]},
    )
    ds.attrs.update(provenance())
    ds.attrs.update({"title": "fvk sweep: decay-rate fits", "K": K, "n_max": n_max, "seeds": nseed,
                     "cutoff": merged.attrs.get("cutoff", "square")})
    enc = {v: {"zlib": True, "complevel": 4} for v in ds.data_vars}
    return ds, enc
