"""Single against double precision in one process.

    python benchmarks/bench_precision.py [--K 20] [--steps 200] [--repeat 5]
    python benchmarks/bench_precision.py --config config/paper.yaml [--steps 512] [--repeat 9]

Without --config: the full step of plain eem at K = 20, R = 1 and R = 8.  With --config: the configuration's own
step (every run option it sets: K, integrator, dt, control variates and controls, FFT planning, realisations, lattice,
run length and lags, so the correlator has the production's levels; at g = 0.1), in double and in single
precision, with and without its control variates, all four timed interleaved (CPU time, median of the repeats).
"""

import argparse
import dataclasses

from fvk import RunConfig
from fvk.run.engine import Ensemble
from fvk.studies.common import interleaved, step_cost


def of_config(path, steps, repeat):
    from fvk.run.config import ConfigError

    from fvk.run.configfile import read_yaml

    try:
        p = read_yaml(path)
    except ConfigError as e:
        raise SystemExit(f"bench_precision: {e}")
    try:                                             # every run option the file sets (its correlator's levels too)
        base = RunConfig.of_sweep(p, g=0.1, t_burn=0.0)
    except ConfigError as e:
        raise SystemExit(f"bench_precision: {path}: {e}")
    plain = {"control_variate": "none", "controls": "all"}                 # no shadow, no internal controls
    cfgs = {(prec, cv): dataclasses.replace(base, precision=prec, **({} if cv == base.control_variate else plain))
            for prec in ("double", "single") for cv in (base.control_variate, "none")}
    # the runs as configured (their t_total and max_lag set the correlator's levels); only the timed steps are taken
    ens = {k: Ensemble(c, range(c.realisations)) for k, c in cfgs.items()}
    for e in ens.values():
        e.advance(steps // 4)                        # warm-up
    t = interleaved(ens, steps, repeat)
    cv = base.control_variate
    print(f"{path}: K = {base.K}, {base.integrator} at dt = {base.dt:g}, R = {base.realisations}, FFT planning "
          f"{base.fft_planning}, controls {base.controls}, {ens[(base.precision, cv)].estimator.L} correlator levels; "
          f"CPU us per realisation-step, medians of {repeat} x {steps} steps interleaved")
    for c in (cv, "none"):
        d, s = t[("double", c)], t[("single", c)]
        print(f"  control variate {c:5s}: double {d * 1e6:7.1f}  single {s * 1e6:7.1f}  single is {d / s:.3f} x faster")
    for prec in ("double", "single"):
        print(f"  {prec}: the control variates add {100 * (t[(prec, cv)] / t[(prec, 'none')] - 1):.1f} % to a plain step")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--K", type=int, default=20)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--config", help="time this configuration's step (YAML)")
    a = ap.parse_args()
    if a.config:
        return of_config(a.config, a.steps, a.repeat)
    print(f"K = {a.K}, eem, medians of {a.repeat} x {a.steps} steps, CPU us per realisation-step")
    for R in (1, 8):
        t = {p: step_cost(RunConfig(control_variate="none", K=a.K, g=0.1, dt=1e-7, realisations=R, precision=p),
                          a.steps, a.repeat) for p in ("double", "single")}
        print(f"  R = {R}: double {t['double'] * 1e6:7.1f}  single {t['single'] * 1e6:7.1f}  "
              f"single is {t['double'] / t['single']:.2f} x faster")


if __name__ == "__main__":
    main()
