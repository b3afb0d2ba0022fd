"""The estimators of S_n(t): one home for how the correlator's sums become the estimates a run file holds.

* :func:`result_columns` — the correlator's result columns (plain, shadow, cross, own-t0 zero lags), which the
  engine fills and :func:`form_estimates` reads; :func:`correlator_bytes` — the memory they take;
* :func:`form_estimates` — the plain, shadow (external control), Poisson and internal estimates from the summed
  columns (the driver calls it once the ranks' sums are gathered);
* :func:`shadow_exact` — the shadow's exact S, |n|²/(2Γ) e^{−Γt}, for the engine and for re-made slim files;
* :data:`RUN_VARIABLES` — the run file's estimator fields, their meanings and what ``fvk slim`` does with each;
  :func:`slim_run` and :func:`expand_run` — the slim run file and its expansion (the fields it re-makes formed by
  the same :func:`fvk.numerics.correlator.internal_estimate` and :func:`shadow_exact` as the run's own);
* :func:`run_dataset` — the run file itself: S and every field of :data:`RUN_VARIABLES` a run made, per shell and
  per mode, with the run's configuration and facts as attributes.

The cross-fitted estimate ``S_xfit`` of a merged sweep (its controls tuned to the other seeds) is
:func:`fvk.sweep.merge.xfit_modes`; the formulas are docs/methods/model.md §13.  A new output variable is one
:class:`RunVariable` here plus where :func:`form_estimates` makes it.
"""

from __future__ import annotations

import json
from typing import NamedTuple

import numpy as np

from fvk.numerics.correlator import internal_estimate


class RunVariable(NamedTuple):
    """An estimator field a run writes beside S: the shell average ``name`` and the per-mode ``name_mode``."""
    name: str
    long_name: str
    lags: bool = True           # over t (S_n(t)); False: static, S_n(0) only
    merged: bool = True         # fvk merge carries its shell average over (g, seed)
    slim: str = "kept"          # its per-mode field in a slim run file (fvk slim): "kept" (float32, the
                                # ny >= 0 half), "remade" (dropped, :func:`expand_run` re-makes it),
                                # "dropped" (its shell average stays), "full" (kept as it is)


#: every estimator field of a run with a control variate, in the order run files carry them: the one
#: list that io (writing), merge, slim/expand and publish iterate over.  A run writes those of them that
#: its estimators produce (S_cross, S_plain_zero, S_cross_zero and S_internal: dynamic runs only).
RUN_VARIABLES = (
    RunVariable("S_plain", "plain estimate Re<xi_n(t0) xi_-n(t0+t)> (no control variate)"),
    RunVariable("S_shadow", "measured S of the shadow OU process zeta (same noise, rate shadow_rate)", slim="dropped"),
    RunVariable("S_shadow_exact", "exact S of the shadow: |n|^2/(2 shadow_rate) exp(-shadow_rate t)", slim="remade"),
    RunVariable("S_cross", "cross correlation Re<xi_n(t0) conj zeta_n(t0+t)> of the simulation and the shadow"),
    RunVariable("S_plain_zero", "zero lag <|xi_n(t0)|^2> over the lag's own t0 (those whose pairs S_plain(t) sums)"),
    RunVariable("S_cross_zero", "equal-time Re<xi_n(t0) conj zeta_n(t0)> over the lag's own t0"),
    RunVariable("S_internal", "internal control-variate estimate S_plain - (S_cross - e S_cross_zero) + e (S_poisson - "
                              "S_plain_zero), e = exp(-shadow_rate t)", slim="remade"),
    RunVariable("S_poisson", "Poisson-equation estimate of S(0) (internal control variate at c = 1/(1 - "
                             "exp(-2 shadow_rate dt)))", lags=False, slim="full"),
    RunVariable("S_poisson_control", "the Poisson estimator's mean-zero control D: S_poisson = S_plain(0) + D over "
                                     "its samples", lags=False, slim="full"),
)
#: the per-mode own-t0 zero lags (the lag control's normalisation), absent from run files of older fvk
ZERO_LAGS = ("S_plain_zero_mode", "S_cross_zero_mode")


