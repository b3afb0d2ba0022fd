"""FFTW wisdom shared by every rank and run of a sweep (``fft_planning: measure``): measured once, saved, and
imported by each so that all make the same plans (the checkpoint carries it, so a resume plans alike too)."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["read_wisdom", "write_wisdom", "shared_wisdom"]


def read_wisdom(path):
    """FFTW wisdom saved by :func:`write_wisdom` (a tuple of bytes)."""
    with np.load(path) as z:
        return tuple(z[f"w{j}"].tobytes() for j in range(len(z.files)))


def write_wisdom(path, wisdom):
    """Save wisdom atomically (temporary file in the same folder, rename)."""
    from fvk.io import atomic_write

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **{f"w{j}": np.frombuffer(w, np.uint8) for j, w in enumerate(wisdom)})

    atomic_write(path, write)


def shared_wisdom(cfg, comm, payload, be, wisdom_file=None):
    """For ``fft_planning: measure``: the FFTW wisdom every rank plans from (the checkpoint's on a
    resume, else ``wisdom_file`` if it exists, else rank 0 measures single-realisation plans once and
    saves them to ``wisdom_file``, holding a lock on its folder so that runs started together share one
    wisdom), imported on every rank into the backend ``be``; None otherwise.  Its
    plans are then made from this wisdom alone, so they are the same on every rank, in every batch and
    after every resume."""
    from fvk.numerics import fft

    if cfg.fft_planning != "measure" or be.fft_name != "fftw":
        return None
    def measure():
        from fvk.run.engine import lattice_of
        from fvk.numerics.nonlinear import CubicTerm

        fft.forget_wisdom()
        real = np.float32 if cfg.precision == "single" else np.float64
        CubicTerm(lattice_of(cfg), 1, backend="fftw", dtype=real, effort="measure")   # a fresh backend: timed
        return fft.export_wisdom()

    w = None
    if comm.Get_rank() == 0:
        if payload is not None and payload.get("fftw_wisdom"):
            w = tuple(payload["fftw_wisdom"])
        elif wisdom_file:
            # runs started together (a sweep's first jobs) must not each measure and write their own wisdom:
            # the first to hold the folder's lock writes it, the others wait and read it
            from fvk.io import folder_lock

            with folder_lock(os.path.dirname(os.path.abspath(wisdom_file))):
                if os.path.exists(wisdom_file):
                    w = read_wisdom(wisdom_file)
                else:
                    w = measure()
                    write_wisdom(wisdom_file, w)
        else:
            w = measure()
    w = comm.bcast(w, root=0)
    be.use_wisdom(w)
    return w
