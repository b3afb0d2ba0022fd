"""Error budget of a sweep configuration: statistical error and time-step bias per shell.

For a shell n of the K lattice and one g, the relative error of S_n(0) (and so of Γ^stat_n) of a
configuration with N seeds × R realisations × T_meas measured time is combined as

    err_n² = stat_n² + bias_n²,   stat_n² = v_n / (N R T_meas) / S_n(0)²,

* ``v_n`` (variance × time: a T-long mean has variance v/T) from the control-variate study
  (fvk/studies/cv.py): ``v_plain`` for the plain estimator, ``v_cv`` with the shadow;
* ``bias_n`` from the work–precision study (coupled dt ladders): the measured relative bias at the
  ladder's time steps, scaled to other dt as dt^p with the observed order p of that integrator
  (first order where p is not resolved), taken as |bias| + its 2σ error for a candidate and as
  |bias| for the reference (so the comparison never favours the candidate);
* a burn-in remainder: the start's deficit decays as e^{−2Γ t}, so after t_burn the time-averaged
  bias over T_meas is b_0 e^{−2Γ_n t_burn}/(2Γ_n T_meas) with b_0 the relative deficit at t = 0
  (measured in the burn-in study; 1 for a flat start) — the plain estimator's model — or, given as
  ``start_bias(t_burn, T_meas)`` -> (bias, variance per run), the estimator's own start bias measured by
  coupled starts (fvk/studies/startbias.py) and the start's variance, added to the statistical error's
  (the start is random: a short run keeps some of it).  The bias is added to the bias;
* ``t_lag``: a lag estimator's pairs (ξ(t0), ξ(t0 + τ)) cover only T_meas − τ, so Γ^dyn's statistical error
  is taken as v/(N R (T_meas − t_lag)) with t_lag its largest lag (v measured the same way);
* Γ^dyn's start bias (:func:`lag_start_bias`): the lag τ's pairs start in [t_burn, t_burn + T_meas − τ], earlier
  on average than the zero lag's, so from a start below the stationary S the estimate of S(τ)/S(0) is low by
  the difference of the mean deficits of the two ranges (in the linear-response picture ⟨ξ(t0) ξ̄(t0 + τ)⟩ =
  Var ξ(t0) e^{−Γτ}, with the plain estimator's deficit b_0 e^{−2Γt}; the controls' S(0) adds back the
  zero lag's deficit, not this one) and the fitted rate high by that over the window's end lag.  With each
  lag's zero lags over its own t0 (run files' S_plain_zero, S_cross_zero: fvk.numerics.correlator) that first-
  order term is gone; what is left is second order, the deficit times the mismatch of the decay e^{−Γ't} the
  control assumes and the true one (``mismatch`` = |Γ'/Γ − 1|): |Γ'/Γ − 1| (d̄(t_burn, T − τ) + d̄(t_burn, T)).

:func:`cheapest` searches (integrator, dt, T_meas) for the configuration whose err_n is no larger
than the reference's at every shell n <= n_max/4, at the least CPU time.
"""

from __future__ import annotations

import math

import numpy as np

from fvk.studies.ladder import trusted_order

__all__ = ["stat_error", "bias_at", "burnin_bias", "lag_start_bias", "errors", "cheapest"]


def stat_error(v, S0, seeds, realisations, t_meas):
    """Relative statistical error of S(0): sqrt(v / (N R T)) / S0."""
    return np.sqrt(np.asarray(v, float) / (seeds * realisations * t_meas)) / np.asarray(S0, float)


def bias_at(dt, dts, bias, bias_err, order, conservative):
    """Relative bias at ``dt`` from the ladder (dts, bias, bias_err) of one integrator, per shell.

    Uses the ladder entry nearest in log dt, scaled by (dt/dt_j)^p."""
    dts = np.asarray(dts, float)
    ok = np.isfinite(dts)
    j = int(np.argmin(np.where(ok, np.abs(np.log(dts / dt)), np.inf)))
    p = trusted_order(order)
    scale = (dt / dts[j]) ** p
    b = np.abs(np.asarray(bias[j], float))
    if conservative:
        b = b + 2 * np.abs(np.asarray(bias_err[j], float))
    return b * scale


