"""The one declared run configuration.

Each field of :class:`RunConfig` is declared once, with :func:`option` (default, help text, units,
long_name, choices).  From that declaration come the ``fvk simulate`` flags and their help
(fvk.cli.simulate), the ``--config`` keys, the options the workflow passes to every job and the
checks of its schema (tests/test_workflow.py), and the run file's global attributes (fvk.io).
A RunConfig validates itself on construction: every invalid value raises :class:`ConfigError`
naming the flag and the reason; the CLI turns it into one line and exit code 2.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
from dataclasses import dataclass, fields

__all__ = ["RunConfig", "ConfigError", "integer_string"]


class ConfigError(ValueError):
    """A bad option: ``option`` is its CLI spelling, the message says why."""

    def __init__(self, option: str, reason: str):
        self.option, self.reason = option, reason
        super().__init__(f"{option}: {reason}")


#: the largest lattice half-width the engine (and the SCE solver) is built for
K_LIMIT = 512

#: the run options `fvk theory` takes (the lattice and g): the workflow's theory jobs get these of the sweep's
THEORY_OPTIONS = ("K", "g", "cutoff", "n_max")


def _one_of(choices) -> str:
    q = [repr(c) for c in choices]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " or " + q[-1]


def option(default, help: str, *, units: str = "1", choices=None, long_name: str | None = None,
           record_default: bool = True):
    """A declared RunConfig field: its default, one-line ``help`` (CLI and schema), CF ``units`` (every
    option is dimensionless in the model's units, docs/methods/model.md §1) and ``long_name`` (NetCDF), and
    ``choices`` for a string option (a tuple, or a callable giving one).  ``record_default=False``: the
    field is left out of :meth:`RunConfig.as_dict` (run-file attributes, checkpoint hash) while it has its
    default, so an option added later keeps the records of earlier runs (kept runs, checkpoints) valid."""
    return dataclasses.field(default=default, metadata={"help": help, "units": units, "choices": choices,
                                                         "long_name": long_name or help.split(";")[0],
                                                         "record_default": record_default})


def _finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _integer(v):
    return isinstance(v, int) and not isinstance(v, bool)


_DIGITS = re.compile(r"\s*[+-]?\d+\s*")


def integer_string(v: str) -> int | None:
    """The integer a string names, exactly: a run of digits as it is (no rounding through float above 2**53), a
    float literal of integral value ('1e3', '3.0') through float; None where it names no integer."""
    if _DIGITS.fullmatch(v):
        return int(v)
    try:
        x = float(v)
    except ValueError:
        return None
    return int(x) if math.isfinite(x) and x.is_integer() else None


def _integrators():
    from fvk.numerics.integrators import REGISTRY

    return tuple(sorted(REGISTRY))


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run's result (and so its checkpoint hash).

    This declaration is the one source of the run options: ``fvk simulate`` makes a flag of
    every field (``--t-total`` for ``t_total``), the workflow passes every field it sets, the
    workflow schema is checked against it (tests/test_workflow.py), and every run file carries
    every field as a global attribute of the same name.  A ``RunConfig`` validates itself on
    construction and raises :class:`ConfigError` naming the flag.
    """

    K: int = option(6, "lattice half-width: modes |nx|, |ny| <= K")
    g: float = option(0.1, "bending parameter g >= 0 of the linear rate g|n|^4")
    dt: float = option(2e-4, "time step")
    t_total: float = option(20.0, "simulated time, burn-in included")
    t_burn: float = option(2.0, "burn-in time discarded before measuring")
    realisations: int = option(4, "independent realisations in this run (spread over the MPI ranks)")
    seed: int = option(0, "run seed; realisation r draws from SeedSequence(seed, spawn_key=(r,))")
    integrator: str = option("eem", "time integrator (see `fvk integrators`)", choices=_integrators)
    scene: str = option("full", "full, or linear (cubic term off: exact OU statistics)", choices=("full", "linear"))
    observables: str = option("dynamic", "dynamic (S_n(t)) or static (S_n(0) only)", choices=("dynamic", "static"))
    cutoff: str = option("square", "lattice: square |nx|,|ny| <= K (n_max = K*sqrt(2)) or disk |n| <= n_max",
                         choices=("square", "disk"))
    n_max: float | None = option(None, "disk radius n_max (cutoff disk only; default K)")
    grid_M: int | None = option(None, "real-space grid M per axis (default: fastest even size >= 4K+1, exact)")
    product: str = option("exact", "cubic term: exact (grid_M >= 4K+1: the triple sum), or aliased (allows grid_M "
                                   "below 4K+1: NOT the triple sum; only to bracket codes whose product aliases)",
                          choices=("exact", "aliased"), record_default=False)
    sample_every: int = option(1, "correlator sampling interval in steps (the run file's sampling_interval "
                                  "is sample_every*dt)")
    lags_per_level: int = option(16, "multi-tau lags per level (even, >= 4)")
    max_lag: float | None = option(None, "largest lag of S_n(t) to reach, in time units (dynamic runs; default: "
                                         "a tenth of the measured time t_total - t_burn); the multi-tau "
                                         "correlator reaches at least this", record_default=False)
    init_amplitude: float = option(0.0, "with init flat: initial xi_n = amplitude*|n|^-1*Z (0: a flat sheet)")
    init: str = option("flat", "start: flat (see init_amplitude), or the stationary Gaussian S_n = |n|^2/(2 Gamma_n) "
                               "of the OU process at the lattice SCE rate (sce) or the bare rate g|n|^4 (bare)",
                       choices=("flat", "sce", "bare"))
    init_scale: float = option(1.0, "with init sce|bare: the start's variance times this, S_n = scale*|n|^2/(2 Gamma_n) "
                                    "(the simulated S sits 1.1-1.45 x above the SCE's at the slow shells of K = 20: a "
                                    "scaled start relaxes less; docs/results/budget.md)",
                               record_default=False)
    control_variate: str = option("auto", "shadow OU process on the same noise at the sce or bare rate; the run "
                                          "file's S is then S_plain - (S_shadow - S_shadow_exact); auto: sce in "
                                          "the full scene, none in the linear one",
                                  choices=("auto", "none", "sce", "bare"))
    controls: str = option("all", "with a shadow (control_variate sce|bare): all (the shadow's own S_shadow, the "
                                  "external control, beside the internal controls S_cross and S_poisson), or internal "
                                  "(S_cross and S_poisson alone, what the fits' S_xfit uses: no S_shadow, a third less "
                                  "correlator work)", choices=("all", "internal"), record_default=False)
    fft_planning: str = option("estimate", "FFTW plans: estimate, or measure (plans from wisdom shared by every "
                                           "rank and kept in the checkpoint; ~10 % faster at one realisation "
                                           "per rank)", choices=("estimate", "measure"))
    precision: str = option("double", "double (float64, the tested default) or single (float32 state and FFTs; "
                                      "correlator sums stay float64)", choices=("double", "single"))

    def __post_init__(self):
        self.validate()

    @classmethod
    def declared(cls) -> dict:
        """{name: dataclasses.Field} of every option, in declaration order."""
        return {f.name: f for f in fields(cls)}

    @staticmethod
    def flag(name: str) -> str:
        """The command-line spelling of a field: t_total -> --t-total (grid_M -> --grid-M)."""
        return "--" + name.replace("_", "-")

    @classmethod
    def json_schema(cls, name: str) -> dict:
        """The JSON-schema entry of a field (type, enum, description) that the workflow schema must
        carry (tests/test_workflow.py checks workflow/schemas/config.schema.yaml against it)."""
        f = cls.declared()[name]
        kind = {"int": "integer", "float": "number", "str": "string"}[str(f.type).split()[0]]
        entry = {"type": [kind, "null"] if f.default is None else kind, "description": f.metadata["help"]}
        if cls.choices(name):
            entry["enum"] = list(cls.choices(name))
        return entry

    @classmethod
    def choices(cls, name: str) -> tuple | None:
        c = cls.declared()[name].metadata["choices"]
        return c() if callable(c) else c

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

    @property
    def max_lag_samples(self) -> float:
        """The largest lag the correlator must reach, in samples (``max_lag``, or a tenth of the measured time)."""
        if self.max_lag is not None:
            return self.max_lag / (self.dt * self.sample_every)
        return (self.n_steps - self.burn_steps) / self.sample_every / 10.0

    def hash(self) -> str:
        """SHA-256 of the configuration (what a checkpoint must match)."""
        return hashlib.sha256(json.dumps(self.as_dict(), sort_keys=True).encode()).hexdigest()

    def as_dict(self) -> dict:
        """Every option, less those declared ``record_default=False`` while at their default."""
        d = dataclasses.asdict(self)
        for name, f in self.declared().items():
            if not f.metadata["record_default"] and d[name] == f.default:
                del d[name]
        return d

    # ------------------------------------------------------------------ validation
    def validate(self) -> "RunConfig":
        """Check every field (called on construction); raise :class:`ConfigError` naming the flag."""
        self._validate_lattice()
        self._validate_times()
        self._validate_run()
        return self

    def _need(self, cond, name, reason):
        if not cond:
            raise ConfigError(self.flag(name), reason)

    def _validate_lattice(self):
        """Choices of the string options, K, the lattice's own rules (fvk.numerics.lattice), the grid."""
        from fvk.numerics.lattice import GeometryError, check_geometry

        need, finite, integer = self._need, _finite, _integer
        for name in self.declared():                      # string options: one of the declared choices
            choices = self.choices(name)
            if choices is not None:
                v = getattr(self, name)
                need(v in choices, name, f"must be {_one_of(choices)}, got {v!r}")
        need(integer(self.K) and self.K >= 1, "K", f"must be an integer >= 1, got {self.K!r}")
        need(self.K <= K_LIMIT, "K", f"{self.K} is beyond what this engine is built for (<= {K_LIMIT})")
        need(self.n_max is None or finite(self.n_max), "n_max", f"must be a finite number, got {self.n_max!r}")
        need(self.grid_M is None or integer(self.grid_M), "grid_M", f"must be an integer, got {self.grid_M!r}")
        try:                                              # the lattice's own rules (one place: Lattice)
            check_geometry(self.K, self.cutoff, self.n_max, self.grid_M, aliased=self.product == "aliased")
        except GeometryError as e:
            hint = " (--product aliased allows it, for studies)" if e.aliases else ""
            need(False, {"M": "grid_M"}.get(e.param, e.param), e.reason + hint)
        need(self.product == "exact" or self.grid_M is not None, "product",
             "aliased needs an explicit --grid-M (the default grid is exact)")
        if self.grid_M is not None:
            need(self.grid_M <= 16 * self.K + 64, "grid_M", f"grid {self.grid_M} is far above the exact size 4K+1 = "
                 f"{4 * self.K + 1}: larger grids add cost and nothing else (at most 16K+64)")

    def _validate_times(self):
        """g, dt, t_total, t_burn and the step counts they make."""
        need, finite = self._need, _finite
        need(finite(self.g) and self.g >= 0, "g", f"must be a finite number >= 0, got {self.g!r}")
        need(self.g <= 1e30, "g", f"{self.g!r} is beyond 1e30: the bending rate g|n|^4 would overflow")
        need(finite(self.dt) and self.dt > 0, "dt", f"must be a finite number > 0, got {self.dt!r}")
        need(finite(self.t_total) and self.t_total > 0, "t_total", f"must be > 0, got {self.t_total!r}")
        need(finite(self.t_burn) and self.t_burn >= 0, "t_burn", f"must be >= 0, got {self.t_burn!r}")
        for name in ("t_total", "t_burn"):               # before anything counts steps: t/dt can overflow
            ratio = getattr(self, name) / self.dt
            need(math.isfinite(ratio) and ratio <= 1e12, name if getattr(self, name) > 1e6 else "dt",
                 f"--{name.replace('_', '-')} / --dt = {ratio:.3g} steps is more than 1e12")
        need(self.t_burn < self.t_total, "t_burn",
             f"burn-in {self.t_burn} must be shorter than --t-total {self.t_total}")
        need(self.n_steps - self.burn_steps >= 1, "t_total",
             f"leaves no measured step after burn-in at dt={self.dt} (t_total - t_burn < dt)")

    def _validate_run(self):
        """Realisations, seed, sampling, lags, the start and the control variate."""
        need, finite, integer = self._need, _finite, _integer
        need(integer(self.realisations) and self.realisations >= 1, "realisations",
             f"must be an integer >= 1, got {self.realisations!r}")
        need(self.realisations <= 10**6, "realisations", f"{self.realisations} is above 1e6 per run")
        need(integer(self.seed) and 0 <= self.seed < 2**63, "seed",
             f"must be an integer in [0, 2^63) (it is stored as a 64-bit attribute), got {self.seed!r}")
        need(integer(self.sample_every) and self.sample_every >= 1, "sample_every",
             f"must be an integer >= 1, got {self.sample_every!r}")
        need(self.sample_every <= self.n_steps - self.burn_steps, "sample_every",
             f"{self.sample_every} steps is longer than the measured part of the run "
             f"({self.n_steps - self.burn_steps} steps)")
        need(integer(self.lags_per_level) and self.lags_per_level >= 4 and self.lags_per_level % 2 == 0,
             "lags_per_level", f"must be an even integer >= 4, got {self.lags_per_level!r}")
        need(self.lags_per_level <= 1024, "lags_per_level", f"{self.lags_per_level} is above 1024 (memory and "
             "time grow with it; 16 resolves every decay)")
        if self.max_lag is not None:
            measured_time = (self.n_steps - self.burn_steps) * self.dt
            need(finite(self.max_lag) and self.max_lag > 0, "max_lag",
                 f"must be a finite number > 0 (time units), got {self.max_lag!r}")
            need(self.max_lag <= measured_time, "max_lag",
                 f"{self.max_lag:g} is longer than the measured time t_total - t_burn = {measured_time:g}")
            need(self.observables == "dynamic", "max_lag", "only applies to --observables dynamic")
        need(finite(self.init_amplitude) and self.init_amplitude >= 0, "init_amplitude",
             f"must be a finite number >= 0, got {self.init_amplitude!r}")
        need(self.init == "flat" or self.init_amplitude == 0, "init_amplitude",
             f"only applies to --init flat (got --init {self.init})")
        need(finite(self.init_scale) and self.init_scale > 0, "init_scale",
             f"must be a finite number > 0, got {self.init_scale!r}")
        need(self.init != "flat" or self.init_scale == 1, "init_scale",
             f"only applies to --init sce or bare (got --init {self.init})")
        need(self.controls == "all" or self.shadow != "none", "controls",
             f"{self.controls} needs a shadow (--control-variate sce or bare; this run has none)")
        for name, v in (("init", self.init), ("control_variate", self.shadow)):
            need(v != "bare" or self.g > 0, name, "'bare' needs g > 0 (the bare rate g|n|^4 is 0 at g = 0)")

    @classmethod
    def sweep_keys(cls, sweep) -> list[str]:
        """The run options a sweep configuration sets: every declared field it holds but g and seed (each job's own)."""
        return [f for f in cls.declared() if f not in ("g", "seed") and f in sweep]

    @classmethod
    def of_sweep(cls, sweep, **run) -> "RunConfig":
        """One run of a sweep configuration (a dict as read from its YAML): every option it sets
        (:meth:`sweep_keys`), then ``run`` (g, seed, or any option in place of the file's), checked as
        :meth:`from_options` checks them."""
        return cls.from_options({**{k: sweep[k] for k in cls.sweep_keys(sweep)}, **run})

    @classmethod
    def from_options(cls, options: dict) -> "RunConfig":
        """Build from a dict with underscore keys; unknown keys are refused by name."""
        import difflib

        known = cls.declared()
        for key in options:
            if key not in known:
                near = difflib.get_close_matches(key, list(known), n=1) or \
                    [k for k in known if k.lower().endswith("_" + key.lower())]
                hint = f"did you mean {near[0]!r}? " if near else ""
                raise ConfigError(key, f"unknown option ({hint}known: {', '.join(known)})")
        values = {}
        for key, v in options.items():
            if v is None:
                continue
            values[key] = _coerce(key, v, known[key].type)
        return cls(**values)


def _coerce(key, v, typ):
    typ = str(typ)
    opt = RunConfig.flag(key)
    try:
        if typ.startswith("int"):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            if isinstance(v, str) and integer_string(v) is not None:
                v = integer_string(v)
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

