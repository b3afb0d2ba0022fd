"""A batch of realisations of one run: state, noise, integrator and estimator.

No I/O and no MPI here: :mod:`fvk.run.driver` drives an :class:`Ensemble`, reports progress,
writes checkpoints and reduces results over ranks.
"""

from __future__ import annotations

import math

import numpy as np

from fvk.estimators import correlator_bytes, result_columns, shadow_exact
from fvk.run.config import RunConfig
from fvk.numerics.backend import as_backend, mul_pair, pair
from fvk.numerics.correlator import MultiTau, Poisson, StaticAccumulator, levels_for
from fvk.numerics.integrators import Stepper, get_scheme, ou_coefficients
from fvk.numerics.lattice import Lattice
from fvk.numerics.noise import NoiseSource

__all__ = ["Ensemble", "Divergence", "lattice_of", "predicted_dt_max", "dt_warning", "GUARD_FACTOR"]

#: a state with max |n||ξ_n| above GUARD_FACTOR x max(1, initial value) counts as exploding
#: (in the steady state |n||ξ_n| is O(1) for every g, see docs/methods/model.md §5)
GUARD_FACTOR = 1e4
#: steps between divergence checks (an exploding mode grows by orders of magnitude per
#: step, so a sparse check would mostly see NaN and lose the mode that started it)
GUARD_EVERY = 8


class Divergence(RuntimeError):
    """The state became non-finite or exploded."""

    def __init__(self, step, time, mode, realisation, value, dt, safe_dt):
        self.step, self.time, self.mode, self.realisation = step, time, mode, realisation
        self.value, self.dt, self.safe_dt = value, dt, safe_dt
        what = "non-finite" if not np.isfinite(value) else f"exploding (|n||xi_n| = {value:.3g})"
        super().__init__(
            f"state diverged at step {step} (t = {time:.6g}): mode n = ({mode[0]}, {mode[1]}) of "
            f"realisation {realisation} is {what}; dt = {dt:g} is too large for this integrator, "
            f"try dt <= {safe_dt:.3g}")


def stationary_normals(lat: Lattice, seed: int, index: int) -> np.ndarray:
    """Standard complex normals W (E|W|² = 1, Hermitian ny = 0 column, zero off the lattice) of
    realisation ``index``, from its own stream SeedSequence(seed, spawn_key=(index, 2))."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=(int(index), 2))))
    z = rng.standard_normal((2,) + lat.shape)
    w = (z[0] + 1j * z[1]) * math.sqrt(0.5) * lat.mask
    lat.hermitian_column(w)
    return w


def stationary_amplitude(lat: Lattice, rate) -> np.ndarray:
    """sqrt(|n|²/(2Γ_n)): standard deviation of the OU process at rate Γ in its stationary law."""
    rate = np.asarray(rate, float)
    ok = lat.mask & (rate > 0)
    return np.where(ok, np.sqrt(lat.k2.astype(float) / (2 * np.where(ok, rate, 1.0))), 0.0)


def memory_estimate(cfg: RunConfig, ranks: int = 1) -> tuple[float, float | None]:
    """(bytes this run needs on one node, bytes available there or None): FFT buffers, state, noise
    chunk and correlator of every rank's share of the realisations (all ranks on one node)."""
    lat = lattice_of(cfg)
    K, M = lat.K, lat.M
    Mh = M // 2 + 1
    R = cfg.realisations
    f, c = (4, 8) if cfg.precision == "single" else (8, 16)
    fft = c * (3 * M * (K + 1) + 2 * 3 * M * Mh + 2 * M * Mh + M * (K + 1)) + f * (3 * M * M * 2 + 3 * M * M)
    compact = (2 * K + 1) * (K + 1)
    cv = cfg.shadow != "none"
    p = cfg.lags_per_level
    L = levels_for(cfg.max_lag_samples, p) if cfg.observables == "dynamic" else 0
    corr = correlator_bytes(compact, cv, cv and cfg.controls == "all", cfg.observables == "dynamic", L, p, f)
    per = fft + 6 * c * compact + 64 * 16 * compact + corr
    need = float(R * per + ranks * 150e6)                 # + interpreter and libraries per rank
    have = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    have = float(line.split()[1]) * 1024
    except OSError:
        pass
    return need, have


def lattice_of(cfg: RunConfig) -> Lattice:
    return Lattice(cfg.K, cutoff=cfg.cutoff, n_max=cfg.n_max, M=cfg.grid_M, aliased=cfg.product == "aliased")


