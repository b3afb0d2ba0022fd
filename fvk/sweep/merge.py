"""Merging a sweep's run files into S(g, seed, n, t): the runs checked to be one sweep, slim files expanded, the
estimator fields carried over, and the cross-fitted estimate S_xfit (each seed's controls tuned to the other seeds'
measured rate) with its leave-one-out replicas."""

from __future__ import annotations

import json

import numpy as np

from fvk.estimators import ZERO_LAGS, expand_run, merged_fields
from fvk.io import encoding, provenance
from fvk.run.config import RunConfig
from fvk.sweep import analysis

__all__ = ["merge_runs", "xfit_modes"]

#: run attributes that may differ between the runs of one sweep (the FFTW wisdom's hash too: it changes the
#: FFTs' round-off, not the run; a sweep resumed on another checkout plans from new wisdom)
PER_RUN = ("g", "seed", "wall_time_s", "steps", "ranks", "history", "git_commit", "config", "slim",
           "fftw_wisdom_sha256", "init_scale")        # init_scale: per g (a sweep's init_scale_by_g)


def _lattice(attrs):
    """The lattice a run file's attributes describe (the disk's radius where it has one)."""
    from fvk.numerics.lattice import Lattice

    disk = attrs["cutoff"] == "disk"
    return Lattice(int(attrs["K"]), cutoff=attrs["cutoff"], n_max=float(attrs["n_max"]) if disk else None)


def _check_finite(paths, runs):
    """Refuse non-finite estimates, naming the file and the variable: a shell average (over n) must be finite
    everywhere, a per-mode field (nx, ny[, t]) everywhere on the lattice (NaN marks the modes off it)."""
    fields = [v for v in ["S", "S_mode"] + list(merged_fields()) + [f + "_mode" for f in merged_fields()]
              if v in runs[0]]
    a0 = runs[0].attrs
    lat = _lattice(a0)
    on = np.isfinite(lat.to_centred(np.where(lat.mask, 1.0, np.nan), hermitian=False))
    on[lat.K, lat.K] = False                     # n = 0: not a mode
    for p, ds in zip(paths, runs):
        for v in fields:
            if v not in ds:
                continue
            a = ds[v].values
            if "nx" not in ds[v].dims:
                bad = ~np.isfinite(a)
            else:                                # (nx, ny[, t]): NaN only off the lattice
                mask = on.reshape(on.shape + (1,) * (a.ndim - 2))
                bad = np.isinf(a) | (np.isnan(a) & mask)
            if bad.any():
                where = np.argwhere(bad)[0]
                at = ", ".join(f"{d} = {ds[v][d].values[i]:g}" for d, i in zip(ds[v].dims, where) if d in ds[v].coords)
                raise ValueError(f"{p}: {v} holds {int(bad.sum())} non-finite values (first at {at}): the run is "
                                 "damaged; make it again (a NaN would reach the fits)")


def _one_sweep(paths, runs):
    """Check that the runs are one sweep (every setting but g and seed alike, the same lattice and lags, the
    (g, seed) grid filled); returns (the shared attributes, sorted g, sorted seeds)."""
    ref = {k: v for k, v in runs[0].attrs.items() if k not in PER_RUN}
    for p, ds in zip(paths, runs):
        a = {k: v for k, v in ds.attrs.items() if k not in PER_RUN}
        diff = [k for k in set(a) | set(ref) if k not in ("fvk_version", "Conventions", "title") and
                str(a.get(k)) != str(ref.get(k))]
        if diff:
            raise ValueError(f"{p} differs from {paths[0]} in {', '.join(sorted(diff))}: not one sweep")
        fields = lambda d: {v for v in merged_fields() if v in d}          # noqa: E731
        if fields(ds) != fields(runs[0]):
            odd = sorted(fields(ds) ^ fields(runs[0]))
            raise ValueError(f"{p} and {paths[0]} differ in their estimator fields ({', '.join(odd)}): runs of "
                             "different fvk versions are not one sweep (run the older ones again)")
        for k in ("n_modes", "n_samples"):        # kept once, over (n) and (t)
            if not np.array_equal(ds[k].values, runs[0][k].values):
                raise ValueError(f"{p} differs from {paths[0]} in {k}: not one sweep")
    seen = {}
    for p, ds in zip(paths, runs):
        key = (float(ds.attrs["g"]), int(ds.attrs["seed"]))
        if key in seen:
            raise ValueError(f"{p} and {seen[key]} are both the run of g = {key[0]:g}, seed {key[1]}: give each once")
        seen[key] = p
    _check_finite(paths, runs)
    gs = sorted({float(ds.attrs["g"]) for ds in runs})
    seeds = sorted({int(ds.attrs["seed"]) for ds in runs})
    if len(runs) != len(gs) * len(seeds):
        raise ValueError(f"{len(runs)} runs do not fill the grid of {len(gs)} g x {len(seeds)} seeds")
    return ref, gs, seeds


