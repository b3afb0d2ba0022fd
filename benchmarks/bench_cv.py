"""Overhead of the control variates per step: the shadow OU process with its correlator columns, and the
internal controls on top (the Poisson terms of S(0) and the cross correlator of the lag control), and the
internal controls alone (``--controls internal``: the shadow's modes kept for the cross sums, no S_shadow).

    python benchmarks/bench_cv.py [--K 20] [--R 1] [--steps 256] [--repeat 7] [--integrator etd2]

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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--K", type=int, default=20)
    ap.add_argument("--R", type=int, default=1)
    ap.add_argument("--dt", type=float, default=1e-6)
    ap.add_argument("--steps", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--integrator", default="etd2")
    a = ap.parse_args()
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
