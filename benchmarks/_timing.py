"""Shared timing helper of the benchmarks: ensembles advanced in turn, CPU time per realisation-step."""

import time

import numpy as np


def interleaved(ensembles: dict, steps: int, repeat: int) -> dict:
    """Median CPU seconds per realisation-step of each ensemble, the ensembles advanced in turn
    (so machine noise hits all of them alike)."""
    times = {k: [] for k in ensembles}
    for _ in range(repeat):
        for k, e in ensembles.items():
            c0 = time.process_time()
            e.advance(steps)
            times[k].append((time.process_time() - c0) / (steps * e.R))
    return {k: float(np.median(v)) for k, v in times.items()}
