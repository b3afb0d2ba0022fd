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

Layers (imports point one way): fvk.numerics ← fvk.theory ← fvk.run (+ fvk.io) ← fvk.sweep,
fvk.studies ← fvk.cli.  README "Layout" and docs/model.md describe them.
"""

__version__ = "0.1.0"

from fvk.numerics.integrators import REGISTRY  # noqa: E402
from fvk.numerics.lattice import Lattice  # noqa: E402
from fvk.numerics.nonlinear import nonlinear_term, stretching_energy  # noqa: E402
from fvk.run.config import ConfigError, RunConfig  # noqa: E402

__all__ = ["__version__", "nonlinear_term", "stretching_energy", "Lattice", "RunConfig", "ConfigError",
           "REGISTRY"]
