"""Overhead of the SCE control variate (shadow OU process + its correlator columns) per step.

    python benchmarks/bench_cv.py [--K 20] [--R 1] [--steps 256] [--repeat 7]

Builds two ensembles of the same run (t_total = 10, so the multi-tau correlator has the levels of a
production run), with --control-variate none and sce, and times them interleaved in this process
(CPU time, median of the repeats).  Prints both and the ratio.
"""

import argparse


from fvk import RunConfig
from fvk.run.engine import Ensemble
from fvk.studies.common import interleaved


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--K", type=int, default=20)
    ap.add_argument("--R", type=int, default=1)
    ap.add_argument("--dt", type=float, default=1e-6)
    ap.add_argument("--steps", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    ens = {}
    for cv in ("none", "sce"):
        cfg = RunConfig(K=a.K, g=0.1, dt=a.dt, t_total=10.0, t_burn=0.0, realisations=a.R, control_variate=cv,
                        init="sce")
        ens[cv] = Ensemble(cfg, range(a.R))
        ens[cv].advance(a.steps)                      # warm-up
    med = interleaved(ens, a.steps, a.repeat)
    print(f"K = {a.K}, R = {a.R}: per realisation-step (CPU, median of {a.repeat} x {a.steps} steps)")
    for cv in ens:
        print(f"  control_variate = {cv:4s}: {med[cv] * 1e6:8.1f} us")
    print(f"shadow overhead: {100 * (med['sce'] / med['none'] - 1):.1f} % of a step (ratio {med['sce'] / med['none']:.3f})")


if __name__ == "__main__":
    main()