def burnin_bias(b0, gamma, t_burn, t_meas):
    """Time-averaged remainder of a start deficit b0 relaxing at 2Γ, after t_burn, over t_meas: the mean of
    b0 e^{−2Γt} over [t_burn, t_burn + t_meas]."""
    gamma = np.asarray(gamma, float)
    x = 2 * gamma * np.maximum(t_meas, 1e-300)
    return np.abs(b0) * np.exp(-2 * gamma * t_burn) * -np.expm1(-x) / x


def lag_start_bias(b0, gamma, t_burn, t_meas, t_lag, floor=math.exp(-2.0), mismatch=None):
    """Relative start bias of Γ^dyn per shell (module doc): the extra decay of S(τ)/S(0) at the fit window's end
    τ_w = min(t_lag, −ln(floor)/Γ), d̄(t_burn, T − τ_w) − d̄(t_burn, T), over τ_w Γ; with ``mismatch`` (the lags'
    own-t0 zero lags; |Γ'/Γ − 1| per shell) the second-order remainder |Γ'/Γ − 1| (d̄(t_burn, T − τ_w) + d̄(t_burn, T))."""
    gamma = np.asarray(gamma, float)
    tw = np.minimum(t_lag, -math.log(floor) / gamma)
    lags, zero = burnin_bias(b0, gamma, t_burn, t_meas - tw), burnin_bias(b0, gamma, t_burn, t_meas)
    if mismatch is not None:
        return np.abs(np.asarray(mismatch, float)) * (lags + zero)
    return (lags - zero) / (tw * gamma)


def errors(v, S0, gamma, bias, b0, seeds, realisations, t_meas, t_burn, start_bias=None, t_lag=0.0):
    """(stat, bias incl. burn-in, total) relative errors per shell (``start_bias``, ``t_lag``: module doc)."""
    st = stat_error(v, S0, seeds, realisations, t_meas - t_lag)
    if start_bias is not None:
        sb, var = start_bias(t_burn, t_meas)
        st = np.sqrt(st**2 + np.asarray(var, float) / (seeds * realisations))
    else:
        sb = burnin_bias(b0, gamma, t_burn, t_meas)
    bi = np.asarray(bias, float) + sb
    return st, bi, np.hypot(st, bi)


def cheapest(target, candidates, S0, gamma, b0, seeds, realisations, t_burns, runs, cores=2, start_bias=None,
             t_lag=0.0):
    """The cheapest candidate meeting ``target`` (relative error per shell) at every shell.

    ``candidates``: iterable of dicts with integrator, dt, v (per shell), bias (per shell),
    step_cost (CPU s per realisation-step).  For each and each t_burn, the smallest T_meas with
    stat² + bias² <= target² everywhere is solved in closed form for the statistical part and then
    checked with the burn-in remainder (T_meas raised by 25 % until it holds, then bisected to 0.1 %).  Returns (best dict or None,
    list of all evaluated dicts)."""
    out = []
    target = np.asarray(target, float)
    for c in candidates:
        for tb in t_burns:
            room = target**2 - np.asarray(c["bias"], float) ** 2
            if np.any(room <= 0):
                out.append({**c, "t_burn": tb, "t_meas": math.inf, "hours": math.inf, "feasible": False})
                continue
            T = float(np.max(np.asarray(c["v"], float) / (seeds * realisations * S0**2 * room))) + t_lag
            meets = lambda T: np.all(errors(c["v"], S0, gamma, c["bias"], b0, seeds, realisations, T, tb,  # noqa: E731
                                            start_bias, t_lag)[2] <= target * (1 + 1e-12))
            lo = None
            for _ in range(60):
                if meets(T):
                    break
                lo, T = T, T * 1.25
            else:
                T = math.inf
            if lo is not None and math.isfinite(T):          # to 0.1 % between the last miss and the first hit
                while T / lo > 1.001:
                    mid = math.sqrt(lo * T)
                    lo, T = (lo, mid) if meets(mid) else (mid, T)
            steps = (T + tb) / c["dt"]
            hours = runs * steps * realisations * c["step_cost"] / cores / 3600
            out.append({**c, "t_burn": tb, "t_meas": T, "hours": hours, "feasible": math.isfinite(T)})
    ok = [o for o in out if o["feasible"]]
    return (min(ok, key=lambda o: o["hours"]) if ok else None), out
