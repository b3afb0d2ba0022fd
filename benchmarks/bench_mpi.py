"""2 MPI ranks against 1 at K = 20, R = 8, and the cost of one checkpoint.

    python benchmarks/bench_mpi.py [--steps 1500]

Speed-up = wall time of the stepping loop (attribute wall_time_s) on 1 rank / on 2 ranks,
both measured here, one after the other, median of --repeat runs each.  The checkpoint
cost is the median time of ``checkpoint.save`` for a paper-scale state (10^7 steps, so
the correlator has its full number of levels), as a fraction of the default interval.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import xarray as xr


def wall(n, steps, tmp, i):
    out = os.path.join(tmp, f"b{n}_{i}.nc")
    dt = 1e-6
    cmd = [sys.executable, "-m", "fvk.cli", "simulate", "--K", "20", "--g", "0.1", "--dt", str(dt),
           "--t-total", str(steps * dt), "--t-burn", str(steps * dt / 10), "--realisations", "8", "--quiet",
           "--no-checkpoint", "--out", out]
    if n > 1:
        cmd = [shutil.which("mpiexec", path=os.path.dirname(sys.executable)), "-n", str(n)] + cmd
    subprocess.run(cmd, check=True, timeout=3600)
    return float(xr.open_dataset(out).attrs["wall_time_s"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        w1, w2 = [], []
        for i in range(a.repeat):
            w1.append(wall(1, a.steps, tmp, i))
            w2.append(wall(2, a.steps, tmp, i))
        m1, m2 = np.median(w1), np.median(w2)
        print(f"K = 20, R = 8, {a.steps} steps: 1 rank {m1:.2f} s, 2 ranks {m2:.2f} s "
              f"(medians of {a.repeat}); speed-up {m1 / m2:.2f}x")
        from fvk import RunConfig
        from fvk.run import checkpoint as ckpt
        from fvk.run.engine import Ensemble
        cfg = RunConfig(control_variate="none", K=20, g=0.1, dt=1e-6, t_total=10.0, t_burn=1.0, realisations=8)
        ens = Ensemble(cfg, range(8))
        ens.advance(64)
        ts = []
        path = os.path.join(tmp, "c.h5")
        for _ in range(3):
            t = time.perf_counter()
            ckpt.save(path, ens.get_state(), cfg)
            ts.append(time.perf_counter() - t)
        t = float(np.median(ts))
        print(f"checkpoint (paper-scale state, {os.path.getsize(path) / 2**20:.1f} MiB): {t:.3f} s = "
              f"{100 * t / 300:.3f} % of the default 300 s interval")


if __name__ == "__main__":
    main()