def merge_runs(paths):
    """Merge per-run NetCDF files into one dataset with dims (g, seed, ...).

    All runs must share every setting except g and seed (checked); run facts that
    differ (wall time, steps, ranks) become variables over (g, seed).
    """
    import xarray as xr

    if not paths:
        raise ValueError("no run files to merge")
    from fvk.io import open_input

    runs = []
    for p in paths:
        with open_input(p, "--runs", "run") as ds:
            runs.append(expand_run(ds.load()))
    ref, gs, seeds = _one_sweep(paths, runs)
    cv = [v for v in merged_fields() if v in runs[0]]
    pieces = []
    for ds in runs:
        d = ds[["S", "S_mode"] + cv].drop_vars(["g", "seed"], errors="ignore")    # scalar labels: the new dims
        d = d.expand_dims(g=[float(ds.attrs["g"])], seed=[int(ds.attrs["seed"])])
        for k in ("wall_time_s", "steps", "ranks"):
            d[k] = (("g", "seed"), np.array([[ds.attrs[k]]]))
        pieces.append(d)
    m = xr.combine_by_coords(pieces, combine_attrs="drop", data_vars="all", coords="minimal", compat="override",
                             join="exact")
    m["n_modes"] = runs[0]["n_modes"]
    m["n_samples"] = runs[0]["n_samples"]
    if "S_cross_mode" in runs[0] and len(seeds) >= 2:
        m["S_xfit"] = (("g", "seed", "n", "t"), _xfit_shells(runs, gs, seeds),
                       {"units": "1", "long_name": "per-seed S(t) with both internal controls tuned to the other seeds' "
                                                   "measured rate (fvk.sweep.analysis.poisson_xfit at t = 0, "
                                                   "internal_xfit at t > 0), per mode, then shell-averaged",
                        "comment": "unbiased: each seed's coefficients come from the other seeds alone"})
        if len(seeds) >= 3:
            m["S_xfit_loo"] = (("g", "seed", "n", "t"), _xfit_shells(runs, gs, seeds, leave_out=True),
                               {"units": "1", "long_name": "jackknife replica of the seed mean of S_xfit: the seed "
                                                           "left out, the others' S_xfit cross-fitted again without it",
                                "comment": "seed = the seed left out; fvk fit's errors of the S_xfit rates are the "
                                           "jackknife of these (each seed's coefficients come from the others, so "
                                           "a plain leave-one-out mean would keep the left-out seed in them)"})
    for v in ["S", "S_mode"] + cv:          # the run files' own names and attributes
        m[v].attrs = dict(runs[0][v].attrs)
    m["wall_time_s"].attrs = {"long_name": "wall time of the stepping loop", "units": "s"}
    m["steps"].attrs = {"long_name": "time steps taken", "units": "1"}
    m["ranks"].attrs = {"long_name": "MPI ranks of the run", "units": "1"}
    for c in ("g", "seed"):                 # as declared in RunConfig
        m[c].attrs = {"long_name": RunConfig.declared()[c].metadata["long_name"],
                      "units": RunConfig.declared()[c].metadata["units"]}
    for c in ("n", "t", "nx", "ny"):
        m[c].attrs = dict(runs[0][c].attrs)
    m["n_modes"].attrs = dict(runs[0]["n_modes"].attrs)
    m["n_samples"].attrs = dict(runs[0]["n_samples"].attrs)
    m.attrs.update(ref)
    m.attrs.update(provenance())
    m.attrs["title"] = "fvk sweep: merged structure factors"
    m.attrs["runs"] = json.dumps([str(p) for p in paths])
    enc = encoding(m)
    return m, enc


def xfit_modes(runs, modes):
    """Per-mode estimates with both internal controls tuned to the other seeds' measured rate, for the runs
    (one g, one per seed, in seed order) on the centred-grid modes ``modes`` (a boolean (2K+1, 2K+1) mask):
    (S(0) (seed, k) from :func:`analysis.poisson_xfit`, S(t) (seed, k, t) from :func:`analysis.internal_xfit`)."""
    r0 = runs[0]
    get = lambda v: np.array([r[v].values[modes] for r in runs])
    P, C, X = get("S_plain_mode"), get("S_cross_mode"), get("S_shadow_exact_mode")
    Pois, D = get("S_poisson_mode"), get("S_poisson_control_mode")
    k2 = (r0.nx.values[:, None] ** 2 + r0.ny.values[None, :] ** 2)[modes].astype(float)
    zero = {k: get(v) for k, v in zip(("P0", "X0"), ZERO_LAGS) if v in r0}
    S0 = analysis.poisson_xfit(Pois, D, X[..., 0])
    return S0, analysis.internal_xfit(P, C, Pois, r0.t.values, r0.shadow_rate.values[modes], k2, S0=S0, **zero)


def _xfit_shells(runs, gs, seeds, leave_out=False):
    """S_xfit (g, seed, n, t): :func:`xfit_modes` on every lattice mode, then the run files' shell average.
    ``leave_out``: instead, per seed s the mean over the other seeds of their S_xfit cross-fitted without s."""
    r0 = runs[0]
    a = r0.attrs
    lat = _lattice(a)
    on = np.isfinite(r0.S_plain_mode.values[..., 0])
    by = {(float(r.attrs["g"]), int(r.attrs["seed"])): r for r in runs}
    out = []
    def shells(group):
        _, est = xfit_modes(group, on)                                       # (seed, mode, t)
        full = np.full((len(group), r0.sizes["t"]) + on.shape, np.nan)
        full[:, :, on] = np.moveaxis(est, -1, 1)
        return np.moveaxis(lat.shell_average_centred(full), 1, -1)           # (seed, n, t)

    for g in gs:
        group = [by[(g, s)] for s in seeds]
        if leave_out:
            out.append(np.array([shells(group[:k] + group[k + 1:]).mean(axis=0) for k in range(len(group))]))
        else:
            out.append(shells(group))
    return np.array(out)
