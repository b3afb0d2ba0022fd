"""The time-step bias of a sweep's rates, measured to correct them: a coupled dt ladder at the sweep's dt.

For each g, R realisations run at dt/2^(L−1), …, dt/2, dt on one Brownian path (fvk.studies.ladder), from
the sweep's start (init), plain estimator.  Per shell and level the paired relative differences
D_j = X(dt_j)/X(dt_0) − 1 of S(0) and of Γ^dyn (fitted on the levels' common lag times and one window:
:func:`fvk.studies.ladder.common_window_rates`, so no window edge jumps between levels) with jackknife
errors over the realisations.  The bias of the sweep's dt against dt → 0 is Richardson's

    b = D_{L−1} · 2^{(L−1)p} / (2^{(L−1)p} − 1),      p = the integrator's weak order (Scheme.order)

and with three levels or more the order is also observed on the window means over n ≤ n_max/4
(D_2 = (2^p + 1) D_1, its error propagated as if the two means were independent, which overstates it).
``fvk fit --dt-bias FILE`` divides the sweep's rates by 1 + b (Γ^stat's bias is 1/(1 + b_S) − 1) and adds
the correction's error in quadrature.  The differences are nearly free of sampling noise, so a pair a
small fraction of the sweep's length measures them; what it measures is the bias of these runs' fit
(unweighted, their window), taken as that of the sweep's weighted fit.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from fvk.numerics.integrators import get_scheme
from fvk.run.config import ConfigError
from fvk.studies.common import jackknife
from fvk.studies.ladder import ladder

__all__ = ["dt_pair_study", "level_differences", "richardson_factor", "window_order", "RATES"]

#: the rates whose time-step bias the study measures: (name in the file, observable of the ladder)
RATES = (("S0", "S0"), ("gamma_dyn", "gamma_dyn_cw"))


def richardson_factor(levels_apart: int, order: float) -> float:
    """X(dt) − X(0) = D · f for D = X(dt) − X(dt/2^j): f = 2^{jp}/(2^{jp} − 1)."""
    x = 2.0 ** (levels_apart * order)
    return x / (x - 1.0)


def level_differences(reps, name):
    """Per level j the paired relative difference X_j/X_0 − 1 of ``name`` and its jackknife error:
    two arrays (level, n_sh)."""
    x0 = reps[0][name]
    d = [jackknife((r[name] - x0) / x0) for r in reps]
    return np.array([v for v, _ in d]), np.array([e for _, e in d])


def window_order(D, De, window):
    """(order, error, (m1, e1), (m2, e2)) observed on the window means of levels 1 and 2 (weights 1/err² of
    level 2): m2 = (2^p + 1) m1.  NaN where m2/m1 − 1 <= 0."""
    e2 = De[2][window]
    wt = np.where(e2 > 0, 1 / np.where(e2 > 0, e2, 1) ** 2, 0.0)
    m = [float(np.sum(wt * D[j][window]) / wt.sum()) for j in (1, 2)]
    e = [float(np.sqrt(np.sum(wt**2 * De[j][window] ** 2)) / wt.sum()) for j in (1, 2)]
    q = m[1] / m[0] - 1
    if not q > 0:
        return math.nan, math.nan, (m[0], e[0]), (m[1], e[1])
    qe = abs(m[1] / m[0]) * math.hypot(e[0] / m[0], e[1] / m[1])
    return math.log2(q), qe / (q * math.log(2)), (m[0], e[0]), (m[1], e[1])


def dt_pair_study(spec, progress=True):
    """The dt_pair section of a studies config (K, g list, integrator, dt = the sweep's, levels >= 2,
    realisations, t_total, t_burn, seed, init): an xarray Dataset over (g, dt, n)."""
    import xarray as xr

    K, dt, levels = int(spec["K"]), float(spec["dt"]), int(spec.get("levels", 2))
    integrator, init = spec.get("integrator", "etd2"), spec.get("init", "sce")
    R, seed = int(spec["realisations"]), int(spec.get("seed", 0))
    p = float(get_scheme(integrator).order)
    f = richardson_factor(levels - 1, p)
    out = []
    for g in spec["g"]:
        g = float(g)
        res = ladder(K, g, integrator, dt / 2 ** (levels - 1), levels, float(spec["t_total"]), float(spec["t_burn"]),
                     R, seed=seed, progress=progress, init=init)
        if any(res["diverged"]):
            raise ConfigError("dt_pair", f"g = {g:g}: the ladder diverged at dt = "
                              f"{', '.join(f'{x:.3g}' for x in res['dt'][res['diverged']])}; take a smaller dt")
        n = res["n"]
        window = n <= K * math.sqrt(2) / 4 * (1 + 1e-12)
        ds = xr.Dataset(coords={"g": g, "dt": res["dt"], "n": n})
        for name, obs in RATES:
            D, De = level_differences(res["reps"], obs)
            ds[f"{name}_diff"] = (("dt", "n"), D, {"long_name": f"{name}(dt)/{name}(dt_0) - 1, paired"})
            ds[f"{name}_diff_err"] = (("dt", "n"), De, {"long_name": f"jackknife error of {name}_diff"})
            ds[f"{name}_bias"] = (("n",), D[-1] * f, {"long_name": f"relative time-step bias of {name} at "
                                                       f"dt = {dt:.6g} against dt -> 0 (order {p:g})"})
            ds[f"{name}_bias_err"] = (("n",), De[-1] * f, {"long_name": f"jackknife error of {name}_bias"})
            if levels >= 3:
                po, pe, (m1, e1), (m2, e2) = window_order(D, De, window)
                ds[f"order_{name}"] = ((), po, {"long_name": f"order of {name}'s bias observed on the window means"})
                ds[f"order_{name}_err"] = ((), pe)
                if progress:
                    print(f"  dt_pair g = {g:g} {name}: window means of the differences {m1:+.5f} ± {e1:.5f}, "
                          f"{m2:+.5f} ± {e2:.5f}: order {po:.2f} ± {pe:.2f}", file=sys.stderr, flush=True)
        out.append(ds.expand_dims("g"))
    res = xr.concat(out, "g")
    res.attrs.update({"title": "fvk study: dt pair", "K": K, "dt": dt, "integrator": integrator, "order": p,
                      "levels": levels, "realisations": R, "t_total": float(spec["t_total"]),
                      "t_burn": float(spec["t_burn"]), "seed": seed, "init": init,
                      "method": "coupled Brownian paths at dt/2^j (fvk/studies/dtpair.py); Richardson with the "
                                "integrator's weak order"})
    return res