def merged_fields():
    """Shell-averaged estimator fields that the merge carries beside S (:data:`RUN_VARIABLES`, same names)."""
    return tuple(v.name for v in RUN_VARIABLES if v.merged)


def slim_modes(kind):
    """Per-mode fields of :data:`RUN_VARIABLES` whose slim-file treatment is ``kind``."""
    return tuple(v.name + "_mode" for v in RUN_VARIABLES if v.slim == kind)


# ---------------------------------------------------------------------------------------------- the columns
def result_columns(m: int, external: bool, lag_control: bool) -> dict:
    """The correlator's result columns, each the ``m`` independent modes: ``plain`` (ξ's auto-correlation),
    ``shadow`` (the shadow's, with the external control), and with the lag control ``cross`` (Re<ξ(t0) conj
    ζ(t0 + t)>), ``plain_zero`` and ``cross_zero`` (each lag's zero lags over its own t0)."""
    autos = (2 if external else 1) * m
    cols = {"plain": slice(0, m)}
    if external:
        cols["shadow"] = slice(m, 2 * m)
    if lag_control:
        cols["cross"] = slice(autos, autos + m)
        cols["plain_zero"] = slice(autos + m, autos + 2 * m)
        cols["cross_zero"] = slice(autos + 2 * m, autos + 3 * m)
    return cols


def correlator_bytes(compact: int, cv: bool, external: bool, dynamic: bool, levels: int, p: int, real_bytes: int):
    """Bytes one realisation's correlator holds for ``compact`` modes a layout: the history of samples (``real_bytes``
    each) and the float64 lag sums of every column of :func:`result_columns` (the static accumulator's sums
    without lags)."""
    autos = 2 if external else 1
    if not dynamic:
        return 16 * 2 * compact * autos
    history = 2 * compact * (2 if cv else 1)                     # real values per sample
    sums = 2 * compact * (autos + (3 if cv else 0))              # per lag (+ the cross and own-t0 sums)
    return real_bytes * history * sum(p + max(1, 64 >> k) for k in range(levels)) + 8 * sums * levels * p


# ---------------------------------------------------------------------------------------------- the estimates
def shadow_exact(variance, rate, t, lag_axis=0):
    """The shadow's exact S at lag times ``t``: its stationary variance |n|²/(2Γ) times e^{−Γt}, per mode (``rate``
    Γ); the lags on ``lag_axis`` (0: first, as the engine's compact arrays; -1: last, as a run file's fields)."""
    t = np.asarray(t, float)
    if lag_axis == 0:
        return variance[None] * np.exp(-rate[None] * t[:, None, None])
    return variance[..., None] * np.exp(-rate[..., None] * t)


def form_estimates(S_sel, cols, compact, exact, rate, t, poisson):
    """(S, extra) from the summed columns ``S_sel`` (lags, columns; already divided by the samples): ``compact``
    maps the independent modes to the compact layout, ``exact`` is the shadow's exact S, ``rate`` its rate,
    ``poisson`` the Poisson sums (A, D, samples).  ``S`` is the run's best estimate: the internal one for a
    dynamic run (S_poisson at t = 0), else the shadow's external control; ``extra`` holds the RUN_VARIABLES made."""
    S_plain = compact(S_sel[:, cols["plain"]])
    extra = {"S_plain": S_plain, "S_shadow_exact": exact, "shadow_rate": rate}
    if "shadow" in cols:
        # the external control with beta = 1: S = S^xi - (S^zeta - E S^zeta), E S^zeta exact for any dt
        extra["S_shadow"] = S_shadow = compact(S_sel[:, cols["shadow"]])
        S = (S_plain - S_shadow) + exact         # difference of the correlated estimates first
    else:
        S = S_plain.copy()
    A, D, npois = poisson                        # the Poisson estimate of S(0): (A + D)/n
    P_ctrl, P_est = compact((D / npois)[None])[0], compact(((A + D) / npois)[None])[0]
    S[0] = P_est                                 # t = 0: the Poisson estimate (the better of the two)
    extra.update({"S_poisson": P_est, "S_poisson_control": P_ctrl})
    if "cross" in cols:                          # dynamic: the internal (lag) control
        X = compact(S_sel[:, cols["cross"]])     # Re<ξ(t0) conj ζ(t0 + t)>
        decay = np.exp(-rate[None] * t[:, None, None])
        P0, X0 = compact(S_sel[:, cols["plain_zero"]]), compact(S_sel[:, cols["cross_zero"]])
        extra.update({"S_cross": X, "S_plain_zero": P0, "S_cross_zero": X0})
        extra["S_internal"] = S = internal_estimate(S_plain, X, P_est, decay, P0, X0)
    return S, extra


