"""Overhead of the control variates per step: the shadow OU process with its correlator columns, and the
internal controls on top (the Poisson terms of S(0) and the cross correlator of the lag control), and the
internal controls alone (``--controls internal``: the shadow's modes kept for the cross sums, no S_shadow).

    python benchmarks/bench_cv.py [--K 20] [--R 1] [--steps 256] [--repeat 7] [--integrator etd2]
    python benchmarks/bench_cv.py --config config/paper.yaml [--steps 96] [--repeat 41]

With --config: the configuration's own run (its K, integrator, dt, precision, FFT planning, controls, and its
t_total and max_lag, so the correlator has the production's levels), at g = 0.1, against the same run with no
control variate, and with its controls less the Poisson terms; every ensemble advanced --steps in turn, --repeat
rounds, and each round's CPU time divided by the plain run's of the same round: the median and quartiles of those
ratios (machine noise that lasts longer than a round cancels).

Builds ensembles of the same run (t_total = 10, so the multi-tau correlator has the levels of a
production run), with --control-variate none and sce (and --controls internal), and times them interleaved in this process
(CPU time, median of the repeats).  Prints each and the ratios.
"""

import argparse
import time

import numpy as np

from fvk import RunConfig
from fvk.numerics.correlator import MultiTau
from fvk.run.engine import Ensemble
from fvk.studies.common import interleaved


def own_cost(m, levels, samples=4096, repeats=7):
    """Median CPU seconds per sample of the lag-controlled correlator (ξ and the shadow's modes, the cross sums) with
    and without each lag's own-t0 zero lags, interleaved: (without, with)."""
    x = np.random.default_rng(0).standard_normal((samples, 1, 4 * m))
    cs = {o: MultiTau(1, 2 * m, levels, 16, cross=(slice(m, 2 * m), slice(0, m)), auto=m, own=o) for o in (0, m)}
    times = {o: [] for o in cs}
    for _ in range(repeats):
        for o, c in cs.items():
            t0 = time.process_time()
            for s in x:
                c.push(s)
            times[o].append((time.process_time() - t0) / samples)
    return float(np.median(times[0])), float(np.median(times[m]))


def paired_ratios(ensembles: dict, base, steps: int, rounds: int) -> dict:
    """Per-round CPU-time ratios to ``ensembles[base]``: every ensemble advanced ``steps`` in turn, ``rounds``
    times; {name: (median, lower quartile, upper quartile) of the rounds' ratios}.  A ratio of times taken
    seconds apart follows the machine's load far less than a ratio of medians taken minutes apart.  (Only the
    Ensemble API, so this script also times an older checkout: PYTHONPATH=/path/to/it python benchmarks/bench_cv.py.)"""
    times = {k: [] for k in ensembles}
    for _ in range(rounds):
        for k, e in ensembles.items():
            c0 = time.process_time()
            e.advance(steps)
            times[k].append((time.process_time() - c0) / (steps * e.R))
    ref = np.asarray(times[base])
    return {k: tuple(float(q) for q in np.quantile(np.asarray(v) / ref, [0.5, 0.25, 0.75])) for k, v in times.items()}


