"""FFTW planning: estimate against measure (plans from shared wisdom, per realisation) per step.

    python benchmarks/bench_planning.py [--K 20] [--R 1] [--steps 256] [--repeat 7]

Both ensembles run in this process, interleaved (CPU time, median of the repeats); the measure
one plans through the run driver's path (wisdom measured once, then plans from it alone).
"""

import argparse
import time


from fvk import RunConfig
from fvk.numerics.backend import as_backend
from fvk.run.engine import Ensemble
from fvk.studies.common import interleaved
from fvk.run.driver import SerialComm
from fvk.run.wisdom import shared_wisdom


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--K", type=int, default=20)
    ap.add_argument("--R", type=int, default=1)
    ap.add_argument("--steps", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--control-variate", default="none")
    a = ap.parse_args()
    ens = {}
    for eff in ("estimate", "measure"):
        cfg = RunConfig(K=a.K, g=0.1, dt=1e-6, t_total=10.0, t_burn=0.0, realisations=a.R, fft_planning=eff,
                        control_variate=a.control_variate)
        t0 = time.monotonic()
        be = as_backend(None)
        shared_wisdom(cfg, SerialComm(), None, be)
        ens[eff] = Ensemble(cfg, range(a.R), backend=be)
        print(f"{eff}: planning + set-up {time.monotonic() - t0:.2f} s")
        ens[eff].advance(a.steps)
    med = interleaved(ens, a.steps, a.repeat)
    print(f"K = {a.K}, R = {a.R}, control_variate = {a.control_variate}: per realisation-step (CPU, median)")
    for e in ens:
        print(f"  fft_planning = {e:8s}: {med[e] * 1e6:8.1f} us")
    print(f"measure / estimate: {med['measure'] / med['estimate']:.3f}")


if __name__ == "__main__":
    main()
