"""fvk — simulation and SCE theory of the overdamped dynamic Föppl–von Kármán equation.

Public API
----------
nonlinear_term(xi)        the cubic term N[ξ] (exact, production code path)
stretching_energy(xi)     ½ Σ |P_q|²/|q|^4
Lattice                   modes, layouts, shells (fvk.numerics.lattice)
RunConfig, ConfigError    the one declared run configuration (fvk.run.config)
fvk.run.run               run an ensemble and write its NetCDF file (MPI-aware)
fvk.theory.sce            self-consistent expansion theory on the lattice
REGISTRY                  registered integrators (fvk.numerics.integrators)

Layers (imports point one way): fvk.numerics ← fvk.theory ← fvk.run (+ fvk.io, fvk.estimators) ← fvk.sweep,
fvk.studies ← fvk.paper ← fvk.cli.  docs/contributing/layout.md and docs/methods/model.md describe them.
"""

__version__ = "0.4.0"

__all__ = ["__version__", "nonlinear_term", "stretching_energy", "Lattice", "RunConfig", "ConfigError",
           "REGISTRY"]

#: where each public name lives; imported on first use, so that ``fvk`` (and the command line, which
#: installs its signal handlers first thing) starts without loading numpy and FFTW
_LAZY = {"REGISTRY": "fvk.numerics.integrators", "Lattice": "fvk.numerics.lattice",
         "nonlinear_term": "fvk.numerics.nonlinear", "stretching_energy": "fvk.numerics.nonlinear",
         "RunConfig": "fvk.run.config", "ConfigError": "fvk.run.config"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fvk' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_LAZY))