def of_config(path, steps, rounds):
    import dataclasses

    from fvk.run.config import ConfigError


    from fvk.run.configfile import read_yaml

    try:
        p = read_yaml(path)
    except ConfigError as e:
        raise SystemExit(f"bench_cv: {e}")
    if hasattr(RunConfig, "of_sweep"):
        try:
            cfg = RunConfig.of_sweep(p, g=0.1, t_burn=0.0)   # every run option the file sets
        except ConfigError as e:
            raise SystemExit(f"bench_cv: {path}: {e}")
    else:                                                    # an older checkout (PYTHONPATH): the options it had
        keys = ("K", "integrator", "dt", "control_variate", "controls", "fft_planning", "realisations", "init",
                "precision", "t_total", "max_lag", "sample_every", "lags_per_level", "cutoff", "observables")
        cfg = RunConfig(g=0.1, t_burn=0.0, **{k: p[k] for k in keys if k in p})
    if cfg.control_variate == "none":
        raise SystemExit(f"bench_cv: {path} runs no control variate: nothing to measure")
    ens = {"plain": Ensemble(dataclasses.replace(cfg, control_variate="none", controls="all"), range(cfg.realisations)),
           "controls": Ensemble(cfg, range(cfg.realisations)),
           "controls less Poisson": Ensemble(cfg, range(cfg.realisations))}
    ens["controls less Poisson"].poisson = None
    for e in ens.values():
        e.advance(steps)                              # warm-up
    r = paired_ratios(ens, "plain", steps, rounds)
    print(f"{path}: K = {cfg.K}, {cfg.integrator} at dt = {cfg.dt:g}, {cfg.precision}, R = {cfg.realisations}, FFT planning "
          f"{cfg.fft_planning}, controls {cfg.controls}, {ens['controls'].estimator.L} correlator levels; g = 0.1; CPU "
          f"time per round of {steps} steps / the plain run's in the same round, {rounds} rounds: median [quartiles]")
    for name in ("controls", "controls less Poisson"):
        med, lo, hi = r[name]
        print(f"  {name:22s}: {med:.4f} [{lo:.4f}, {hi:.4f}]  ({100 * (med - 1):.1f} % of a plain step)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", help="time this configuration's controls against its plain step (see the module doc)")
    ap.add_argument("--K", type=int, default=20)
    ap.add_argument("--R", type=int, default=1)
    ap.add_argument("--dt", type=float, default=1e-6)
    ap.add_argument("--steps", type=int, help="steps per repeat (default 256; with --config 96 per round)")
    ap.add_argument("--repeat", type=int, help="repeats (default 7; with --config 41 rounds)")
    ap.add_argument("--integrator", default="etd2")
    a = ap.parse_args()
    if a.config:
        return of_config(a.config, a.steps or 96, a.repeat or 41)
    a.steps, a.repeat = a.steps or 256, a.repeat or 7
    ens = {}
    for name, cv, controls in (("none", "none", "all"), ("shadow", "sce", "all"), ("shadow+internal", "sce", "all"),
                               ("internal", "sce", "internal")):
        cfg = RunConfig(K=a.K, g=0.1, dt=a.dt, t_total=10.0, t_burn=0.0, realisations=a.R, control_variate=cv,
                        init="sce", integrator=a.integrator, controls=controls)
        e = Ensemble(cfg, range(a.R))
        if name == "shadow":                          # the shadow alone: no Poisson terms, no cross sums
            e.poisson = None
            old = e.estimator
            e.estimator = MultiTau(old.R, old.m, old.L, old.p)
        ens[name] = e
        e.advance(a.steps)                            # warm-up
    med = interleaved(ens, a.steps, a.repeat)
    print(f"K = {a.K}, R = {a.R}, {a.integrator}: per realisation-step (CPU, median of {a.repeat} x {a.steps} steps)")
    for name in ens:
        print(f"  {name:16s}: {med[name] * 1e6:8.1f} us")
    print(f"shadow overhead: {100 * (med['shadow'] / med['none'] - 1):.1f} % of a plain step; internal controls on "
          f"top: {100 * (med['shadow+internal'] / med['shadow'] - 1):.1f} % (all: ratio "
          f"{med['shadow+internal'] / med['none']:.3f})")
    print(f"internal controls alone (--controls internal, no S_shadow): {100 * (med['internal'] / med['none'] - 1):.1f} "
          f"% of a plain step (ratio {med['internal'] / med['none']:.3f})")
    e = ens["internal"]
    without, with_own = own_cost(e.m, e.estimator.L)
    print(f"each lag's own-t0 zero lags (S_plain_zero, S_cross_zero; in the rows shadow+internal and internal): the correlator "
          f"{without * 1e6:.1f} -> {with_own * 1e6:.1f} us per sample, {100 * (with_own - without) / med['none']:.1f} % "
          "of a plain step")


if __name__ == "__main__":
    main()
