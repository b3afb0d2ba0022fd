"""What every study shares: coupled noise, the per-shell observables with jackknife replicas,
timing.  A study module builds on these and returns an xarray Dataset (fvk.io writes it)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from fvk.numerics.integrators import ou_coefficients
from fvk.numerics.noise import NoiseSource
from fvk.run.engine import Ensemble
from fvk.sweep.analysis import fit_decay, jackknife_error

__all__ = ["CoupledNoise", "OBSERVABLES", "representative_shells", "observables", "replicas", "jackknife", "measured",
           "interleaved", "step_cost", "step_costs"]

#: the observables every study reports per shell
OBSERVABLES = ("S0", "gamma_dyn", "gamma_stat")


class CoupledNoise:
    """Standard normals for steps of ``factor`` × ``dt_fine``, built from the fine steps' noise.

    With E = e^{−λ dt_f} and σ_f² = n² (1 − E²)/(2λ), the exact OU noise of one coarse step is
    Σ_j E^{f−1−j} σ_f Z_j and has variance σ_c² = n² (1 − E^{2f})/(2λ): dividing by σ_c gives a
    standard normal, the one the coarse run's integrator expects.  λ is the run's exactly
    integrated rate (g n^4, or the SCE Γ for "sce" schemes), so the coupling is exact for each.
    """

    def __init__(self, lattice, seed, indices, lam, dt_fine, factor):
        self.src = NoiseSource(lattice, seed, indices)
        self.factor = int(factor)
        if self.factor < 1 or abs(factor - self.factor) > 1e-9:
            raise ValueError(f"coupling factor must be a positive integer, not {factor}")
        self.E, self.sig = ou_coefficients(lattice, lam, dt_fine)
        _, sig_c = ou_coefficients(lattice, lam, dt_fine * self.factor)
        self.inv = np.divide(1.0, sig_c, out=np.zeros_like(sig_c), where=sig_c > 0)
        self._acc = np.zeros((len(indices),) + lattice.shape, np.complex128)

    def next(self):
        acc = self._acc
        acc[...] = 0
        for _ in range(self.factor):
            acc *= self.E
            acc += self.sig * self.src.next()
        return acc * self.inv


def representative_shells(lat):
    """Indices of the lowest, middle and top shells (|n| = 1, ≈ n_max/2, largest)."""
    n, _, _ = lat.shells()
    n = np.asarray(n, float)
    mid = int(np.argmin(np.abs(n - n.max() / 2)))
    return {"low": 0, "mid": mid, "top": len(n) - 1}


def observables(ens):
    """For the realisation mean and its jackknife replicas, S(0), Γ^dyn and Γ^stat per shell: dict of arrays
    (R+1, n_sh), row 0 the full mean; and ``S_t`` (R, lag, n_sh), each realisation's S(t), at lag times ``t``."""
    lags, sums, counts = ens.result()
    sums = sums[..., :ens.m]                                 # the plain estimate (a shadow follows it)
    S_r = sums / counts[None, :, None]                       # (R, Q, m)
    W, n = ens.lat.shell_matrix(ens.sel)
    S_r = np.einsum("sm,rqm->rqs", W, S_r)                   # (R, Q, n_sh)
    reps = replicas(S_r)
    t = lags * ens.cfg.dt
    S0 = np.array([x[0] for x in reps])
    gd = np.array([fit_decay(t, x.T) for x in reps])
    # beside the observables: the per-realisation S (R, lag, n_sh) and the lag times, for refits of Γ^dyn
    return {"S0": S0, "gamma_dyn": gd, "gamma_stat": n**2 / (2 * S0), "S_t": S_r, "t": t}, n


def replicas(x):
    """[the mean over axis 0 of per-realisation ``x``, then each leave-one-out mean] (only the mean for one)."""
    R = x.shape[0]
    mean = x.mean(axis=0)
    return [mean] + ([(mean * R - x[r]) / (R - 1) for r in range(R)] if R > 1 else [])


def jackknife(reps):
    """(value, error) from rows [full, leave-one-out...] along axis 0."""
    return reps[0], jackknife_error(reps[1:])


def measured(cfg, noise=None):
    """Run ``cfg``'s ensemble to its end (``noise``: as :class:`fvk.run.engine.Ensemble` takes it);
    (observables as in :func:`observables`, n, wall seconds).  Raises Divergence."""
    ens = Ensemble(cfg, range(cfg.realisations), noise=noise)
    t0 = time.monotonic()
    ens.advance(cfg.n_steps)
    ens.check()
    reps, n = observables(ens)
    return reps, n, time.monotonic() - t0


def interleaved(ensembles: dict, steps: int, repeats: int) -> dict:
    """Median CPU seconds per realisation-step of each ensemble, advanced ``steps`` at a time in turn
    ``repeats`` times (so machine noise hits all of them alike)."""
    times = {k: [] for k in ensembles}
    for _ in range(repeats):
        for k, e in ensembles.items():
            c0 = time.process_time()
            e.advance(steps)
            times[k].append((time.process_time() - c0) / (steps * e.R))
    return {k: float(np.median(v)) for k, v in times.items()}


def step_costs(cfgs: dict, steps=200, repeats=3) -> dict:
    """Median CPU seconds per realisation-step of each ``cfgs[k]``'s ordinary engine (after a warm-up), timed
    interleaved in this process (:func:`interleaved`), so that their ratios do not follow the machine's load."""
    ens = {}
    for k, cfg in cfgs.items():
        cfg = dataclasses.replace(cfg, t_total=cfg.dt * (steps * (repeats + 1) + 1), t_burn=0.0)
        ens[k] = Ensemble(cfg, range(cfg.realisations))
        ens[k].advance(steps // 4)
    return interleaved(ens, steps, repeats)


def step_cost(cfg, steps=200, repeats=3):
    """Median CPU seconds per realisation-step of ``cfg``'s ordinary engine (after a warm-up)."""
    return step_costs({0: cfg}, steps, repeats)[0]


# ---------------------------------------------------------------------- stability
