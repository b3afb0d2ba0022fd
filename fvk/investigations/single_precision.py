"""Single against double precision on the production lattice and run (docs: investigations/single_precision):
config/paper.yaml's runs (K = 20, etd2, dt = 2.25e-6, T = 0.715, the internal controls) in `precision: single`,
against the same seeds' double runs.

The noise is drawn in float64 and rounded, so a single run sees the double run's noise: their difference per mode is
what the precision changes, to be compared with the seed-to-seed spread that the errors of the paper's result are made
of.  The double values are the committed per-mode values of config/paper.yaml's double runs
(docs/investigations/paper_cv_g{g}.nc, fvk paper cv --save; 30 seeds): the same estimators as fvk paper cv, Γ^dyn by
fvk.sweep.analysis.fit_decay.  Per shell n <= n_max/4 the table gives the largest |single − double| over the shell's
modes and the seeds run, in units of that mode's seed-to-seed standard deviation (over the 30 double seeds), and the
largest relative difference.
"""

from __future__ import annotations

import glob
import os

import numpy as np
import xarray as xr

from fvk.paper.cv import load
from fvk.sweep import analysis

QUANTITIES = ("S0_plain", "S0_poisson", "gamma_dyn_plain", "gamma_dyn_internal")


def measure(paths):
    """Per seed and mode: the estimators of S(0) and Γ^dyn that do not use other seeds (seed x mode)."""
    runs = load(paths)
    r0 = runs[0]
    if r0.attrs.get("precision") != "single":
        raise ValueError(f"{paths[0]}: precision {r0.attrs.get('precision')!r}, not single")
    nx, ny = np.meshgrid(r0.nx.values, r0.ny.values, indexing="ij")
    one = ((ny > 0) | ((ny == 0) & (nx > 0))) & np.isfinite(r0.S_plain_mode.values[..., 0])
    t = r0.t.values
    get = lambda v: np.array([r[v].values[one] for r in runs])        # noqa: E731  (seed, mode[, t])
    P, I = get("S_plain_mode"), get("S_internal_mode")
    values = {"S0_plain": P[..., 0], "S0_poisson": get("S_poisson_mode"),
              "gamma_dyn_plain": analysis.fit_decay(t, P), "gamma_dyn_internal": analysis.fit_decay(t, I)}
    ds = xr.Dataset({k: (("seed", "mode"), v, {"units": "1"}) for k, v in values.items()},
                    coords={"seed": [int(r.attrs["seed"]) for r in runs], "nx": ("mode", nx[one]),
                            "ny": ("mode", ny[one])})
    ds.attrs.update({k: r0.attrs[k] for k in ("K", "g", "integrator", "dt", "t_total", "t_burn", "n_max", "init",
                                              "precision")})
    ds.attrs["wall_time_s"] = [float(r.attrs["wall_time_s"]) for r in runs]
    ds.attrs["title"] = "fvk investigation: per-mode estimators of single-precision production runs"
    return ds


def table(single, double):
    """Rows per shell n <= n_max/4: (|n|, k modes, {q: (max |d|/σ, max |d|/|double|)})."""
    g = float(single.attrs["g"])
    if not np.isclose(float(double.attrs["g"]), g):
        raise ValueError(f"g = {g:g} against double runs of g = {float(double.attrs['g']):g}")
    for key in ("K", "integrator", "dt", "t_total", "t_burn", "init"):
        if str(single.attrs[key]) != str(double.attrs[key]):
            raise ValueError(f"{key}: single {single.attrs[key]} against double {double.attrs[key]}")
    seeds = [s for s in single.seed.values if s in double.seed.values]
    if not seeds:
        raise ValueError("no seed in both the single and the double runs")
    n = np.hypot(single.nx.values, single.ny.values)
    shells = np.unique(np.round(n, 9))
    shells = shells[shells <= float(single.attrs["n_max"]) / 4 + 1e-9]
    rows = []
    for s in shells:
        sel = np.isclose(n, s)
        out = {}
        for q in QUANTITIES:
            d = single[q].sel(seed=seeds).values[:, sel] - double[q].sel(seed=seeds).values[:, sel]
            sd = double[q].values[:, sel].std(axis=0, ddof=1)
            ref = double[q].sel(seed=seeds).values[:, sel]
            out[q] = (float(np.max(np.abs(d) / sd)), float(np.max(np.abs(d / ref))))
        rows.append((float(s), int(sel.sum()), out))
    return rows, seeds, double.sizes["seed"]


def render(rows, seeds, n_double, g):
    head = " | ".join(f"{q} \\|d\\|/σ, rel" for q in QUANTITIES)
    lines = [f"g = {g:g}: single − double on seeds {', '.join(map(str, seeds))} (σ: the seed-to-seed standard deviation "
             f"of the mode over {n_double} double seeds); per shell the largest over its modes and these seeds", "",
             f"| \\|n\\| | k | {head} |", "| --- | --- | " + " | ".join("---" for _ in QUANTITIES) + " |"]
    for s, k, out in rows:
        lines.append(f"| {s:.3f} | {k} | " + " | ".join(f"{a:.2g}, {r:.1e}" for a, r in (out[q] for q in QUANTITIES))
                     + " |")
    worst = {q: max(o[q][0] for _, _, o in rows) for q in QUANTITIES}
    lines += ["", "largest |d|/σ over the shells: " + ", ".join(f"{q} {w:.2g}" for q, w in worst.items())]
    return "\n".join(lines)


def previous(single, double, path):
    """Lines: the largest |d| over n <= n_max/4 against another version's single runs of the same seeds."""
    prev = xr.open_dataset(path)
    if not np.array_equal(prev.seed.values, single.seed.values):
        raise ValueError(f"--previous {path}: seeds {prev.seed.values.tolist()}, not {single.seed.values.tolist()}")
    n = np.hypot(single.nx.values, single.ny.values)
    w = n <= single.attrs["n_max"] / 4 * (1 + 1e-12)
    lines = [f"against {path} (same seeds), over the modes n <= n_max/4: largest |d|/σ, largest |d|/value"]
    for q in QUANTITIES:
        x, y = single[q].values[:, w], prev[q].values[:, w]
        sig = double[q].values.astype(float).std(0, ddof=1)[w]
        d = np.abs(x - y)
        lines.append(f"  {q}: {np.max(d / sig):.2g}, {np.max(d / np.abs(y)):.2g}")
    return "\n".join(lines)


def run(a) -> int:
    from fvk.io import write_dataset

    if a.runs:
        paths = sorted(glob.glob(a.runs))
        if not paths:
            raise ValueError(f"--runs {a.runs!r}: no files")
        single = measure(paths)
    else:
        single = xr.open_dataset(a.compact)
    g = float(single.attrs["g"])
    double = xr.open_dataset(a.double or os.path.join(a.dir, f"paper_cv_g{g:g}.nc"))
    if a.save:
        write_dataset(single, a.save, {})          # float64: the differences are ~1e-6 of the values
    rows, seeds, nd = table(single, double)
    print(render(rows, seeds, nd, g))
    print(f"wall time of the single runs (s): {', '.join(f'{w:.0f}' for w in np.atleast_1d(single.attrs['wall_time_s']))}")
    if a.previous:
        print(previous(single, double, a.previous))
    return 0
