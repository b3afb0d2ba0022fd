"""Single against double precision: full step (eem) at K = 20, R = 1 and R = 8, in one process.

    python benchmarks/bench_precision.py [--K 20] [--steps 200] [--repeat 5]
"""

import argparse

from fvk import RunConfig
from fvk.studies.common import step_cost

ap = argparse.ArgumentParser()
ap.add_argument("--K", type=int, default=20)
ap.add_argument("--steps", type=int, default=200)
ap.add_argument("--repeat", type=int, default=5)
a = ap.parse_args()
print(f"K = {a.K}, eem, medians of {a.repeat} x {a.steps} steps, CPU us per realisation-step")
for R in (1, 8):
    t = {p: step_cost(RunConfig(control_variate="none", K=a.K, g=0.1, dt=1e-7, realisations=R, precision=p), a.steps, a.repeat)
         for p in ("double", "single")}
    print(f"  R = {R}: double {t['double'] * 1e6:7.1f}  single {t['single'] * 1e6:7.1f}  "
          f"single is {t['double'] / t['single']:.2f} x faster")
