"""The cubic term N_n = ½ Σ V ξ ξ ξ of the FvK equation, pseudo-spectrally and exactly.

    P   = ξ_xx ξ_yy − ξ_xy²                      (modes up to 2K per axis)
    χ_q = P_q / |q|^4,  χ_0 = 0
    N   = ξ_xx χ_yy + ξ_yy χ_xx − 2 ξ_xy χ_xy   truncated to the lattice

On an M x M grid with M >= 4K+1 no product aliases, so this equals the triple sum with
kernel V = δ_{n,l1+l2+l3} |n×l1|² |l2×l3|² / |n−l1|^4 to round-off (tests/test_nonlinear.py).

Cost per evaluation: 3 inverse transforms of ξ's second derivatives and 1 forward
transform of N, both *pruned* (ξ occupies K+1 of the M//2+1 columns, N is needed only
there: the column stage runs on K+1 columns), plus 1 forward (P) and 3 inverse (χ's
derivatives) full 2-D real transforms.
"""

from __future__ import annotations

import functools

import numpy as np

from fvk.numerics.backend import as_backend, mul_pair, pair
from fvk.numerics.lattice import Lattice

__all__ = ["CubicTerm", "PerRealisation", "make_cubic_term", "nonlinear_term", "stretching_energy"]


def _chi_kernels(M: int, f8) -> np.ndarray:
    """χ's derivative kernels (−qx², −qy², 2 qx qy)/|q|⁴ on the r2c grid of q, with the forward 1/M² folded in; the
    −2 of the ξ_xy χ_xy term is folded into the third kernel; 0 at q = 0."""
    qx = np.fft.fftfreq(M, 1.0 / M).round()[:, None]
    qy = np.arange(M // 2 + 1, dtype=f8)[None, :]
    q4 = (qx**2 + qy**2) ** 2
    with np.errstate(divide="ignore"):
        inv = np.where(q4 > 0, 1.0 / np.where(q4 > 0, q4, 1.0), 0.0) / M**2
    return np.stack(np.broadcast_arrays(-qx**2 * inv, -qy**2 * inv, 2.0 * qx * qy * inv)).astype(f8)


class CubicTerm:
    """Batched evaluator of N[ξ] with preallocated buffers and FFT plans.

    Parameters
    ----------
    lattice : Lattice
    R : int
        Number of realisations evaluated together.
    backend : fvk.numerics.backend.ArrayBackend, or the FFT library's name for numpy ("fftw", "numpy")

    Call ``term(xi, out)`` with ``xi, out : complex arrays of the backend, shape (R, 2K+1, K+1)``
    (compact layout, :mod:`fvk.numerics.lattice`).
    """

    def __init__(self, lattice: Lattice, R: int, backend: str | None = None, dtype=np.float64,
                 effort: str = "estimate"):
        self.lat = lat = lattice
        self.R = R
        self.be = be = as_backend(backend)
        self.xp = be.xp
        self.backend = be.fft_name
        K, M = lat.K, lat.M
        Mh = M // 2 + 1
        self.M, self.Mh = M, Mh
        f8 = np.dtype(dtype)
        if f8 not in (np.float64, np.float32):
            raise ValueError(f"dtype must be float64 or float32, not {f8}")
        c16 = np.result_type(f8, np.complex64)
        self.dtype = f8
        kx, ky = lat.kx.astype(f8), lat.ky.astype(f8)

        def plan(src, dst, axes, kind, n=None):
            return be.plan(src, dst, axes, kind, n=n, effort=effort)

        # ξ's second derivatives: multipliers (−kx², −ky², −kx ky), compact layout; this and every real
        # multiplier of a complex array below is kept as its pair (fvk.numerics.backend.mul_pair)
        self._dmult = be.asarray(pair(np.stack(np.broadcast_arrays(-kx**2, -ky**2, -kx * ky)).astype(f8)))
        # stage 1 (column transforms along x on K+1 columns) keeps its input: the rows
        # off the lattice are zero once and stay zero
        self._xs = be.zeros((3, R, M, K + 1), c16)
        self._xmid = be.zeros((3, R, M, Mh), c16)          # columns > K stay zero
        self._xreal = be.empty((3, R, M, M), f8)
        self._p1 = plan(self._xs.reshape(3 * R, M, K + 1), self._xmid.reshape(3 * R, M, Mh)[:, :, :K + 1],
                        axes=(1,), kind="c2c_b")
        self._p2 = plan(self._xmid.reshape(3 * R, M, Mh), self._xreal.reshape(3 * R, M, M), axes=(2,), kind="c2r", n=M)
        # P and its forward transform
        self._preal = be.empty((R, M, M), f8)
        self._pspec = be.empty((R, M, Mh), c16)
        self._p3 = plan(self._preal, self._pspec, axes=(1, 2), kind="r2c")
        # χ's derivatives (rewritten whole each call, so the c2r may destroy its input)
        self._cspec = be.empty((3, R, M, Mh), c16)
        self._creal = be.empty((3, R, M, M), f8)
        self._p4 = plan(self._cspec.reshape(3 * R, M, Mh), self._creal.reshape(3 * R, M, M), axes=(1, 2), kind="c2r",
                        n=M)
        # N: rows along y on the full grid, then columns along x on K+1 columns only
        self._nreal = be.empty((R, M, M), f8)
        self._nmid = be.empty((R, M, Mh), c16)
        self._nout = be.empty((R, M, K + 1), c16)
        self._p5 = plan(self._nreal, self._nmid, axes=(2,), kind="r2c")
        self._p6 = plan(self._nmid[:, :, :K + 1], self._nout, axes=(1,), kind="c2c_f")
        self._tmp = be.empty((R, M, M), f8)

        self._ckern = be.asarray(pair(_chi_kernels(M, f8)))
        self._pscale = 1.0 / M**2
        # output scaling and lattice mask (disk cutoff), compact layout
        self._nscale = be.asarray(pair((lat.mask / M**2).astype(f8)))
        self.n_fft = 8

    # -------------------------------------------------------------- pieces
    def _derivatives(self, xi):
        """ξ_xx, ξ_yy, ξ_xy on the grid -> self._xreal (3, R, M, M)."""
        K, M = self.lat.K, self.M
        xs, xp = self._xs, self.xp
        mul_pair(xp, xi[None, :, :K + 1], self._dmult[:, None, :K + 1], xs[:, :, :K + 1])
        mul_pair(xp, xi[None, :, K + 1:], self._dmult[:, None, K + 1:], xs[:, :, M - K:])
        self._p1()
        self._p2()
        return self._xreal

    def _p_real(self, xi):
        xp = self.xp
        d = self._derivatives(xi)
        xp.multiply(d[0], d[1], out=self._preal)
        xp.multiply(d[2], d[2], out=self._tmp)
        xp.subtract(self._preal, self._tmp, out=self._preal)
        return d

    def __call__(self, xi: np.ndarray, out: np.ndarray) -> np.ndarray:
        """N[ξ] for a batch: ``xi, out`` complex, shape (R, 2K+1, K+1)."""
        K, M = self.lat.K, self.M
        xp = self.xp
        d = self._p_real(xi)
        self._p3()
        mul_pair(xp, self._pspec[None], self._ckern[:, None], self._cspec)
        self._p4()
        c = self._creal
        n, t = self._nreal, self._tmp
        xp.multiply(d[0], c[1], out=n)
        xp.multiply(d[1], c[0], out=t)
        xp.add(n, t, out=n)
        xp.multiply(d[2], c[2], out=t)
        xp.add(n, t, out=n)
        self._p5()
        self._p6()
        no = self._nout
        mul_pair(xp, no[:, :K + 1], self._nscale[:K + 1], out[:, :K + 1])
        mul_pair(xp, no[:, M - K:], self._nscale[K + 1:], out[:, K + 1:])
        self.lat.hermitian_column(out)
        return out

    def stretching_energy(self, xi: np.ndarray) -> np.ndarray:
        """½ Σ_{q≠0} |P_q|²/|q|^4 over the full q plane, per realisation, shape (R,)."""
        self._p_real(xi)
        self._p3()
        M, Mh = self.M, self.Mh
        P = self.be.to_host(self._pspec) * self._pscale
        qx = np.fft.fftfreq(M, 1.0 / M).round()[:, None]
        qy = np.arange(Mh)[None, :]
        q4 = ((qx**2 + qy**2) ** 2).astype(float)
        w = np.where(qy == 0, 1.0, 2.0) * (q4 > 0)
        if M % 2 == 0:
            w[:, -1] = np.where(q4[:, -1] > 0, 1.0, 0.0)
        return 0.5 * np.sum(w * np.abs(P) ** 2 / np.where(q4 > 0, q4, 1.0), axis=(-2, -1))


class PerRealisation:
    """N[ξ] for a batch as R single-realisation :class:`CubicTerm` evaluations.

    Every realisation then runs the plans of one and the same single-realisation problem, so
    with FFTW_MEASURE plans made from shared wisdom the result of a realisation does not depend on
    the batch size (and so not on the number of MPI ranks).
    """

    def __init__(self, lattice: Lattice, R: int, backend: str | None = None, dtype=np.float64,
                 effort: str = "measure"):
        self.lat, self.R = lattice, R
        self.terms = [CubicTerm(lattice, 1, backend=backend, dtype=dtype, effort=effort) for _ in range(R)]
        self.be = self.terms[0].be if self.terms else as_backend(backend)
        self.backend = self.be.fft_name
        self.n_fft = 8

    def __call__(self, xi, out):
        for r, term in enumerate(self.terms):
            term(xi[r:r + 1], out[r:r + 1])
        return out

    def stretching_energy(self, xi):
        return np.concatenate([t.stretching_energy(xi[r:r + 1]) for r, t in enumerate(self.terms)])


def make_cubic_term(lattice: Lattice, R: int, backend: str | None = None, dtype=np.float64,
                    effort: str = "estimate"):
    """The batched term for "estimate" planning, the per-realisation one for "measure"."""
    be = as_backend(backend)
    if effort == "measure" and be.fft_name == "fftw":
        return PerRealisation(lattice, R, backend=be, dtype=dtype, effort=effort)
    return CubicTerm(lattice, R, backend=be, dtype=dtype)


@functools.lru_cache(maxsize=16)
def _cached_term(K, cutoff, n_max, M, backend):
    return CubicTerm(Lattice(K, cutoff=cutoff, n_max=n_max, M=M), R=1, backend=backend)


def _compact_input(xi, cutoff, n_max, M, backend):
    xi = np.asarray(xi)
    if xi.ndim != 2 or xi.shape[0] != xi.shape[1] or xi.shape[0] % 2 != 1:
        raise ValueError(f"xi must have shape (2K+1, 2K+1), got {xi.shape}")
    K = (xi.shape[0] - 1) // 2
    term = _cached_term(K, cutoff, n_max, M, as_backend(backend).fft_name)
    lat = term.lat
    scale = max(np.abs(xi).max(), 1e-300)
    if np.abs(xi - np.conj(xi[::-1, ::-1])).max() > 1e-12 * scale or abs(xi[K, K]) > 1e-12 * scale:
        raise ValueError("xi must be Hermitian (xi[K-nx, K-ny] == conj xi[K+nx, K+ny]) with xi[K, K] == 0")
    c = np.ascontiguousarray(lat.to_compact(xi), dtype=np.complex128)[None] * lat.mask
    return term, c


def nonlinear_term(xi: np.ndarray, cutoff: str = "square", n_max: float | None = None,
                   M: int | None = None, backend: str | None = None) -> np.ndarray:
    """The cubic term N[ξ] of one Hermitian field, by the production code path.

    Parameters
    ----------
    xi : complex ndarray, shape (2K+1, 2K+1)
        ``xi[K+nx, K+ny] = ξ_n``, Hermitian, ``xi[K, K] = 0``.
    cutoff, n_max : lattice truncation (see :class:`fvk.numerics.lattice.Lattice`); modes outside
        the cutoff are ignored in the input and zero in the output.
    M : real-space grid (default: the fastest exact size).

    Returns
    -------
    complex ndarray, shape (2K+1, 2K+1), same layout.
    """
    term, c = _compact_input(xi, cutoff, n_max, M, backend)
    out = np.empty_like(c)
    term(c, out)
    return term.lat.to_centred(out[0])


def stretching_energy(xi: np.ndarray, cutoff: str = "square", n_max: float | None = None,
                      M: int | None = None, backend: str | None = None) -> float:
    """½ Σ_{q≠0} |P_q|²/|q|^4 for one Hermitian field in the centred layout."""
    term, c = _compact_input(xi, cutoff, n_max, M, backend)
    return float(term.stretching_energy(c)[0])
