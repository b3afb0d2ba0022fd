"""Running one ensemble: the declared configuration, the ensemble, the MPI driver, checkpoints.

config      RunConfig, the one declared configuration (fields, help, units, validation)
engine      Ensemble: state, integrator, noise, correlators and the control-variate shadow
driver      run(): MPI distribution, signals, progress, checkpoints, the run file
checkpoint  HDF5 checkpoints (atomic, hashed against the configuration)
"""

from fvk.run.config import ConfigError, RunConfig

__all__ = ["RunConfig", "ConfigError", "run"]


def __getattr__(name):  # fvk.run.run without importing MPI/h5py at package import
    if name == "run":
        from fvk.run.driver import run

        return run
    raise AttributeError(f"module 'fvk.run' has no attribute {name!r}")
