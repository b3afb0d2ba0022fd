"""Two sweeps of one lattice and dt against each other, shell by shell: is the short one what the budget said?

    fvk paper compare --short results/paper_1h/gamma.nc --long results/paper/gamma.nc
                      [--config config/paper.yaml] [--measured results/cv_production]

For each g both fits have and each of Γ^stat and Γ^dyn over the shells n <= n_max/4:

* z = (short − long)/sqrt(err_short² + err_long²) per shell (the seeds' jackknife errors; the two sweeps must
  use disjoint seeds, so their noise is independent): with one integrator and dt their time-step biases
  cancel, so what z can show is the start's bias of the shorter run (and the window), beside the statistics;
  χ² = Σ z² against the shells' count (the shells are nearly independent), and the counts of |z| > 2 and > 3
  against Student's t with the fewer seeds' N − 1 degrees of freedom (z of two jackknife errors has fewer
  tails than that);
* the short sweep's relative error per shell against the budget's prediction for its setting
  (benchmarks/budget.py: sqrt(v/(N T)) for S(0), sqrt(v/(N (T − largest lag))) for Γ^dyn, v from
  ``--measured``, where it has the g): the median and range of measured/predicted over the shells.  Ten
  seeds give each jackknife error to about ± 24 % (1/sqrt(2 · 9)).
"""

from __future__ import annotations

import os

import numpy as np
import xarray as xr

from fvk.numerics.lattice import Lattice
from fvk.paper import PaperError
from fvk.paper import constants as budget
from fvk.run.configfile import read_yaml

RATES = (("gamma_stat", "S0", "Γstat"), ("gamma_dyn", "gamma_dyn", "Γdyn"))
#: the slow shells whose shift is printed
SLOW = 4


def compare(short, long, window):
    """Per g both have: {rate: (z per shell in the window, relative error of short, of long)}.  z uses the seeds'
    statistical errors alone: the fit-window systematic is common to both sweeps (one window rule on one lattice)
    and cancels in their difference, so adding it to both would hide real differences."""
    out = {}
    for g in short.g.values:
        if not np.any(np.isclose(long.g.values, g)):
            continue
        s, lg = short.sel(g=g), long.sel(g=float(long.g.values[np.isclose(long.g.values, g)][0]))
        w = window(s.n.values)
        res = {}
        for v, _, _ in RATES:
            a, b = s[v].values[w], lg[v].values[w]
            ea, eb = s[f"{v}_err"].values[w], lg[f"{v}_err"].values[w]
            res[v] = ((a - b) / np.hypot(ea, eb), ea / np.abs(a), eb / np.abs(b))
        out[float(g)] = (s.n.values[w], res)
    return out


def predicted_shift(p, pl, mc, starts, g, own=(False, False)):
    """Per rate (gamma_stat, gamma_dyn): the budget's start-bias difference short − long per shell of ``mc`` and its
    error: Γ^stat −(b_S(short) − b_S(long)) from the coupled starts of each sweep's start (``starts``: (short's,
    long's) studies; None where one lacks g), Γ^dyn the lags' modelled start bias (error 0) from each start's
    deficit |scale·S_SCE/S − 1|; ``own`` (short, long): whether that sweep's lags have their zero lags over their
    own t0 (the fits' lag_zero attribute)."""
    from fvk.studies.budget import lag_start_bias
    from fvk.studies.startbias import extended_start_bias

    ds = [budget.pair_at_g(s, g) for s in starts]
    if any(d is None for d in ds):
        return None
    out = {"gamma_stat": [], "gamma_dyn": []}
    for q, o, d in zip((p, pl), own, ds):
        tb, T = float(q["t_burn"]), float(q["t_total"]) - float(q["t_burn"])
        b0 = np.abs(budget.start_deficit(mc, budget.start_scales(q, [g])[g]))
        b, e, model = extended_start_bias(d, mc["n"], b0, mc["gamma"], tb, T, S=mc[("S0", "mean")])
        lag = budget.largest_lag(float(q["dt"]), float(q["t_total"]), tb, q.get("max_lag"))
        out["gamma_stat"].append((-(b + model), e))
        out["gamma_dyn"].append((lag_start_bias(b0, mc["gamma"], tb, T, lag,
                                                  mismatch=budget.mismatch(mc) if o else None), np.zeros(len(b))))
    return {k: (v[0][0] - v[1][0], np.hypot(v[0][1], v[1][1])) for k, v in out.items()}


def _predictions(a, p, pl, starts, g, n, n_max, own):
    """({rate: the budget's relative error per shell n}, the budget's start-bias shifts) of the short sweep at g, or
    ({}, None) without --config or a production file for g."""
    f = os.path.join(a.measured, f"g{g:g}.nc")
    if p is None or not os.path.exists(f):
        return {}, None
    mc = budget.measured_constants(f, n_max)
    sd = budget.pair_at_g(starts[0], g)
    if sd is not None:                    # S(0)'s constants as fvk paper budget pools them
        mc = budget.pool_s0_variance(mc, sd)[0]
    T = float(p["t_total"]) - float(p["t_burn"])
    lag = budget.largest_lag(float(p["dt"]), float(p["t_total"]), float(p["t_burn"]), p.get("max_lag"))
    N = int(p["seeds"]) if isinstance(p["seeds"], int) else len(p["seeds"])
    pred = {v: np.interp(n, mc["n"], np.sqrt(mc[(q, "xfit")] / (N * (T - (lag if q == "gamma_dyn" else 0)))))
            for v, q, _ in RATES}
    return pred, predicted_shift(p, pl, mc, starts, g, own)