def predicted_dt_max(cfg: RunConfig) -> float:
    """Predicted explicit stability limit c / rate_max of the run's scheme.

    The exactly integrated rate λ does not limit dt; the explicit remainder does.  Its
    stiffest rate is estimated from the lattice SCE Γ as max_n |Γ_n − λ_n| (λ = g|n|^4
    for "bare" schemes, Γ for "sce" ones, whose remainder is N − (Γ − g|n|^4)ξ: rate
    |Γ − g|n|^4| as well).  ``c`` is the scheme's registered constant.
    """
    from fvk.theory import sce

    scheme = get_scheme(cfg.integrator)
    if cfg.scene == "linear" and scheme.linear == "bare":
        return math.inf
    lat = lattice_of(cfg)
    gam = sce.solve_compact(lat, cfg.g)
    bare = cfg.g * lat.k2.astype(float) ** 2
    diff = np.abs(gam - bare)
    diff = np.where(diff <= 1e-9 * bare, 0.0, diff)        # round-off of Γ ≈ g|n|^4 at huge g is no rate
    rate = float(np.max(np.where(lat.mask, diff, 0.0)))
    return scheme.stability / max(rate, 1e-300)


#: the time-step policy, in one place.  Long runs above SAFE_FRACTION x the predicted limit get a
#: warning (a 10^4-step run at K = 10, g = 0.1 diverged at 1.0 x the limit although 3000-step runs
#: there were stable up to 1.0 x); a divergence suggests DIVERGED_FRACTION x min(limit, dt).
SAFE_FRACTION = 0.7
LONG_RUN_STEPS = 10**4
DIVERGED_FRACTION = 0.5


def dt_warning(cfg: RunConfig) -> str | None:
    """The warning ``fvk simulate`` prints for ``cfg.dt`` against :func:`predicted_dt_max`, or None."""
    limit = predicted_dt_max(cfg)
    if cfg.dt > limit:
        return (f"dt = {cfg.dt:g} exceeds the predicted stability limit {limit:.3g} of integrator "
                f"{cfg.integrator!r} (K = {cfg.K}, g = {cfg.g:g}); the run may diverge")
    if cfg.dt > SAFE_FRACTION * limit and cfg.n_steps > LONG_RUN_STEPS:
        return (f"dt = {cfg.dt:g} is above {SAFE_FRACTION:g} x the predicted stability limit {limit:.3g}; long "
                "runs this close to it can diverge on a rare excursion (docs/results/studies.md, stability map)")
    return None


