"""The numerical-stability map.

For each (g, K, integrator), dt = m · dt_max^pred (:func:`fvk.run.engine.predicted_dt_max`) over a
geometric ladder of m: each case is run through :func:`fvk.run.run` with an output file; the
outcome is "stable" (output written, all finite) or "diverged" (the divergence message, no
output) — anything else is a failure of the engine.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time

import numpy as np

from fvk.run.config import RunConfig
from fvk.run.engine import Divergence, predicted_dt_max

__all__ = ["stability_case", "stability_map", "stability_dataset"]


def stability_case(K, g, integrator, dt, steps, seed=0, workdir=None):
    """Run one case through fvk.run.run with an output file.

    Returns (outcome, message): "stable" (output written, finite), "diverged" (the message; no
    output written).  Raises RuntimeError on a corrupt outcome (NaN written, files left behind, no output).
    """
    from fvk.run.driver import run

    cfg = RunConfig(
        control_variate="none", K=K, g=g, dt=dt, t_total=dt * (steps + 0.5), t_burn=0.0, realisations=1, seed=seed,
                    integrator=integrator, observables="static")
    with tempfile.TemporaryDirectory(dir=workdir) as d:
        out = os.path.join(d, "case.nc")
        try:
            ds = run(cfg, out=out, checkpoint=None, progress=False)
        except Divergence as e:
            left = os.listdir(d)
            if left:
                raise RuntimeError(f"a divergence left files behind: {left}") from e
            return "diverged", str(e)
        if not os.path.exists(out):
            raise RuntimeError("no output although the run finished")
        on = ~np.isnan(ds.S_mode.values[..., 0])           # NaN marks only the modes off the lattice
        if not (np.isfinite(ds.S_mode.values[on]).all() and np.isfinite(ds.S.values).all()):
            raise RuntimeError("non-finite values in a written output")
        return "stable", ""


def stability_map(gs, Ks, integrators, multiples, steps, progress=True):
    """Outcomes over (g, K, integrator, m); returns a dict of arrays plus the limits."""
    shape = (len(gs), len(Ks), len(integrators), len(multiples))
    stable = np.zeros(shape, bool)
    pred = np.zeros(shape[:3])
    observed = np.full(shape[:3], np.nan)            # geometric midpoint of the bracketing multiples
    messages = np.empty(shape, object)
    for a, g in enumerate(gs):
        for b, K in enumerate(Ks):
            for c, name in enumerate(integrators):
                cfg = RunConfig(K=K, g=g, dt=1.0, t_total=2.0, t_burn=0.0, realisations=1, integrator=name)
                dtp = predicted_dt_max(cfg)
                pred[a, b, c] = dtp
                t0 = time.monotonic()
                for d, m in enumerate(multiples):
                    outcome, msg = stability_case(K, g, name, m * dtp, steps)
                    stable[a, b, c, d] = outcome == "stable"
                    messages[a, b, c, d] = msg
                ok = stable[a, b, c]
                first_bad = np.nonzero(~ok)[0]
                if len(first_bad) and first_bad[0] > 0:
                    i = first_bad[0]
                    observed[a, b, c] = math.sqrt(multiples[i - 1] * multiples[i]) * dtp
                if progress:
                    row = "".join("s" if s else "x" for s in ok)
                    print(f"  g={g:g} K={K} {name}: dt_pred={dtp:.3g} [{row}] ({time.monotonic() - t0:.1f} s)",
                          file=sys.stderr, flush=True)
    return {"stable": stable, "predicted": pred, "observed": observed, "messages": messages}


def stability_dataset(spec, progress=True):
    import xarray as xr

    m = stability_map(spec["g"], spec["K"], spec["integrators"], spec["multiples"], int(spec["steps"]), progress)
    ds = xr.Dataset(coords={"g": [float(g) for g in spec["g"]], "K": [int(k) for k in spec["K"]],
                            "integrator": list(spec["integrators"]), "multiple": [float(x) for x in spec["multiples"]]})
    ds["stable"] = (("g", "K", "integrator", "multiple"), m["stable"].astype(np.int8),
                    {"long_name": f"1: {spec['steps']} steps, output finite; 0: stopped with the divergence message"})
    ds["message"] = (("g", "K", "integrator", "multiple"), m["messages"].astype(str))
    ds["dt_predicted"] = (("g", "K", "integrator"), m["predicted"], {"long_name": "c / max|Γ_SCE − λ|"})
    ds["dt_observed"] = (("g", "K", "integrator"), m["observed"],
                         {"long_name": "observed limit: geometric mean of the bracketing multiples × dt_predicted"})
    ds.attrs["steps"] = int(spec["steps"])
    return ds