def _rate_lines(short, long, g, n, r, pred, shift, window):
    """Print one g's comparison per rate; return the finite z of both rates."""
    allz = []
    for v, _, label in RATES:
        z, es, el = r[v]
        ok = np.isfinite(z)
        allz.extend(z[ok])
        line = (f"g = {g:g} {label}: z max |z| {np.max(np.abs(z[ok])):.2f} (shell {n[ok][np.argmax(np.abs(z[ok]))]:.3g}), "
                f"chi2 {np.sum(z[ok] ** 2):.1f} / {ok.sum()}, mean z {np.mean(z[ok]):+.2f}; relative error short "
                f"median {100 * np.median(es):.3f} % (max {100 * np.max(es):.3f}), long {100 * np.median(el):.3f} %")
        if v in pred:
            q = es / pred[v]
            line += f"; measured/budget {np.median(q):.2f} ({np.min(q):.2f}-{np.max(q):.2f})"
        print(line)
        if v in pred and shift is not None:
            rel = short.sel(g=g)[v].values / long.sel(g=g)[v].values - 1
            rel = rel[window(short.n.values)]
            err = np.hypot(es, el)
            b, be = shift[v]
            print("    short/long - 1 in %, measured ± err | the budget's start-bias prediction ± err: " + ", ".join(
                f"n = {n[i]:.3g}: {100 * rel[i]:+.2f} ± {100 * err[i]:.2f} | {100 * b[i]:+.2f} ± {100 * be[i]:.2f}"
                for i in range(SLOW)))
    return allz


def _totals(short, long, allz):
    from scipy.stats import t as student

    allz = np.asarray(allz)
    dof = min(int(short.attrs["seeds"]), int(long.attrs["seeds"])) - 1      # the fewer seeds' jackknife
    print(f"all: chi2 {np.sum(allz ** 2):.1f} / {len(allz)}, |z| > 2: {int(np.sum(np.abs(allz) > 2))}, "
          f"|z| > 3: {int(np.sum(np.abs(allz) > 3))} (expected for independent shells, Student's t with {dof} dof at "
          f"most: {2 * student.sf(2, dof) * len(allz):.1f} and {2 * student.sf(3, dof) * len(allz):.1f})")


def table(res) -> str:
    """Per g: χ² of z over the window's shells and the largest |z| for Γ^stat and Γ^dyn (statistical errors), and
    the short sweep's median relative errors."""
    rows = ["| g | Γ^stat: χ² over the shells, max \\|z\\| | Γ^dyn: χ² over the shells, max \\|z\\| | "
            "relative error of the short sweep, median (Γ^stat, Γ^dyn) |", "| --- | --- | --- | --- |"]
    for g, (n, r) in res.items():
        cells, med = [], []
        for v, _, _ in RATES:
            z, es, _ = r[v]
            ok = np.isfinite(z)
            cells.append(f"{np.sum(z[ok] ** 2):.1f} over {ok.sum()}, {np.max(np.abs(z[ok])):.2f}")
            med.append(f"{100 * np.median(es):.3f} %")
        rows.append(f"| {g:g} | {cells[0]} | {cells[1]} | {', '.join(med)} |")
    return "\n".join(rows)


def run(a) -> int:
    from fvk.io import open_input
    from fvk.paper import FITS

    short, long = open_input(a.short, "--short", FITS), open_input(a.long, "--long", FITS)
    K = int(short.attrs["K"])
    if int(long.attrs["K"]) != K:
        raise PaperError(f"the sweeps have K = {K} and {int(long.attrs['K'])}")
    n_max = float(Lattice(K).n_max)
    window = lambda n: n <= n_max / 4 * (1 + 1e-12)                 # noqa: E731
    p = pl = None
    starts = (None, None)
    if a.config:                                  # each sweep's own start's study
        p, pl = read_yaml(a.config), read_yaml(a.long_config)
        opened = lambda f: xr.open_dataset(f) if f and os.path.exists(f) else None          # noqa: E731
        starts = tuple(opened(a.start_bias_scaled if any(v != 1 for v in budget.start_scales(
            q, list(short.g.values)).values()) else a.start_bias) for q in (p, pl))
    if a.table:
        print(table(compare(short, long, window)))
        return 0
    own = tuple(d.attrs.get("lag_zero", "all t0") == "own t0" for d in (short, long))
    print(f"{a.short} ({int(short.attrs['seeds'])} seeds) against {a.long} ({int(long.attrs['seeds'])} seeds), "
          f"shells n <= n_max/4; the lags' zero lags over " + " and ".join("their own t0" if o else "all t0" for o in own))
    allz = []
    for g, (n, r) in compare(short, long, window).items():
        pred, shift = _predictions(a, p, pl, starts, g, n, n_max, own)
        allz += _rate_lines(short, long, g, n, r, pred, shift, window)
    _totals(short, long, allz)
    return 0