class Ensemble:
    """Realisations ``indices`` of the run ``cfg``.

    Attributes
    ----------
    xi : complex ndarray, shape (R, 2K+1, K+1)   state, compact layout
    step : int                                   steps taken
    """

    def __init__(self, cfg: RunConfig, indices, backend=None, noise=None):
        """``backend``: the array backend of the step (fvk.numerics.backend; an FFT library's name means numpy
        with it).  ``noise``: optional ``noise(lattice, indices, lam) -> source`` with a ``next()`` giving each step's
        standard normals (R, 2K+1, K+1), used instead of the realisations' own seeded streams (the
        studies couple a dt ladder through one Brownian path this way); λ is the exactly integrated rate."""
        self.cfg = cfg
        self.indices = [int(i) for i in indices]
        self.R = R = len(self.indices)
        self.lat = lat = lattice_of(cfg)
        self.scheme = scheme = get_scheme(cfg.integrator)
        gamma_lin = None
        if scheme.linear == "sce":
            from fvk.theory import sce
            gamma_lin = sce.solve_compact(lat, cfg.g)
        real = np.float32 if cfg.precision == "single" else np.float64
        self.be = be = as_backend(backend)
        self.stepper = Stepper(lat, R, cfg.g, cfg.dt, scheme, nonlinear=(cfg.scene == "full"),
                               gamma_lin=gamma_lin, backend=be, dtype=real, effort=cfg.fft_planning)
        self.noise = NoiseSource(lat, cfg.seed, self.indices) if noise is None else \
            noise(lat, self.indices, self.stepper.lam)
        self.xi = np.zeros((R,) + lat.shape, np.result_type(real, np.complex64))
        self.sel = lat.independent
        self.sel_idx = np.flatnonzero(self.sel)
        self.m = int(self.sel.sum())
        #: values of one realisation's compact layout: the estimators run on all of them (a copy of the state, not a
        #: gather of its independent modes, per sample) and :meth:`independent` picks the m independent ones
        self.size = int(np.prod(lat.shape))
        self.modes = np.stack([np.broadcast_to(lat.kx, lat.shape)[self.sel],
                               np.broadcast_to(lat.ky, lat.shape)[self.sel]], axis=1)
        absn = np.sqrt(lat.k2.astype(float))
        W = self._start_state(absn)
        self._start_shadow(W)
        self._absn_sel = absn[self.sel]
        initial = float(np.max(np.abs(self.xi[:, self.sel]) * self._absn_sel)) if R else 0.0
        self.xi = be.asarray(self.xi)                     # the state lives on the backend from here on
        self.guard_bound = GUARD_FACTOR * max(1.0, initial)
        self.step = 0
        self._start_estimators()

    def _start_state(self, absn):
        """ξ(0): flat (or rough with init_amplitude), or the stationary law of an OU rate (init sce|bare).
        Returns the stationary draws W (standard complex normal, own stream (seed, (i, 2))) that --init sce|bare
        and the shadow's start share, so that ξ(0) = ζ(0) when both use one rate (None if neither needs them)."""
        cfg, lat, R = self.cfg, self.lat, self.R
        if cfg.init_amplitude > 0:
            for r, i in enumerate(self.indices):
                rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(cfg.seed, spawn_key=(i, 1))))
                z = rng.standard_normal((2,) + lat.shape)
                self.xi[r] = (z[0] + 1j * z[1]) * math.sqrt(0.5) * cfg.init_amplitude / np.where(absn > 0, absn, 1)
            self.xi *= lat.mask
            lat.hermitian_column(self.xi)
        W = None
        if cfg.init != "flat" or cfg.shadow != "none":
            W = np.stack([stationary_normals(lat, cfg.seed, i) for i in self.indices]) if R else \
                np.zeros((0,) + lat.shape, complex)
        if cfg.init != "flat":
            self.xi[...] = W * (stationary_amplitude(lat, self.rate(cfg.init)) * math.sqrt(cfg.init_scale))
        return W

    def _start_shadow(self, W):
        """The shadow OU process ζ (control variate), complex128 whatever the precision, from W."""
        cfg, lat = self.cfg, self.lat
        self.cv = cfg.shadow != "none"
        if self.cv:
            self.shadow_rate = self.rate(cfg.shadow)
            E, sig = ou_coefficients(lat, self.shadow_rate, cfg.dt)
            be = self.be
            self._zE, self._zsig = be.asarray(pair(E)), be.asarray(pair(sig))     # (fvk.numerics.backend.mul_pair)
            self.zeta = be.asarray(W * stationary_amplitude(lat, self.shadow_rate))
            self._ztmp = be.zeros(self.zeta.shape, self.zeta.dtype)
        else:
            self.shadow_rate = self.zeta = self._zE = self._zsig = self._ztmp = None

    def _start_estimators(self):
        """The correlator (multi-tau for dynamic runs, with the shadow's modes and the cross sums) or the static
        accumulator, and the Poisson estimator of S(0) with a control variate."""
        cfg, R, m, cv = self.cfg, self.R, self.m, self.cv
        #: the samples' precision: the state's (a single-precision state's correlator products and block sums are
        #: float32, the shadow's modes rounded to it; every total stays float64)
        self._sample_real = np.float32 if cfg.precision == "single" else np.float64
        #: the shadow's own estimate S_shadow (the external control): controls "all"
        external = cv and cfg.controls == "all"
        n = self.size                                # the estimators' columns: whole compact layouts
        nauto = 2 if external else 1                 # auto-correlated layouts: ξ (and the shadow's)
        if cfg.observables == "dynamic":
            width = 2 * n if cv else n               # the shadow's values follow the real ones
            # with the shadow: also Re<ξ(t0) conj ζ(t0 + t)> (the lag control, docs/methods/model.md §13)
            cross = (slice(n, 2 * n), slice(0, n)) if cv else None
            levels = levels_for(cfg.max_lag_samples, cfg.lags_per_level)
            # with the lag control: each lag's zero lags over its own t0 (ξ's and the cross), docs/methods/model.md §13
            self.estimator = MultiTau(R, width, levels, cfg.lags_per_level, cross=cross, auto=nauto * n,
                                      own=n if cv else 0, dtype=self._sample_real)
        else:
            width = nauto * n
            self.estimator = StaticAccumulator(R, width)
        #: the result columns (of the m independent modes each, :meth:`result`): plain, shadow, cross
        self.columns = result_columns(m, external, cv and cfg.observables == "dynamic")
        self._sample_buf = np.empty((R, width), np.result_type(self._sample_real, np.complex64))
        #: Poisson-equation control variate of S(0) at the shadow's rate (docs/methods/model.md §13)
        self.poisson = None
        if self.cv:
            c = 1.0 / -np.expm1(-2.0 * self.shadow_rate[self.sel] * cfg.dt)
            psig = self.stepper.sigma[self.sel]                         # the state's precision, as the step uses it
            self.poisson = Poisson(R, c, psig.astype(np.float64), self.sel_idx, n)
            self._xi_host = np.empty((R, n), self.xi.dtype)         # the state, when not sampled
            #: (re², im²) of the state at step _sq_step (compact), in one of two buffers (a step's start and end)
            self._sq = [np.empty((R, 2 * n)) for _ in range(2)]
            self._sq_i, self._sq_step = 0, -1

    def _squares(self, sample=None):
        """(re², im²) of the state now, compact (R, 2·size): from ``sample`` (its first ``size`` complex columns,
        taken this step), kept for the step if asked again, else taken now."""
        if sample is None and self._sq_step == self.step:
            return self._sq[self._sq_i]
        if sample is None:
            self.be.copy_to_host(self.xi.reshape(self.R, -1), self._xi_host)
            sample = self._xi_host
        self._sq_i ^= 1
        v = sample[:, :self.size].view(sample.real.dtype)
        np.multiply(v, v, out=self._sq[self._sq_i], dtype=np.float64)      # exact: the state's values squared
        self._sq_step = self.step
        return self._sq[self._sq_i]

    def rate(self, kind: str) -> np.ndarray:
        """The OU rate named ``kind`` ("sce": lattice SCE Γ_n, "bare": g|n|^4), compact layout."""
        if kind == "sce":
            from fvk.theory import sce
            rate = sce.solve_compact(self.lat, self.cfg.g)
            K = self.lat.K
            rate[K + 1:, 0] = rate[K:0:-1, 0]       # even in n to the bit (the solver's FFTs are not)
            return rate
        if kind == "bare":
            return np.where(self.lat.mask, self.cfg.g * self.lat.k2.astype(float) ** 2, 0.0)
        raise ValueError(f"unknown rate {kind!r}")

    def shadow_exact(self, t) -> np.ndarray:
        """Exact S of the shadow at lag times ``t``: |n|²/(2Γ_n) e^{−Γ_n t}, compact (Q, 2K+1, K+1)."""
        rate = self.shadow_rate
        return shadow_exact(stationary_amplitude(self.lat, rate) ** 2, rate, t)

    # ------------------------------------------------------------------ stepping
    def _sampling(self, step: int) -> bool:
        k = step - self.cfg.burn_steps
        return k >= 0 and k % self.cfg.sample_every == 0

    def independent(self, a, axis=-1):
        """The independent modes of estimator columns: ``a`` with ``axis`` made of whole compact layouts
        (c·size values) -> the same with c·m values, the m independent modes of each layout."""
        a = np.moveaxis(np.asarray(a), axis, -1)
        a = a.reshape(a.shape[:-1] + (-1, self.size))[..., self.sel_idx]
        return np.moveaxis(a.reshape(a.shape[:-2] + (-1,)), -1, axis)

    def _poisson_step(self, normals):
        """After a sampled step: the step's noise-carrying array and standard normals to the Poisson estimator."""
        self.poisson.step(self.be.to_host(self.scheme.predictor(self.stepper, self.xi)), normals)

    def _maybe_sample(self):
        if self._sampling(self.step):
            s, n, be = self._sample_buf, self.size, self.be
            be.copy_to_host(self.xi.reshape(self.R, -1), s[:, :n])
            if s.shape[1] > n:                       # the shadow, rounded to the state's precision
                be.copy_to_host(self.zeta.reshape(self.R, -1), s[:, n:])
            self.estimator.push(s.view(self._sample_real))
            if self.poisson is not None:
                self._squares(s)

    def advance(self, n: int) -> None:
        """Take ``n`` steps (sampling the estimator on its schedule)."""
        scheme, st, xi, noise, be = self.scheme, self.stepper, self.xi, self.noise, self.be
        cv, zeta, zE, zsig, ztmp = self.cv, self.zeta, self._zE, self._zsig, self._ztmp
        xp = be.xp
        if self.step == 0:
            self._maybe_sample()
        with be.errstate(over="ignore", invalid="ignore"):   # divergence is caught by check()
            for _ in range(n):
                host_normals = noise.next()                   # drawn on the host: the same on any backend
                normals = be.asarray(host_normals)
                track = self.poisson is not None and self._sampling(self.step)
                if track:
                    self.poisson.start(self._squares())
                scheme.step(st, xi, normals)
                if track:
                    self._poisson_step(host_normals)
                if cv:                      # exact OU step on the same Z (same operations as eem's)
                    mul_pair(xp, zeta, zE, zeta)
                    mul_pair(xp, normals, zsig, ztmp)
                    xp.add(zeta, ztmp, out=zeta)
                self.step += 1
                self._maybe_sample()
                if track:
                    self.poisson.end(self._squares())
                if self.step % GUARD_EVERY == 0:
                    self.check()

    def check(self) -> None:
        """Raise :class:`Divergence` if the state is non-finite or exploding."""
        a = np.abs(self.be.to_host(self.xi)[:, self.sel]) * self._absn_sel
        bad = ~np.isfinite(a)
        if bad.any():
            # report the non-finite mode of largest |n| (the stiff ones go first)
            rs, js = np.nonzero(bad)
            pick = np.argmax(self._absn_sel[js])
            r, j = rs[pick], js[pick]
            value = math.nan
        else:
            r, j = np.unravel_index(np.argmax(a), a.shape)
            value = float(a[r, j])
            if value <= self.guard_bound:
                return
        cfg = self.cfg
        try:
            safe = DIVERGED_FRACTION * min(predicted_dt_max(cfg), cfg.dt)
        except Exception:                      # never let the estimate hide the message
            safe = cfg.dt / 4
        err = Divergence(self.step, self.step * cfg.dt, tuple(int(v) for v in self.modes[j]),
                         self.indices[r], value, cfg.dt, safe)
        if cfg.init_amplitude > 10 and self.step <= 4 * GUARD_EVERY:
            err.args = (str(err) + f"; or --init-amplitude {cfg.init_amplitude:g} is too large (the cubic term "
                        "grows as its cube: a sheet this rough explodes in the first steps at any practical dt)",)
        if cfg.product == "aliased":
            err.args = (str(err) + f"; or the aliased product (grid_M {cfg.grid_M} < 4K+1 = {4 * cfg.K + 1}) is "
                        "unstable: it is not the gradient of an energy, and a smaller dt need not help",)
        raise err

    # ------------------------------------------------------------------ checkpoints
    def get_state(self) -> dict:
        """{"step", "shared": {...}, "realisations": {index: {"xi", "rng", "est"}}}."""
        est = self.estimator.get_state()
        per = self.estimator.PER_REALISATION
        if self.poisson is not None:
            est = {**est, **self.poisson.get_state()}
            per = {**per, **self.poisson.PER_REALISATION}
        rng = self.noise.get_state()
        xi = self.be.to_host(self.xi)
        zeta = self.be.to_host(self.zeta) if self.cv else None
        recs = {}
        for r, i in enumerate(self.indices):
            recs[i] = {"xi": xi[r].copy(), "rng": rng[r],
                       "est": {k: np.take(est[k], r, axis=ax).copy() for k, ax in per.items()}}
            if self.cv:
                recs[i]["zeta"] = zeta[r].copy()
        shared = {k: np.asarray(v).copy() for k, v in est.items() if k not in per}
        shared["step"] = np.int64(self.step)
        return {"step": self.step, "shared": shared, "realisations": recs}

    def set_state(self, payload: dict) -> None:
        per = self.estimator.PER_REALISATION
        if self.poisson is not None:
            per = {**per, **self.poisson.PER_REALISATION}
        recs = payload["realisations"]
        est = {k: np.asarray(v) for k, v in payload["shared"].items() if k != "step"}
        for k, ax in per.items():
            if any(k not in recs[i]["est"] for i in self.indices):
                raise ValueError(f"checkpoint has no {k} for this run's estimators")
            est[k] = np.stack([np.asarray(recs[i]["est"][k]) for i in self.indices], axis=ax)
        self.estimator.set_state(est)
        if self.poisson is not None:
            if "poisson_n" not in est:
                raise ValueError("checkpoint has no Poisson-estimator state")
            self.poisson.set_state(est)
            self._sq_step = -1                       # the squares of the restored state are taken afresh
        self.noise.set_state([recs[i]["rng"] for i in self.indices])
        be = self.be
        for r, i in enumerate(self.indices):
            self.xi[r] = be.asarray(recs[i]["xi"])
            if self.cv:
                if "zeta" not in recs[i]:
                    raise ValueError(f"checkpoint has no shadow state for realisation {i}")
                self.zeta[r] = be.asarray(recs[i]["zeta"])
        self.step = int(payload["step"])

    def result(self):
        """(lags in steps, sums (R, Q, c·m), counts (Q,)) of the estimator: the independent modes of its c blocks of
        columns (:attr:`columns`)."""
        lags, sums, counts = self.estimator.result()
        return lags * self.cfg.sample_every, self.independent(sums), counts
