"""Lattice of Fourier modes and the real-space grid that makes the cubic term exact.

Layouts
-------
Three layouts of the same Hermitian field ξ_n (ξ_{-n} = conj ξ_n, ξ_0 = 0) appear:

*centred*  shape (2K+1, 2K+1), ``a[K + nx, K + ny] = ξ_n`` — the user-facing layout
           of :func:`fvk.nonlinear_term` and of the output files (dims ``nx, ny``).
*compact*  shape (..., 2K+1, K+1), the half plane ny >= 0 with rows in FFT order
           (row i holds nx = i for i <= K and nx = i - (2K+1) for i > K).  This is the
           simulation state; Hermitian symmetry is only a constraint on column ny = 0.
*grid*     shape (..., M, M//2+1), the rfft2 layout of an M x M real-space grid.

Normalisation (docs/methods/model.md §2): ξ(r_j) = Σ_n ξ_n e^{i n·r_j} is the *unnormalised* inverse
transform of the grid array; coefficients of a real-space product f are rfft2(f)/M².
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Lattice", "GeometryError", "check_geometry", "fast_grid_size", "min_exact_grid"]

#: prime factors whose FFTs FFTW handles with its fast codelets
FAST_PRIMES = (2, 3, 5, 7)


def min_exact_grid(K: int) -> int:
    """Smallest grid M with no aliasing in P = ξxx ξyy − ξxy² and in [ξ, χ] (docs/methods/model.md §2)."""
    return 4 * K + 1


def _is_smooth(m: int) -> bool:
    for p in FAST_PRIMES:
        while m % p == 0:
            m //= p
    return m == 1


def fast_grid_size(lower: int) -> int:
    """Smallest even 7-smooth integer ``>= lower``.

    Even sizes give rfft layouts without a lone odd column and, measured with FFTW on
    this project's machines, an 84-point grid is ~1.4x faster than the minimal 81
    (benchmarks/RESULTS.md).  The choice is deterministic on purpose: every MPI rank and
    every resumed run must pick the same M, or results stop being reproducible.
    """
    m = max(2, int(lower))
    while not (m % 2 == 0 and _is_smooth(m)):
        m += 1
    return m


class GeometryError(ValueError):
    """A lattice that cannot be built: ``param`` is K, cutoff, n_max or M, ``reason`` says why; ``aliases``:
    the grid is refused only because the product would alias (an aliased product may allow it)."""

    def __init__(self, param: str, reason: str, aliases: bool = False):
        self.param, self.reason, self.aliases = param, reason, aliases
        super().__init__(f"{param}: {reason}")


def check_geometry(K, cutoff: str = "square", n_max=None, M=None, aliased: bool = False) -> None:
    """The rules of a lattice, in one place (Lattice, RunConfig and ``fvk theory`` use them).

    Raises :class:`GeometryError` for K < 1, an unknown cutoff, an n_max outside [1, K√2] or given
    for the square (whose n_max is K√2), or a grid M below 4K+1 (unless ``aliased``) or below 2K+2.
    """
    if isinstance(K, bool) or not isinstance(K, (int, np.integer)) or K < 1:
        raise GeometryError("K", f"must be an integer >= 1, got {K!r}")
    if cutoff not in ("square", "disk"):
        raise GeometryError("cutoff", f"must be 'square' or 'disk', got {cutoff!r}")
    if n_max is not None:
        if cutoff != "disk":
            raise GeometryError("n_max", "only applies to --cutoff disk (the square's n_max is K*sqrt(2))")
        if not (math.isfinite(n_max) and 1.0 <= n_max <= K * math.sqrt(2.0)):
            raise GeometryError("n_max", f"must lie in [1, K*sqrt(2)] = [1, {K*math.sqrt(2):.4g}], got {n_max!r}")
    if M is not None:
        if M < min_exact_grid(K) and not aliased:
            raise GeometryError("M", f"grid {M!r} is below 4K+1 = {min_exact_grid(K)}: the cubic term would alias",
                                aliases=True)
        if M < 2 * K + 2:
            raise GeometryError("M", f"grid {M} cannot hold the lattice (need M >= 2K+2 = {2*K+2})")


@dataclass(frozen=True)
class Lattice:
    """Modes |nx|, |ny| <= K (``cutoff="square"``) or |n| <= n_max (``cutoff="disk"``).

    Parameters
    ----------
    K : int
        Half-width of the square of modes; the state has (2K+1) x (K+1) complex entries.
    cutoff : {"square", "disk"}
    n_max : float, optional
        Disk radius (default K); only for the disk.  After construction ``n_max`` is the
        lattice's radius: the disk's, or K√2 for the square (the paper's n_max).
    M : int, optional
        Real-space grid per axis.  Default: :func:`fast_grid_size` of 4K+1.
    aliased : bool
        Allow M < 4K+1 (the cubic term is then *not* the triple sum; for studies only).
    """

    K: int
    cutoff: str = "square"
    n_max: float | None = None
    M: int | None = None
    aliased: bool = False
    # derived, filled in __post_init__
    kx: np.ndarray = field(init=False, repr=False, compare=False)
    ky: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        K = self.K
        check_geometry(K, self.cutoff, self.n_max, self.M, self.aliased)
        n_max = K * math.sqrt(2.0) if self.cutoff == "square" else float(K if self.n_max is None else self.n_max)
        object.__setattr__(self, "n_max", n_max)
        M = fast_grid_size(min_exact_grid(K)) if self.M is None else int(self.M)
        object.__setattr__(self, "M", M)
        kx = np.fft.fftfreq(2 * K + 1, 1.0 / (2 * K + 1)).round().astype(np.int64)[:, None]
        ky = np.arange(K + 1, dtype=np.int64)[None, :]
        object.__setattr__(self, "kx", kx)
        object.__setattr__(self, "ky", ky)

    # ------------------------------------------------------------------ compact layout
    @property
    def shape(self) -> tuple[int, int]:
        """Shape of the compact (half-plane) state of one realisation."""
        return (2 * self.K + 1, self.K + 1)

    @property
    def k2(self) -> np.ndarray:
        """|n|², compact layout, int64."""
        return self.kx**2 + self.ky**2

    @property
    def mask(self) -> np.ndarray:
        """True on modes that evolve: inside the cutoff, not the origin; ny = 0 with nx < 0
        included (they mirror nx > 0).  Compact layout, bool."""
        k2 = self.k2
        m = k2 > 0
        if self.cutoff == "disk":
            m &= k2 <= self.n_max**2 * (1 + 1e-12)
        return m

    @property
    def weight(self) -> np.ndarray:
        """Multiplicity of each compact entry in a sum over the full lattice
        (2 for ny > 0, standing for ±n; 1 on the ny = 0 column; 0 off the lattice)."""
        w = np.where(self.ky > 0, 2.0, 1.0) * self.mask
        return w

    @property
    def independent(self) -> np.ndarray:
        """True on one representative of each ±n pair (ny > 0, or ny = 0 and nx > 0)."""
        return self.mask & ((self.ky > 0) | (self.kx > 0))

    @property
    def n_modes(self) -> int:
        """Number of evolving modes in the full lattice (both members of each ±n pair)."""
        return int(self.weight.sum())

    def hermitian_column(self, a: np.ndarray) -> None:
        """Impose ξ_{(-nx,0)} = conj ξ_{(nx,0)} and ξ_0 = 0 in place (compact layout; any array library)."""
        K = self.K
        col = a[..., :, 0]
        np.conjugate(col[..., K:0:-1], out=col[..., K + 1:])    # a ufunc: other libraries' arrays dispatch it
        col[..., 0] = 0.0

    # ------------------------------------------------------------------ conversions
    def to_compact(self, centred: np.ndarray) -> np.ndarray:
        """(…, 2K+1, 2K+1) centred -> (…, 2K+1, K+1) compact."""
        K = self.K
        c = np.asarray(centred)
        if c.shape[-2:] != (2 * K + 1, 2 * K + 1):
            raise ValueError(f"expected trailing shape {(2*K+1, 2*K+1)}, got {c.shape[-2:]}")
        rows = (self.kx[:, 0] + K)
        return c[..., rows, K:]

    def to_centred(self, compact: np.ndarray, hermitian: bool = True) -> np.ndarray:
        """(…, 2K+1, K+1) compact -> (…, 2K+1, 2K+1) centred.

        ``hermitian=True`` fills ny < 0 with conj(ξ_{-n}) (a field); ``False`` mirrors the
        values without conjugation (a real, even observable such as S_n).
        """
        K = self.K
        c = np.asarray(compact)
        out = np.zeros(c.shape[:-2] + (2 * K + 1, 2 * K + 1), dtype=c.dtype)
        rows = self.kx[:, 0] + K
        out[..., rows, K:] = c
        # ny < 0: value at (nx, ny) = f(value at (-nx, -ny))
        upper = out[..., :, K + 1:]                       # ny = 1..K
        mirrored = upper[..., ::-1, ::-1]                 # (-nx, -ny) for ny = -K..-1
        out[..., :, :K] = np.conj(mirrored) if hermitian else mirrored
        return out

    def centred_coords(self) -> np.ndarray:
        """Integer coordinates −K..K of the centred layout."""
        return np.arange(-self.K, self.K + 1)

    def centred_modes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(nx, ny, keep) on the centred layout, each shape (2K+1, 2K+1): integer components and
        True on the lattice's modes (inside the cutoff, not the origin)."""
        r = self.centred_coords()
        nx, ny = np.meshgrid(r, r, indexing="ij")
        keep = (nx != 0) | (ny != 0)
        if self.cutoff == "disk":
            keep &= nx**2 + ny**2 <= self.n_max**2 * (1 + 1e-12)
        return nx, ny, keep

    # ------------------------------------------------------------------ shells
    def shells(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distinct |n|² of the lattice (n_sh of them: the number of shells).

        Returns
        -------
        n : ndarray, shape (n_sh,)   shell radii |n|
        index : ndarray, shape (2K+1, K+1)  shell index of each compact entry (−1 off lattice)
        n_modes : ndarray, shape (n_sh,)  number of lattice modes (full plane) in each shell
        """
        k2 = self.k2
        w = self.weight
        vals = np.unique(k2[w > 0])
        index = np.full(k2.shape, -1, dtype=np.int64)
        pos = np.searchsorted(vals, k2)
        on = w > 0
        index[on] = pos[on]
        n_modes = np.bincount(index[on], weights=w[on], minlength=len(vals)).round().astype(np.int64)
        return np.sqrt(vals.astype(float)), index, n_modes

    def shell_average(self, values: np.ndarray) -> np.ndarray:
        """Mode-count weighted shell average of (…, 2K+1, K+1) -> (…, n_sh).

        One pass over the modes sorted by shell (``np.add.reduceat``): O(modes) at any K (a loop over
        the ≈ K²/2 shells, each scanning every mode, took 4 s per field at K = 256 and O(K⁴))."""
        n, index, n_modes = self.shells()
        w = self.weight
        on = w > 0
        idx = index[on]
        order = np.argsort(idx, kind="stable")
        starts = np.searchsorted(idx[order], np.arange(len(n)))      # every shell holds a mode
        v = (np.asarray(values)[..., on] * w[on]).astype(np.float64, copy=False)[..., order]
        return np.add.reduceat(v, starts, axis=-1) / n_modes

    def shell_average_centred(self, values: np.ndarray) -> np.ndarray:
        """Shell average of an even field on the centred layout (…, 2K+1, 2K+1) -> (…, n_sh); entries
        off the lattice (NaN there, say) are ignored."""
        c = self.to_compact(values)
        return self.shell_average(np.where(self.mask, c, 0.0))

    def shell_matrix(self, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(W, n): the (n_sh, m) matrix that averages values on the independent modes ``sel`` (a
        boolean compact mask picking one of each ±n pair, m of them) over each |n| shell, and
        the shell radii n, shape (n_sh,)."""
        n, index, _ = self.shells()
        idx = index[sel]
        W = np.zeros((len(n), len(idx)))
        W[idx, np.arange(len(idx))] = 1.0
        return W / W.sum(axis=1, keepdims=True), np.asarray(n, float)