# ---------------------------------------------------------------------------------------------- slim files
#: the shell averages a slim file of format 2 leaves out: each is the shell average of a per-mode field the file
#: keeps or :func:`expand_run` re-makes (S of S_internal_mode); S_shadow's shells stay (its per-mode field is
#: dropped), so do the static ones
RESHELLED = ("S",) + tuple(v.name for v in RUN_VARIABLES if v.lags and v.slim in ("kept", "remade"))
#: of those, the ones whose per-mode field :func:`expand_run` re-makes for any run with the internal controls
_REMADE_SHELLS = ("S",) + tuple(v.name for v in RUN_VARIABLES if v.slim == "remade")


def slim_run(ds):
    """The run file ``ds`` without what can be re-made: with the internal controls, S_plain_mode, S_cross_mode and
    the own-t0 zero lags in float32 on the ny >= 0 half (S is even in n), the other per-mode fields dropped
    (S_shadow_mode included) and the shell averages of :data:`RESHELLED` too (format 2: ``slim = 2``; they are
    the kept fields' averages); without them S_mode alone and the shells as they are (format 1).  ~1/10 of the full
    file at K = 20, 2.8 MB at K = 28 where format 1 took 3.8: small enough to commit per run, so that a sweep longer
    than one session accumulates from what is committed.  Returns (dataset, encoding)."""
    from fvk.io import encoding

    internal = "S_cross_mode" in ds            # else (no control variate, or static): S_mode is kept itself
    keep = tuple(v for v in slim_modes("kept") if v in ds) if internal else ("S_mode",)   # (older runs: fewer)
    shells = tuple(v for v in RESHELLED if v in _REMADE_SHELLS or v + "_mode" in keep) if internal else ()
    drop = ("S_mode",) + slim_modes("remade") + slim_modes("dropped") + shells
    out = ds.drop_vars([v for v in drop if v in ds and v not in keep])
    half = out["ny"] >= 0
    for v in keep:
        out[v] = out[v].where(half)
    out.attrs = {**ds.attrs, "slim": 2 if internal else 1}
    enc = encoding(out)
    for v in keep + tuple(x for x in out.data_vars if x.startswith("S") and "nx" not in out[x].dims):
        enc[v] = {**enc[v], "dtype": "float32"}
    return out, enc


def _reshell(ds):
    """The shell averages of :data:`RESHELLED` re-made from the expanded per-mode fields (format 2)."""
    from fvk.numerics.lattice import Lattice

    a = ds.attrs
    lat = Lattice(int(a["K"]), cutoff=a.get("cutoff", "square"),
                  n_max=float(a["n_max"]) if a.get("cutoff") == "disk" else None)
    for v in RESHELLED:
        if v in ds:                            # kept (a field this run's fvk had no per-mode form of)
            continue
        mode = ds["S_internal_mode" if v == "S" else v + "_mode"]
        shell = lat.shell_average_centred(np.nan_to_num(np.moveaxis(mode.values, -1, 0)))    # (t, n)
        ds[v] = (("n", "t"), shell.T, {"units": "1", "long_name": f"shell average of {mode.name} (re-made)"})


