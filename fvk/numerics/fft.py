"""FFT plans between fixed arrays: pyfftw (FFTW) when installed, numpy otherwise.

Every transform here is *unnormalised* (FFTW's convention); callers fold the 1/M²
of the forward transform into their kernels.  A plan is made once per shape and then
executed on the same arrays in place of allocations in the time loop.

Planning effort (``effort``): ``"estimate"`` (FFTW_ESTIMATE, the default) picks plans
deterministically, and its results are bit-identical across batch sizes, so a run gives the
same bits on any number of MPI ranks and after any resume (tests/test_mpi.py).
``"measure"`` (FFTW_MEASURE) chooses plans by timing, so by itself two processes may pick
different algorithms and differ in the last bits.  The run driver makes it deterministic: one
process plans, its *wisdom* (:func:`export_wisdom`) is given to every rank and stored in the
checkpoint, and every plan is then made from that wisdom alone (FFTW_WISDOM_ONLY), for
single-realisation problems only (fvk.numerics.nonlinear.PerRealisation), so batch size and rank count
do not change the plan.
"""

from __future__ import annotations


import numpy as np

import importlib.util

#: pyfftw is installed (imported on first use: it brings scipy.fft and dask, half a second that every
#: ``fvk`` command, ``--help`` included, paid at start-up)
HAVE_FFTW = importlib.util.find_spec("pyfftw") is not None

__all__ = ["HAVE_FFTW", "empty", "zeros", "Plan", "backend_name", "forget_wisdom"]


def _pyfftw():
    import pyfftw       # noqa: PLC0415 - on first use only

    return pyfftw


def forget_wisdom() -> None:
    """Forget FFTW's accumulated wisdom (nothing without pyfftw)."""
    if HAVE_FFTW:
        _pyfftw().forget_wisdom()

#: planning efforts by name
EFFORTS = {"estimate": "FFTW_ESTIMATE", "measure": "FFTW_MEASURE"}


def export_wisdom() -> tuple:
    """FFTW's accumulated wisdom (a tuple of bytes), () without pyfftw."""
    return tuple(_pyfftw().export_wisdom()) if HAVE_FFTW else ()


def import_wisdom_only(wisdom) -> None:
    """Forget all of FFTW's wisdom and import ``wisdom`` (plans asked for with ``wisdom_only`` then use it
    alone: fvk.numerics.backend.NumpyBackend.use_wisdom)."""
    if not HAVE_FFTW:
        return
    lib = _pyfftw()
    lib.forget_wisdom()
    lib.import_wisdom(tuple(bytes(w) for w in wisdom))


def backend_name(backend: str | None = None) -> str:
    b = backend or ("fftw" if HAVE_FFTW else "numpy")
    if b == "fftw" and not HAVE_FFTW:
        raise RuntimeError("pyfftw is not installed; use backend='numpy'")
    if b not in ("fftw", "numpy"):
        raise ValueError(f"unknown FFT backend {b!r} (fftw or numpy)")
    return b


def empty(shape, dtype, backend="numpy"):
    if backend == "fftw":
        return _pyfftw().empty_aligned(shape, dtype)
    return np.empty(shape, dtype)


def zeros(shape, dtype, backend="numpy"):
    a = empty(shape, dtype, backend)
    a[...] = 0
    return a


class Plan:
    """An unnormalised transform ``src -> dst`` over ``axes``.

    kind : 'r2c' (forward real), 'c2r' (backward to real, last axis length ``n``),
           'c2c_f' / 'c2c_b' (complex forward / backward).
    ``src`` is preserved by every kind except 'c2r' over two axes (FFTW destroys it).  ``wisdom_only``: an
    FFTW "measure" plan from the imported wisdom alone (FFTW_WISDOM_ONLY).
    """

    def __init__(self, src, dst, axes, kind, backend="numpy", n=None, effort="estimate", wisdom_only=False):
        self.src, self.dst, self.axes, self.kind, self.n = src, dst, tuple(axes), kind, n
        self.backend = backend
        if backend == "fftw":
            direction = "FFTW_FORWARD" if kind in ("r2c", "c2c_f") else "FFTW_BACKWARD"
            flags = [EFFORTS[effort]]
            if effort == "measure" and wisdom_only:
                flags.append("FFTW_WISDOM_ONLY")
            if kind == "c2r" and len(self.axes) > 1:
                flags.append("FFTW_DESTROY_INPUT")
            self._p = _pyfftw().FFTW(src, dst, axes=self.axes, direction=direction,
                                  flags=tuple(flags), threads=1)
        else:
            self._p = None

    def __call__(self):
        if self._p is not None:
            self._p.execute()
            return
        s, d, ax = self.src, self.dst, self.axes
        if self.kind == "r2c":
            d[...] = np.fft.rfftn(s, axes=ax)
        elif self.kind == "c2c_f":
            d[...] = np.fft.fftn(s, axes=ax)
        elif self.kind == "c2c_b":
            d[...] = np.fft.ifftn(s, axes=ax, norm="forward")
        elif self.kind == "c2r":
            shape = [s.shape[a] for a in ax[:-1]] + [self.n]
            d[...] = np.fft.irfftn(s, s=shape, axes=ax, norm="forward")
        else:  # pragma: no cover
            raise ValueError(self.kind)
