"""cProfile of the time loop at K = 20, R = 8 (eem, dynamic observables): where a step's time goes.

    python benchmarks/profile_step.py [--precision double|single] [--steps 400]
"""

import argparse
import cProfile
import io
import pstats

from fvk import RunConfig
from fvk.run.engine import Ensemble

ap = argparse.ArgumentParser()
ap.add_argument("--precision", default="double")
ap.add_argument("--steps", type=int, default=400)
ap.add_argument("--K", type=int, default=20)
a = ap.parse_args()
cfg = RunConfig(control_variate="none", K=a.K, g=0.1, dt=1e-6, t_total=1.0, t_burn=0.0, realisations=8, precision=a.precision)
ens = Ensemble(cfg, range(8))
ens.advance(64)
pr = cProfile.Profile()
pr.enable()
ens.advance(a.steps)
pr.disable()
s = io.StringIO()
pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(14)
print(f"K = {a.K}, R = 8, {a.steps} steps, precision {a.precision}")
print(s.getvalue())
