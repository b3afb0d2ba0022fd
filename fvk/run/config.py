"""Run configuration: one dataclass, validated at the public boundary.

Every invalid value raises :class:`ConfigError` naming the option and the reason; the
CLI turns it into a one-line message and exit code 2.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, fields

__all__ = ["RunConfig", "ConfigError", "load_yaml_options"]


class ConfigError(ValueError):
    """A bad option: ``option`` is its CLI spelling, the message says why."""

    def __init__(self, option: str, reason: str):
        self.option, self.reason = option, reason
        super().__init__(f"{option}: {reason}")


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run's result (and so its checkpoint hash)."""

    K: int = 8                       #: lattice half-width, modes |nx|,|ny| <= K
    g: float = 0.1                   #: bending parameter g >= 0
    dt: float = 2e-4                 #: time step
    t_total: float = 20.0            #: simulated time, burn-in included
    t_burn: float = 2.0              #: burn-in discarded before measuring
    realisations: int = 4            #: independent realisations in this run
    seed: int = 0                    #: run seed; realisation r uses SeedSequence(seed, spawn_key=(r,))
    integrator: str = "eem"          #: a name from fvk.numerics.integrators.REGISTRY
    scene: str = "full"              #: "full" or "linear" (cubic term off)
    observables: str = "dynamic"     #: "dynamic" (S_n(t)) or "static" (S_n(0) only)
    cutoff: str = "square"           #: "square" |nx|,|ny|<=K or "disk" |n|<=n_max
    n_max: float | None = None       #: disk radius (default K)
    M: int | None = None             #: real-space grid (default fastest exact size)
    sample_every: int = 1            #: correlator sampling interval in steps
    lags_per_level: int = 16         #: multi-tau lags per level
    init_amplitude: float = 0.0      #: with init "flat": initial ξ_n = amplitude·|n|^-1·Z (0: flat sheet)
    init: str = "flat"               #: "flat" (or random, see init_amplitude), "sce" or "bare": ξ drawn
                                     #: from the stationary Gaussian S_n = |n|²/(2Γ_n) of the OU process
                                     #: at the lattice SCE rate Γ_n or at the bare rate g|n|^4 (g > 0)
    control_variate: str = "auto"    #: "none", "sce" or "bare": a shadow OU process at that rate on the
                                     #: same noise; the run file's S is then S^ξ − (S^ζ − S^ζ_exact);
                                     #: "auto": "sce" in the full scene, "none" in the linear one
    fft_planning: str = "estimate"   #: "estimate" (FFTW_ESTIMATE) or "measure" (FFTW_MEASURE plans from
                                     #: wisdom shared by every rank and kept in the checkpoint; ~10 % faster at R = 1)
    precision: str = "double"        #: "double" (float64, the tested default) or "single" (float32
                                     #: state and FFTs; correlator sums stay float64; docs/README)

    # ------------------------------------------------------------------ derived
    @property
    def n_steps(self) -> int:
        return int(round(self.t_total / self.dt))

    @property
    def shadow(self) -> str:
        """The control variate actually used: "auto" is "sce" in the full scene, "none" in the linear."""
        if self.control_variate == "auto":
            return "sce" if self.scene == "full" else "none"
        return self.control_variate

    @property
    def burn_steps(self) -> int:
        return int(round(self.t_burn / self.dt))

    def hash(self) -> str:
        """SHA-256 of the configuration (what a checkpoint must match)."""
        return hashlib.sha256(json.dumps(self.as_dict(), sort_keys=True).encode()).hexdigest()

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    # ------------------------------------------------------------------ validation
    def validate(self) -> "RunConfig":
        from fvk.numerics.integrators import REGISTRY

        def need(cond, option, reason):
            if not cond:
                raise ConfigError(option, reason)

        def finite(v):
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

        need(isinstance(self.K, int) and not isinstance(self.K, bool) and self.K >= 1, "--K",
             f"must be an integer >= 1, got {self.K!r}")
        need(self.K <= 512, "--K", f"{self.K} is beyond what this engine is built for (<= 512)")
        need(finite(self.g) and self.g >= 0, "--g", f"must be a finite number >= 0, got {self.g!r}")
        need(self.g <= 1e30, "--g", f"{self.g!r} is beyond 1e30: the bending rate g|n|^4 would overflow")
        need(finite(self.dt) and self.dt > 0, "--dt", f"must be a finite number > 0, got {self.dt!r}")
        need(finite(self.t_total) and self.t_total > 0, "--t-total", f"must be > 0, got {self.t_total!r}")
        need(finite(self.t_burn) and self.t_burn >= 0, "--t-burn", f"must be >= 0, got {self.t_burn!r}")
        need(self.t_burn < self.t_total, "--t-burn",
             f"burn-in {self.t_burn} must be shorter than --t-total {self.t_total}")
        need(self.n_steps - self.burn_steps >= 1, "--t-total",
             f"leaves no measured step after burn-in at dt={self.dt} (t_total - t_burn < dt)")
        need(self.n_steps <= 10**12, "--t-total", f"{self.n_steps} steps is more than 1e12")
        need(isinstance(self.realisations, int) and self.realisations >= 1, "--realisations",
             f"must be an integer >= 1, got {self.realisations!r}")
        need(isinstance(self.seed, int) and 0 <= self.seed < 2**63, "--seed",
             f"must be an integer in [0, 2^63) (it is stored as a 64-bit attribute), got {self.seed!r}")
        need(self.integrator in REGISTRY, "--integrator",
             f"unknown integrator {self.integrator!r} (choose from {', '.join(sorted(REGISTRY))})")
        need(self.scene in ("full", "linear"), "--scene", f"must be 'full' or 'linear', got {self.scene!r}")
        need(self.observables in ("dynamic", "static"), "--observables",
             f"must be 'dynamic' or 'static', got {self.observables!r}")
        need(self.cutoff in ("square", "disk"), "--cutoff", f"must be 'square' or 'disk', got {self.cutoff!r}")
        if self.n_max is not None:
            need(self.cutoff == "disk", "--n-max", "only applies to --cutoff disk")
            need(finite(self.n_max) and 1 <= self.n_max <= self.K * math.sqrt(2), "--n-max",
                 f"must lie in [1, K*sqrt(2)] = [1, {self.K*math.sqrt(2):.4g}], got {self.n_max!r}")
        if self.M is not None:
            need(isinstance(self.M, int) and self.M >= 4 * self.K + 1, "--M",
                 f"grid {self.M!r} is below 4K+1 = {4*self.K+1}: the cubic term would alias")
            need(self.M <= 16 * self.K + 64, "--M", f"grid {self.M} is far above the exact size 4K+1 = "
                 f"{4 * self.K + 1}: larger grids add cost and nothing else (at most 16K+64)")
        need(isinstance(self.sample_every, int) and self.sample_every >= 1, "--sample-every",
             f"must be an integer >= 1, got {self.sample_every!r}")
        need(self.sample_every <= self.n_steps - self.burn_steps, "--sample-every",
             f"{self.sample_every} steps is longer than the measured part of the run "
             f"({self.n_steps - self.burn_steps} steps)")
        need(isinstance(self.lags_per_level, int) and self.lags_per_level >= 4 and self.lags_per_level % 2 == 0,
             "--lags-per-level", f"must be an even integer >= 4, got {self.lags_per_level!r}")
        need(self.lags_per_level <= 1024, "--lags-per-level", f"{self.lags_per_level} is above 1024 (memory and time "
             "grow with it; 16 resolves every decay)")
        need(self.realisations <= 10**6, "--realisations", f"{self.realisations} is above 1e6 per run")
        need(self.fft_planning in ("estimate", "measure"), "--fft-planning",
             f"must be 'estimate' or 'measure', got {self.fft_planning!r}")
        need(self.precision in ("double", "single"), "--precision",
             f"must be 'double' or 'single', got {self.precision!r}")
        need(finite(self.init_amplitude) and self.init_amplitude >= 0, "--init-amplitude",
             f"must be a finite number >= 0, got {self.init_amplitude!r}")
        need(self.init in ("flat", "sce", "bare"), "--init", f"must be 'flat', 'sce' or 'bare', got {self.init!r}")
        need(self.init == "flat" or self.init_amplitude == 0, "--init-amplitude",
             f"only applies to --init flat (got --init {self.init})")
        need(self.control_variate in ("auto", "none", "sce", "bare"), "--control-variate",
             f"must be 'auto', 'none', 'sce' or 'bare', got {self.control_variate!r}")
        for opt, v in (("--init", self.init), ("--control-variate", self.shadow)):
            need(v != "bare" or self.g > 0, opt, "'bare' needs g > 0 (the bare rate g|n|^4 is 0 at g = 0)")
        return self

    @classmethod
    def from_options(cls, options: dict) -> "RunConfig":
        """Build from a dict with underscore keys; unknown keys are refused by name."""
        known = {f.name: f for f in fields(cls)}
        for key in options:
            if key not in known:
                raise ConfigError(key, f"unknown option (known: {', '.join(known)})")
        values = {}
        for key, v in options.items():
            if v is None:
                continue
            values[key] = _coerce(key, v, known[key].type)
        return cls(**values).validate()


def _coerce(key, v, typ):
    typ = str(typ)
    opt = "--" + key.replace("_", "-")
    try:
        if typ.startswith("int"):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            if isinstance(v, str):
                v = int(float(v)) if float(v).is_integer() else v
            if not isinstance(v, int) or isinstance(v, bool):
                raise ConfigError(opt, f"must be an integer, got {v!r}")
            return v
        if typ.startswith("float"):
            if isinstance(v, bool):
                raise ConfigError(opt, f"must be a number, got {v!r}")
            return float(v)
        if typ.startswith("str"):
            return str(v)
    except (TypeError, ValueError) as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(opt, f"cannot read {v!r} as {typ.split()[0]}") from None
    return v


def load_yaml_options(path: str) -> dict:
    """Options from a YAML mapping (keys with '-' or '_'); clear errors for bad files."""
    import yaml

    try:
        with open(path) as fh:
            data = yaml.safe_load(fh)
    except OSError as e:
        raise ConfigError("--config", f"cannot read {path}: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise ConfigError("--config", f"{path} is not valid YAML: {str(e).splitlines()[0]}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError("--config", f"{path} must hold a mapping of option: value")
    return {str(k).replace("-", "_"): v for k, v in data.items()}