def expand_run(ds):
    """A slim run file with the per-mode fields the merge and fits use re-made: the ny < 0 half by
    S_{−n} = S_n; S_shadow_exact_mode from shadow_rate (:func:`shadow_exact`); S_mode = S_internal_mode by the
    run's own formula (:func:`form_estimates`; S_poisson at t = 0); in format 2 the shells of :data:`RESHELLED`
    as those fields' shell averages.  A full run file is returned unchanged."""
    if not int(ds.attrs.get("slim", 0)):
        return ds
    ds = ds.copy()
    for v in (slim_modes("kept") if "S_cross_mode" in ds else ("S_mode",)):
        if v not in ds:                          # a run file of an older fvk (no S_plain_zero)
            continue
        a = ds[v].values.astype(float)
        flip = a[::-1, ::-1]                     # (nx, ny) -> (-nx, -ny) on the centred grid
        ds[v] = (ds[v].dims, np.where(np.isnan(a), flip, a), ds[v].attrs)
    if "S_cross_mode" not in ds:
        return ds
    t = ds.t.values
    rate = ds.shadow_rate.values
    k2 = ds.nx.values[:, None] ** 2 + ds.ny.values[None, :] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        exact = shadow_exact(k2 / (2 * rate), rate, t, lag_axis=-1)
    lags_first = lambda a: np.moveaxis(a, -1, 0)                      # noqa: E731
    zero = [lags_first(ds[v].values) if v in ds else None for v in ZERO_LAGS]
    S = np.moveaxis(internal_estimate(lags_first(ds["S_plain_mode"].values), lags_first(ds["S_cross_mode"].values),
                                      ds["S_poisson_mode"].values, lags_first(np.exp(-rate[..., None] * t)), *zero),
                    0, -1)
    dims = ds["S_plain_mode"].dims
    ds["S_shadow_exact_mode"] = (dims, exact, {"units": "1", "long_name": "per-mode exact S of the shadow (re-made)"})
    ds["S_mode"] = (dims, S, {"units": "1", "long_name": "per-mode S_internal (re-made from the slim run file)"})
    ds["S_internal_mode"] = ds["S_mode"]
    if int(ds.attrs["slim"]) >= 2:
        _reshell(ds)
    return ds


# ---------------------------------------------------------------------------------------------- the run file
def run_dataset(lat, t, S_compact, counts, cfg, meta: dict, extra: dict | None = None):
    """Dataset of one run.

    Parameters
    ----------
    lat : Lattice
    t : ndarray, shape (Q,)           lag times, t[0] = 0
    S_compact : ndarray, shape (Q, 2K+1, K+1)   S_n(t), compact layout
    counts : ndarray, shape (Q,)      samples (t0 values) per realisation behind each lag
    cfg : RunConfig
    meta : dict                       run facts (steps, wall time, ranks, ...)
    extra : dict, optional            with a control variate: the compact fields of :data:`RUN_VARIABLES`
                                      the run has ((Q, 2K+1, K+1), static ones (2K+1, K+1)) and
                                      shadow_rate (2K+1, K+1); ``S_compact`` is then the best estimate

    Names (the same in run and merged files): ``S`` is the shell average S(n, t), ``S_mode`` the
    per-mode S_n(t) on (nx, ny); likewise ``S_plain``/``S_plain_mode`` and the shadow's fields.
    """
    import xarray as xr

    from fvk.io import encoding

    K = lat.K
    r = lat.centred_coords()
    def per_mode(compact):
        """(centred (..., 2K+1, 2K+1) with NaN off the lattice, shell average (..., n_sh)) of a compact field."""
        c = np.where(lat.mask, compact, np.nan)
        full = lat.to_centred(c, hermitian=False)
        full[..., K, K] = np.nan
        return full, lat.shell_average(np.nan_to_num(c))

    S_full, S_shell = per_mode(S_compact)                    # (Q, 2K+1, 2K+1), (Q, n_sh)
    n, _, n_modes = lat.shells()
    S_name = "dynamic structure factor Re<xi_n(t0) xi_-n(t0+t)>"
    ds = xr.Dataset(
        {
            "S": (("n", "t"), S_shell.T, {"long_name": "shell average over modes of equal |n| of the " + S_name,
                                           "units": "1", "comment": "t = 0 is the static structure factor"}),
            "S_mode": (("nx", "ny", "t"), np.moveaxis(S_full, 0, -1),
                       {"long_name": "per-mode " + S_name, "units": "1",
                        "comment": "t = 0 is the static structure factor S_n(0); NaN off the lattice"}),
            "n_modes": (("n",), n_modes, {"long_name": "lattice modes in the shell (both of each +-n pair)",
                                          "units": "1"}),
            "n_samples": (("t",), np.asarray(counts, np.int64),
                          {"long_name": "time origins t0 averaged per realisation at this lag", "units": "1"}),
        },
        coords={
            "nx": ("nx", r, {"long_name": "wavevector component n_x", "units": "1"}),
            "ny": ("ny", r, {"long_name": "wavevector component n_y", "units": "1"}),
            "t": ("t", np.asarray(t, float), {"long_name": "lag time", "units": "1",
                                               "comment": "dimensionless time of docs/methods/model.md"}),
            "n": ("n", n, {"long_name": "wavevector magnitude |n|", "units": "1"}),
        },
    )
    if extra:
        _add_estimator_fields(ds, extra, per_mode)
    ds.attrs.update(_run_attrs(cfg, lat, meta))
    return _label(ds, cfg), encoding(ds)


