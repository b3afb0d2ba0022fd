"""The start's bias of a sweep's S(0) estimators, measured by coupled starts on the sweep's own lattice.

A run from the sweep's start (``init: sce``, the Gaussian law at the lattice SCE S) is not stationary: the
slow shells start 25–30 % low at K = 20 and relax over ~1/(2Γ_1).  What a sweep's estimate of S(0) over the
window [t_burn, t_burn + T] keeps of it is its *start bias*, E[estimate] − S.  For the plain mean the
budget models it as a single exponential; the Poisson control (fvk.numerics.correlator.Poisson) adds the
telescoping term c_n (|ξ_end|² − |ξ_start|²)/N, which with fvk merge's coefficient β = S/S_SCE
(:func:`fvk.sweep.analysis.poisson_xfit`) cancels that exponential exactly; what is left depends on how far
the relaxation is from one exponential, and is measured here.

Two ensembles run on the same noise (each realisation's own seeded stream): A from the sweep's start, B
from a stationary state (the end of a trajectory that relaxed ``t_eq`` from the same start with other
noise; each round's B goes on from the previous round's end).  est_A − est_B has mean bias_A − bias_B =
bias_A (B is stationary), and small variance: the two trajectories feel the same noise, so only the start's
difference, which the dynamics forgets, separates them, and with the Poisson control their difference is
zero in the linear scene at the control's rate, path by path.  Per pair, block of ``block`` simulated time
and shell the study keeps the block means of |ξ|² (P) and of the Poisson control (D) of A and B, so the
bias of any window and coefficient follows without rerunning (:func:`window_bias`).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from fvk.numerics.lattice import Lattice
from fvk.run.config import ConfigError, RunConfig
from fvk.run.engine import Divergence, Ensemble
from fvk.studies.common import replicas, jackknife

__all__ = ["start_bias_study", "coupled_starts", "as_dataset", "StudyCache", "window_bias", "extended_start_bias",
           "budget_start_bias", "stationary_variance", "shell_index", "progress_path", "progress_files", "ESTIMATORS"]

#: the estimators of S(0) whose start bias :func:`window_bias` gives: name -> how β is set
ESTIMATORS = ("plain", "poisson", "xfit")


def _block_means(ens, prev):
    """(P, D) block means per realisation and independent mode since the cumulative sums ``prev``, and the
    new cumulative sums."""
    A, D, n = ens.poisson.result()
    cur = (A.copy(), D.copy(), n)
    if prev is None:
        return None, cur
    dn = n - prev[2]
    return ((A - prev[0]) / dn, (D - prev[1]) / dn), cur


def _shells(ens):
    """(shell matrix W, shells n, the shells' SCE S = the shadow's exact S(0)) of an ensemble's lattice."""
    W, n = ens.lat.shell_matrix(ens.sel)
    return W, n, W @ ens.shadow_exact([0.0])[0][ens.sel]


def _save_progress(path, sig, rounds_done, state, out):
    """The rounds done so far, atomically (fvk.io.atomic_write): what :func:`coupled_starts` resumes from."""
    from fvk.io import atomic_write

    arrays = {f"{k}_{i}": a for k, v in out.items() for i, a in enumerate(v)}

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, sig=np.array(sig), rounds_done=rounds_done, state=state, **arrays)

    atomic_write(path, write)


def _load_progress(path, sig):
    """(rounds done, B's state, per-round arrays) from ``path`` if it exists and is this study's, else None."""
    import os

    if not path or not os.path.exists(path):
        return None
    with np.load(path) as f:
        if str(f["sig"]) != sig:
            raise ConfigError("start_bias", f"{path} holds another study's rounds ({f['sig']}); remove it")
        done = int(f["rounds_done"])
        out = {k: [f[f"{k}_{i}"] for i in range(done)] for k in ("P_A", "P_B", "D_A", "D_B")}
        return done, f["state"].copy(), out


