"""The array backend of the step: where its arrays live, how they are made and transformed.

The time step (cubic term, integrator, shadow, the sampled modes) takes everything that depends on
the array library from one :class:`ArrayBackend`: the array module ``xp`` its arithmetic runs in,
buffers (``empty``/``zeros``), coefficients moved from the host (``asarray``), FFT plans (``plan``, with
the FFTW wisdom state of this backend), values brought back to the host (``to_host``: the correlator,
the divergence guard and checkpoints live there) and floating-point error state (``errstate``).  The
noise is drawn on the host from each realisation's own seeded stream whatever the backend (so a
realisation's noise does not depend on it) and handed over with ``asarray``.

``numpy`` is the tested backend (pyfftw plans, numpy's FFT without pyfftw).  Another library is one
module that subclasses :class:`ArrayBackend` and calls :func:`register` (e.g. CuPy: ``xp = cupy``,
plans from ``cupy.fft``, ``to_host = cupy.asnumpy``); tests/test_backend.py runs every registered
backend whose library is installed against numpy.
"""

from __future__ import annotations

import contextlib

import numpy as np

from fvk.numerics import fft

__all__ = ["ArrayBackend", "NumpyBackend", "BACKENDS", "register", "as_backend", "pair", "mul_pair"]

#: the real dtype of each complex one (the float view of a complex array)
_REAL = {np.dtype(np.complex128): np.float64, np.dtype(np.complex64): np.float32}


def pair(r, dtype=None) -> np.ndarray:
    """The real host array ``r`` (..., n) with every value twice along its last axis (..., 2n): the multiplier
    of a complex array's float view (re, im interleaved), for :func:`mul_pair`."""
    return np.repeat(np.asarray(r, dtype), 2, axis=-1)


def mul_pair(xp, c, r2, out):
    """``out = c · r`` for complex ``c`` and ``out`` (last axis contiguous) and a real multiplier r given as its
    :func:`pair` ``r2``, computed on the float views: the values a complex-by-real multiply gives (bit for bit, but
    for the sign of a zero and which non-finite value), without numpy's mixed complex-real loop, which casts r to
    complex in a buffer (2-3 x slower at these sizes).  ``r2`` may be of another precision than ``c`` or ``out``
    (one cast, as the mixed multiply made)."""
    xp.multiply(c.view(_REAL[c.dtype]), r2, out=out.view(_REAL[out.dtype]))


class ArrayBackend:
    """What the step needs of an array library.  Subclasses set ``name`` and ``xp``."""

    name: str = ""
    xp = None

    def empty(self, shape, dtype):
        return self.xp.empty(shape, dtype)

    def zeros(self, shape, dtype):
        return self.xp.zeros(shape, dtype)

    def asarray(self, a, dtype=None):
        """A host array (or scalar) as this backend's array."""
        return self.xp.asarray(a, dtype=dtype)

    def to_host(self, a) -> np.ndarray:
        """This backend's array as a numpy array (no copy where it already is one)."""
        return np.asarray(a)

    def copy_to_host(self, a, out) -> None:
        """The backend array ``a`` into the host array ``out`` of its shape (cast to its dtype): the sampled
        state, once per sample."""
        out[...] = self.to_host(a)

    def plan(self, src, dst, axes, kind, n=None, effort="estimate"):
        """An unnormalised transform ``src -> dst`` (:class:`fvk.numerics.fft.Plan`'s kinds)."""
        raise NotImplementedError

    def errstate(self, **kw):
        return contextlib.nullcontext()

    @property
    def fft_name(self) -> str:
        """The FFT library's name, as run files record it."""
        raise NotImplementedError


class NumpyBackend(ArrayBackend):
    """numpy arrays; FFTs by pyfftw (``fft="fftw"``, the default when installed) or numpy.

    With FFTW, "measure" plans are made from this backend's imported wisdom alone once
    :meth:`use_wisdom` has been called (the driver does, so that every rank plans alike)."""

    name = "numpy"
    xp = np

    def __init__(self, fft_backend: str | None = None):
        self._fft = fft.backend_name(fft_backend)
        self.wisdom_only = False

    @property
    def fft_name(self) -> str:
        return self._fft

    def empty(self, shape, dtype):
        return fft.empty(shape, dtype, self._fft)

    def zeros(self, shape, dtype):
        return fft.zeros(shape, dtype, self._fft)

    def asarray(self, a, dtype=None):
        return np.asarray(a, dtype=dtype)

    def copy_to_host(self, a, out) -> None:
        np.copyto(out, a, casting="same_kind")      # the shadow's complex128 rounded into a single-precision sample

    def plan(self, src, dst, axes, kind, n=None, effort="estimate"):
        return fft.Plan(src, dst, axes, kind, backend=self._fft, n=n, effort=effort, wisdom_only=self.wisdom_only)

    def errstate(self, **kw):
        return np.errstate(**kw)

    def use_wisdom(self, wisdom) -> None:
        """Forget FFTW's wisdom, import ``wisdom`` and make this backend's "measure" plans from it alone."""
        if self._fft == "fftw":
            fft.import_wisdom_only(wisdom)
            self.wisdom_only = True


#: backends by name: name -> factory(fft_backend) -> ArrayBackend
BACKENDS: dict = {}


def register(name: str, factory) -> None:
    if name in BACKENDS:
        raise ValueError(f"array backend {name!r} is registered already")
    BACKENDS[name] = factory


register("numpy", NumpyBackend)


def as_backend(backend=None) -> ArrayBackend:
    """``backend`` as an :class:`ArrayBackend`: one already (returned as is), or the name of an FFT library
    ("fftw", "numpy", None: the best installed) for the numpy backend."""
    if isinstance(backend, ArrayBackend):
        return backend
    return NumpyBackend(backend)