def _label(ds, cfg):
    """g and seed as scalar coordinates (beside the attributes), so that a run file says which run it is to xarray:
    ``xr.open_mfdataset(paths, preprocess=lambda d: d.expand_dims(["g", "seed"]))`` labels S(g, seed, n, t)."""
    meta = cfg.declared()                        # the run's own declaration (RunConfig)
    return ds.assign_coords({k: ((), v, {"long_name": meta[k].metadata["long_name"], "units": meta[k].metadata["units"]})
                             for k, v in (("g", float(cfg.g)), ("seed", int(cfg.seed)))})


def _add_estimator_fields(ds, extra, per_mode):
    """The fields of :data:`RUN_VARIABLES` that ``extra`` holds (shell average and per mode) and the shadow's
    rate; S's long name says which estimate it is."""
    cv = (", internal control-variate estimate S_internal (dynamic runs; S_poisson at t = 0)" if "S_internal" in extra
          else ", Poisson estimate S_poisson")
    ds["S"].attrs["long_name"] += cv
    ds["S_mode"].attrs["long_name"] += cv
    for v in RUN_VARIABLES:
        if v.name not in extra:           # S_cross, S_internal: dynamic runs only
            continue
        full, shell = per_mode(extra[v.name])
        if v.lags:
            shell, full, dims = shell.T, np.moveaxis(full, 0, -1), ("t",)
        else:
            dims = ()
        ds[v.name] = (("n",) + dims, shell, {"long_name": "shell average of the " + v.long_name, "units": "1"})
        ds[v.name + "_mode"] = (("nx", "ny") + dims, full, {"long_name": "per-mode " + v.long_name, "units": "1"})
    rate = per_mode(extra["shadow_rate"])[0]
    ds["shadow_rate"] = (("nx", "ny"), rate, {"long_name": "decay rate of the shadow OU process", "units": "1"})


def _run_attrs(cfg, lat, meta):
    """A run file's attributes: provenance, the configuration (as JSON and every recorded option under its
    own name, with the values the lattice resolved: n_max its radius, K*sqrt(2) for the square; grid_M the
    grid used) and the run facts ``meta``."""
    from fvk.io import attr_value, provenance

    attrs = provenance()
    attrs["title"] = "fvk run: dynamic structure factor of a randomly driven thin sheet"
    attrs["config"] = json.dumps(cfg.as_dict(), sort_keys=True)
    for k, v in {**cfg.as_dict(), "n_max": float(lat.n_max), "grid_M": int(lat.M)}.items():
        attrs[k] = attr_value(v)
    for k, v in meta.items():
        attrs[k] = attr_value(v)
    return attrs