def _stationary_states(base, t_eq, seed, init, init_scale, progress, label):
    """R trajectories relaxed for t_eq from the start ``init``, on noise no pair uses (seed): the pairs' B states."""
    t0 = time.monotonic()
    eq = RunConfig(**base, t_total=t_eq, seed=seed, init=init, init_scale=init_scale,
                   control_variate="none").validate()
    R, dt = eq.realisations, eq.dt
    ens = Ensemble(eq, range(R))
    chunk, last = max(1, eq.n_steps // 20), time.monotonic()
    while ens.step < eq.n_steps:                 # in chunks, with progress (minutes at K = 20)
        ens.advance(min(chunk, eq.n_steps - ens.step))
        ens.check()
        if progress and (time.monotonic() - last > 30 or ens.step == eq.n_steps):
            last, el = time.monotonic(), time.monotonic() - t0
            print(f"  {label}: stationary states, t = {ens.step * dt:.3g} of {t_eq:g} "
                  f"({ens.step * R / el:.0f} realisation-steps/s, ETA {(eq.n_steps - ens.step) * el / ens.step:.0f} s)",
                  file=sys.stderr, flush=True)
    if progress:
        print(f"  {label}: {R} stationary states after t_eq = {t_eq:g} ({time.monotonic() - t0:.0f} s)",
              file=sys.stderr, flush=True)
    return ens.be.to_host(ens.xi).copy()


def _one_round(A, B, W, blocks, per_block, tick):
    """One round's block means of the pair (A from the start, B from the stationary states), projected on the
    shells by ``W``: {P_A, P_B, D_A, D_B: (R, block, shell)}; ``tick(block, steps)`` reports progress."""
    prev = {"A": None, "B": None}
    for e, key in ((A, "A"), (B, "B")):
        e.advance(0)
        _, prev[key] = _block_means(e, None)
    rows = {k: [] for k in ("P_A", "P_B", "D_A", "D_B")}
    for b in range(blocks):
        for e, key in ((A, "A"), (B, "B")):
            e.advance(per_block)
            e.check()
            (P, D), prev[key] = _block_means(e, prev[key])
            rows[f"P_{key}"].append(P @ W.T)
            rows[f"D_{key}"].append(D @ W.T)
        tick(b, 2 * per_block)
    return {k: np.moveaxis(np.array(v), 1, 0) for k, v in rows.items()}      # (block, R, n) -> pairs


def coupled_starts(K, g, dt, integrator, t_max, block, R, rounds, t_eq, seed=0, init="sce", scene="full",
                   progress=True, resume=None, init_scale=1.0):
    """Rounds of R coupled pairs (start ``init`` against stationary, one noise) at K, g, dt: a dict of
    per-(pair, block, shell) arrays P_A, P_B, D_A, D_B, the shells n, the block start times t, the shells'
    SCE S (the shadow's exact S(0)) and wall seconds.  ``scene`` "linear": the exact OU chain (the tests' oracle).
    ``init_scale``: the start's variance scale (RunConfig.init_scale) of A.
    ``resume``: a file where each finished round is saved (B's states and the rounds' arrays, atomically) and
    from which an interrupted study goes on, to the bit."""
    per_block = int(round(block / dt))
    blocks = int(round(t_max / block))
    if per_block < 1 or blocks < 1:
        raise ConfigError("start_bias", f"block {block:g} and t_max {t_max:g} need at least one step of dt {dt:g}")
    base = dict(K=K, g=g, dt=dt, integrator=integrator, realisations=R, t_burn=0.0, observables="static",
                scene=scene)
    sig = repr((K, g, dt, integrator, per_block, blocks, R, rounds, t_eq, seed, init, scene)
               + ((float(init_scale),) if init_scale != 1 else ()))
    label = f"start bias K={K} g={g:g}"
    t0 = time.monotonic()
    got = _load_progress(resume, sig)
    if got is not None:
        first, state, out = got
        if progress:
            print(f"  {label}: {first} of {rounds} rounds done, from {resume}", file=sys.stderr, flush=True)
    else:
        state = _stationary_states(base, t_eq, seed + rounds, init, init_scale, progress, label)
        first, out = 0, {k: [] for k in ("P_A", "P_B", "D_A", "D_B")}
        if resume:
            _save_progress(resume, sig, 0, state, out)
    round_cfg = lambda j: RunConfig(**base, t_total=blocks * per_block * dt, seed=seed + j, init=init,  # noqa: E731
                                    init_scale=init_scale, control_variate="sce", controls="internal").validate()
    W = n = S_sce = None
    steps_total, done, t_run = 2 * (rounds - first) * blocks * per_block, [0], time.monotonic()
    for j in range(first, rounds):
        def tick(b, steps):
            done[0] += steps
            if progress and ((b + 1) % 10 == 0 or b + 1 == blocks):
                rate = done[0] / (time.monotonic() - t_run)
                print(f"  {label}: round {j + 1}/{rounds}, block {b + 1}/{blocks} "
                      f"(t = {(b + 1) * per_block * dt:.3g} of {blocks * per_block * dt:.3g}), "
                      f"{rate * R:.0f} realisation-steps/s, ETA {(steps_total - done[0]) / rate:.0f} s",
                      file=sys.stderr, flush=True)
        cfg = round_cfg(j)
        A, B = Ensemble(cfg, range(R)), Ensemble(cfg, range(R))
        B.xi[...] = B.be.asarray(state)
        if W is None:
            W, n, S_sce = _shells(A)
        for k, v in _one_round(A, B, W, blocks, per_block, tick).items():
            out[k].append(v)
        state = B.be.to_host(B.xi).copy()
        if resume:
            _save_progress(resume, sig, j + 1, state, out)
    if W is None:                                   # every round came from the resume file
        W, n, S_sce = _shells(Ensemble(round_cfg(0), range(R)))
    res = {k: np.concatenate(v, axis=0) for k, v in out.items()}
    res.update(n=n, t=np.arange(blocks) * per_block * dt, S_sce=S_sce, block=per_block * dt,
               wall_s=time.monotonic() - t0)
    return res


def _coefficient(ds, estimator, S):
    """(S, β) of ``estimator`` for a study ``ds`` (one g): S per shell (default: the B runs' Poisson mean) and the
    Poisson control's coefficient, 0 (plain), 1 (poisson) or S/S_SCE (xfit)."""
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {ESTIMATORS}, not {estimator!r}")
    if S is None:
        S = (ds["P_B"].values + ds["D_B"].values).mean(axis=(0, 1))
    S = np.asarray(S, float)
    return S, {"plain": 0.0, "poisson": 1.0, "xfit": S / ds["S_sce"].values}[estimator]


def shell_index(ds, n):
    """Indices into ds.n of the shells ``n`` (ValueError if the study lacks one)."""
    n, shells = np.asarray(n, float), ds.n.values
    on = np.argmin(np.abs(shells[None, :] - n[:, None]), axis=1) if n.size else np.zeros(0, int)
    if np.any(np.abs(shells[on] - n) > 1e-6):
        raise ValueError("the start-bias study lacks some of the shells asked for")
    return on


class StudyCache:
    """What the error budget's search asks of one study and one set of shells many times: each window's
    :func:`window_bias` (``windows``, keyed by its blocks, estimator and S) and the study's lattice (``lattice``:
    block length, length t_max, the asked shells' indices, the study's shells) for :func:`extended_start_bias`."""

    def __init__(self):
        self.windows = {}
        self.lattice = None


def window_bias(ds, t_burn, t_meas, estimator="xfit", S=None, cache=None):
    """Relative start bias per shell of ``estimator`` over the window [t_burn, t_burn + t_meas] (rounded to the
    study's blocks) and its jackknife error over the pairs: (bias, err), arrays over ds.n.

    ``estimator``: "plain" (the mean of |ξ|²), "poisson" (β = 1: the run files' S_poisson) or "xfit" (β =
    S/S_SCE: fvk merge's S_xfit).  ``S``: the stationary S per shell (default: the B runs' Poisson mean).
    ``cache``: a :class:`StudyCache` that keeps each window's result (a search asks for one window of blocks many
    times); one cache serves one study and one set of shells."""
    blk = float(ds.attrs["block"])
    i0 = int(round(t_burn / blk))
    i1 = i0 + max(1, int(round(t_meas / blk)))
    if i1 > ds.sizes["block"]:
        raise ValueError(f"window [{t_burn:g}, {t_burn + t_meas:g}] runs past the study's {ds.sizes['block'] * blk:g}")
    key = (i0, i1, estimator, None if S is None else np.asarray(S, float).tobytes())
    if cache is not None and key in cache.windows:
        return tuple(x.copy() for x in cache.windows[key])
    S, beta = _coefficient(ds, estimator, S)
    w = slice(i0, i1)
    PA, PB, DA, DB = (ds.variables[k].data[:, w].mean(axis=1) for k in ("P_A", "P_B", "D_A", "D_B"))   # (pair, n)
    d = (PA - PB + beta * (DA - DB)) / S
    out = jackknife(np.array(replicas(d)))
    if cache is not None:
        cache.windows[key] = tuple(np.array(x, copy=True) for x in out)
    return out


def stationary_variance(ds, estimator="xfit", S=None):
    """(v, dof) per shell of ds.n: the variance constant of ``estimator``'s S(0) from the study's stationary
    trajectories — each pair's B run over the study's whole length t_max, relative to S: v = t_max Var(est/S) over
    the pairs (the budget's v, fvk.studies.budget: relative variance × measured time), with pairs − 1 degrees of
    freedom.  The B runs are stationary K = 20 runs at the sweep's dt with its estimators, so they measure the same
    constant as the production runs' seed-to-seed variance, on other noise.  (A later round's B goes on from the
    earlier one's end: its window is correlated with that one's over a relaxation time, so the dof are an upper
    bound.)  ``estimator``, ``S``: as :func:`window_bias`."""
    S, beta = _coefficient(ds, estimator, S)
    est = (ds["P_B"].values.mean(axis=1) + beta * ds["D_B"].values.mean(axis=1)) / S      # (pair, n)
    P = est.shape[0]
    t_max = ds.sizes["block"] * float(ds.attrs["block"])
    return np.var(est, axis=0, ddof=1) * t_max, P - 1


def extended_start_bias(ds, n, b0, gamma, t_burn, t_meas, estimator="xfit", S=None, cache=None):
    """(measured, err, modelled) per shell ``n``: the start bias of ``estimator`` over [t_burn, t_burn + t_meas] is
    measured + modelled ± err (signed, relative), from the study ``ds`` (one g) on the shells ``n`` it has.

    A window past the study's end t_max is the measured one up to t_max, weighted by its share of the window,
    plus the plain estimator's modelled deficit after t_max (−``b0`` e^{−2Γ t} of :func:`fvk.studies.budget.
    burnin_bias`, which the Poisson controls would mostly cancel: an over-estimate of its size).  A window
    starting at or after t_max is modelled alone (error 0)."""
    from fvk.studies.budget import burnin_bias

    n = np.asarray(n, float)
    lattice = None if cache is None else cache.lattice
    if lattice is None:                                 # what does not change between calls on one study
        blk = float(ds.attrs["block"])
        lattice = (blk, ds.sizes["block"] * blk, shell_index(ds, n), ds.n.values)
        if cache is not None:
            cache.lattice = lattice
    blk, t_max, on, shells = lattice
    zero = np.zeros(len(n))
    if t_burn > t_max - blk:
        return zero, zero, -burnin_bias(b0, gamma, t_burn, t_meas)
    S = None if S is None else np.interp(shells, n, S)
    inside = min(t_meas, t_max - t_burn)
    b, e = window_bias(ds, t_burn, inside, estimator, S, cache=cache)
    rest = t_meas - inside
    model = -burnin_bias(b0, gamma, t_max, rest) * rest / t_meas if rest > 0 else zero
    return b[on] * inside / t_meas, e[on] * inside / t_meas, model


def budget_start_bias(ds, n, b0, gamma, estimator="xfit", S=None, conservative=True):
    """The start bias per shell ``n`` as the error budget takes it: a function (t_burn, t_meas) -> (|measured| (+ 2σ
    if ``conservative``) + |modelled| of :func:`extended_start_bias` (the two never cancel), the start's variance
    per run): the start is random, and what a run keeps of it adds to the stationary variance v/T.  Its size is the
    pairs' spread, err² × pairs (which also holds the stationary run's own window noise: an over-estimate)."""
    P = ds.sizes["pair"]
    cache = StudyCache()

    def bias(t_burn, t_meas):
        b, e, model = extended_start_bias(ds, n, b0, gamma, t_burn, t_meas, estimator, S, cache=cache)
        return np.abs(b) + (2 * e if conservative else 0.0) + np.abs(model), e**2 * P

    return bias


def as_dataset(r, g):
    """:func:`coupled_starts`' result for one g as an xarray Dataset over (pair, block, n)."""
    import xarray as xr

    ds = xr.Dataset(coords={"g": float(g), "pair": np.arange(r["P_A"].shape[0]), "block": np.arange(len(r["t"])),
                            "n": r["n"]})
    ds = ds.assign_coords(t=("block", r["t"], {"long_name": "block start time after the start"}))
    for k, what in (("P", "block mean of |xi_n|^2"), ("D", "block mean of the Poisson control (c_n at the SCE rate)")):
        for s, who in (("A", "from the start"), ("B", "from a stationary state, on the same noise")):
            ds[f"{k}_{s}"] = (("pair", "block", "n"), r[f"{k}_{s}"], {"long_name": f"{what}, {who}, shell mean"})
    ds["S_sce"] = (("n",), r["S_sce"], {"long_name": "the SCE S(0) = n^2/(2 Gamma_SCE), shell mean"})
    ds["wall_s"] = ((), r["wall_s"], {"units": "s"})
    ds.attrs["block"] = r["block"]
    return ds


def progress_path(resume, g):
    """The file where g's finished rounds are saved, for the path prefix ``resume``."""
    return f"{resume}.g{float(g):g}.npz"


def progress_files(resume):
    """The progress files that exist for the path prefix ``resume``."""
    import glob

    return glob.glob(glob.escape(resume) + ".g*.npz")


def start_bias_study(spec, progress=True, resume=None):
    """The start_bias section of a studies config (K, g list, dt, integrator, t_max, block, realisations,
    rounds, t_eq, seed, init, init_scale, shells: the shells n <= shells x n_max kept): an xarray Dataset over (g, pair,
    block, n).  ``resume``: a path prefix; each g's finished rounds are saved to :func:`progress_path` and an
    interrupted study goes on from them (:func:`coupled_starts`); ``fvk study`` removes them once its output is
    written."""
    import xarray as xr

    K, dt, integrator = int(spec["K"]), float(spec["dt"]), spec.get("integrator", "etd2")
    R, rounds = int(spec["realisations"]), int(spec.get("rounds", 1))
    out = []
    for g in spec["g"]:
        g = float(g)
        try:
            r = coupled_starts(K, g, dt, integrator, float(spec["t_max"]), float(spec["block"]), R, rounds,
                               float(spec["t_eq"]), seed=int(spec.get("seed", 0)), init=spec.get("init", "sce"),
                               progress=progress, resume=progress_path(resume, g) if resume else None,
                               init_scale=float(spec.get("init_scale", 1.0)))
        except Divergence as e:
            raise ConfigError("start_bias", f"g = {g:g}: {e}") from None
        ds = as_dataset(r, g)
        keep = ds.n.values <= float(spec.get("shells", 1.0)) * Lattice(K).n_max * (1 + 1e-12)
        out.append(ds.isel(n=keep).expand_dims("g"))
    res = xr.concat(out, "g")
    res.attrs.update({"title": "fvk study: the start's bias by coupled starts", "K": K, "dt": dt,
                      "integrator": integrator, "realisations": R, "rounds": rounds, "t_max": float(spec["t_max"]),
                      "t_eq": float(spec["t_eq"]), "seed": int(spec.get("seed", 0)), "init": spec.get("init", "sce"),
                      "init_scale": float(spec.get("init_scale", 1.0)),
                      "block": float(out[0].attrs["block"]), "shells": float(spec.get("shells", 1.0)),
                      "method": "A from the start, B stationary, one noise (fvk/studies/startbias.py)"})
    return res
