"""Project the wall time of the paper-scale sweep (config/paper.yaml) from step times measured here.

    python benchmarks/project_paper.py [--cores 2] [--steps 400] [--repeat 5]

Measures, in this process, the median CPU time per realisation-step at the paper's K for each
registered integrator (R = the paper's realisations per run, and R = 8 batched), then prints the
projection  runs × steps per run × realisations × cost / cores  for
  (a) the paper's own choice (its integrator and dt),
  (b) each integrator at 70 % of its predicted stability limit (the largest dt safe in long runs),
  (c) the studies' recommendation, if results/studies/error_vs_runtime.nc exists,
with every input printed.  Also measures the peak resident memory of a K = 20, R = 8 run at two
run lengths (it must not grow with the run length).
"""

import argparse
import os
import resource
import subprocess
import sys

import yaml

from fvk import RunConfig
from fvk.engine import predicted_dt_max
from fvk.integrators import REGISTRY
from fvk.studies import step_cost

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cost(K, integrator, R, steps, repeat, precision="double"):
    return step_cost(RunConfig(K=K, g=0.1, dt=1e-7, realisations=R, integrator=integrator, precision=precision),
                     steps, repeat)


def peak_rss(steps):
    code = ("import resource; from fvk import RunConfig; from fvk.run import run; "
            f"run(RunConfig(K=20, g=0.1, dt=1e-6, t_total={steps}e-6, t_burn=0, realisations=8), progress=False, "
            "checkpoint=None); print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=dict(os.environ, PYTHONPATH=ROOT))
    return int(out.stdout.split()[-1]) / 1024


def hours(runs, steps, R, c, cores):
    return runs * steps * R * c / cores / 3600


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=os.path.join(ROOT, "config", "paper.yaml"))
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-memory", action="store_true")
    a = ap.parse_args()
    with open(a.config) as fh:
        p = yaml.safe_load(fh)
    K, R, dt, T = int(p["K"]), int(p["realisations"]), float(p["dt"]), float(p["t_total"])
    runs = len(p["g"]) * (p["seeds"] if isinstance(p["seeds"], int) else len(p["seeds"]))
    print(f"paper sweep: {runs} runs x {T / dt:.3g} steps x {R} realisation(s), K = {K}, {a.cores} cores")
    print(f"{'integrator':10s} {'R=' + str(R) + ' us':>10s} {'R=8 us':>10s}  per realisation-step (CPU, median)")
    costs = {}
    for name in REGISTRY:
        costs[name] = (cost(K, name, R, a.steps, a.repeat), cost(K, name, 8, a.steps // 2, a.repeat))
        print(f"{name:10s} {costs[name][0] * 1e6:10.1f} {costs[name][1] * 1e6:10.1f}")
    single = cost(K, p["integrator"], R, a.steps, a.repeat, precision="single")
    print(f"{p['integrator'] + ' single':10s} {single * 1e6:10.1f}             (precision: single)")
    c_paper = costs[p["integrator"]][0]
    print(f"\n(a) paper's choice: {p['integrator']}, dt = {dt:g}: {hours(runs, T / dt, R, c_paper, a.cores):.1f} h "
          f"(= {runs} x {T / dt:.3g} x {R} x {c_paper * 1e6:.0f} us / {a.cores})")
    print(f"    same with precision: single: {hours(runs, T / dt, R, single, a.cores):.1f} h")
    print("(b) at 70 % of each integrator's predicted limit at the largest g (the stiffest case is g = 0):")
    for name in REGISTRY:
        lim = min(predicted_dt_max(RunConfig(K=K, g=float(g), dt=1.0, t_total=2.0, t_burn=0.0, integrator=name))
                  for g in p["g"])
        d = 0.7 * lim
        print(f"    {name:8s} dt = {d:.3g} (limit {lim:.3g}): {hours(runs, T / d, R, costs[name][0], a.cores):.1f} h")
    f = os.path.join(ROOT, "results", "studies", "error_vs_runtime.nc")
    if os.path.exists(f):
        import xarray as xr

        from fvk.studies import recommend

        with xr.open_dataset(f) as ds:
            for r in recommend(ds):
                if r.get("integrator") and r["K"] == K:
                    print(f"(c) studies' recommendation at K = {K} (1 % bias): {r['integrator']}, dt = {r['dt']:.3g}: "
                          f"{hours(runs, T / r['dt'], R, costs[r['integrator']][0], a.cores):.1f} h")
    target = 4.0
    need = runs * T * R * c_paper / a.cores / 3600 / target
    print(f"\n4 h would need dt >= {need:.3g} with {p['integrator']} at {c_paper * 1e6:.0f} us per step, or "
          f"{c_paper * 1e6 * target / hours(runs, T / dt, R, c_paper, a.cores):.0f} us per step at the paper's dt")
    if not a.no_memory:
        m1, m2 = peak_rss(2000), peak_rss(8000)
        print(f"\npeak RSS, K = 20, R = 8: {m1:.0f} MB after 2000 steps, {m2:.0f} MB after 8000 steps")
    print(f"(this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB)")


if __name__ == "__main__":
    main()
