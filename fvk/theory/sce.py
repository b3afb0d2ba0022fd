"""Self-consistent expansion (SCE): the lattice equation for Γ_n and its asymptotics.

    Γ_n = g|n|^4 + ½ Σ_{l≠n} |l|² |n×l|^4 / (Γ_l |n−l|^4)          (docs/methods/model.md §5)

The sum is a sum of five discrete convolutions:

    |n×l|^4 = Σ_{k=0}^{4} C(4,k) (−1)^k  n_x^{4−k} n_y^k · l_x^k l_y^{4−k},

so  Σ_l = Σ_k C(4,k)(−1)^k n_x^{4−k} n_y^k (w ∗ u_k)(n)  with  w(d) = 1/|d|^4 (w(0) = 0)
and u_k(l) = l_x^k l_y^{4−k} |l|²/Γ_l.  A circular FFT of size L >= 4K+1 per axis is
exact for n, l on the lattice (n − l then covers [−2K, 2K] once), so one iteration costs
a few real 2-D FFTs: O(N log N) (see :class:`_Convolver` for the round-off-aware split).  The fixed point is reached by the
geometric-mean update Γ ← sqrt(Γ · RHS(Γ)) from the paper's asymptotic form.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from fvk.numerics.lattice import Lattice, fast_grid_size

__all__ = ["solve", "solve_compact", "rhs", "rhs_dense", "solve_dense", "A_series", "B_series",
           "asymptotic", "fit_asymptotic", "directional", "SCEResult"]

#: default relative tolerance of the fixed point (max over modes of |Γ_new/Γ − 1|)
TOL = 1e-12
MAX_ITER = 2000
#: accept a residual below FLOOR_TOL that has not improved for STALL_ITER iterations
#: (round-off floor of the FFT sums: ~1e-11 at K = 256)
FLOOR_TOL = 1e-9
STALL_ITER = 30


def A_series(g):
    """The paper's A(g) ≈ 0.137 + 0.336g + 0.243g² + 0.112g³ (eq. A theory)."""
    return 0.137 + 0.336 * g + 0.243 * g**2 + 0.112 * g**3


def B_series(g):
    """The paper's B(g) ≈ −0.265 + 0.360g − 0.395g² + 0.311g³ (eq. B theory)."""
    return -0.265 + 0.360 * g - 0.395 * g**2 + 0.311 * g**3


def asymptotic(n, n_max, A, B):
    """Γ ≈ n^4 sqrt((3π/4)[A − ln(n/n_max)]) (1 + B n/n_max); NaN where A − ln(n/n_max) < 0."""
    n = np.asarray(n, float)
    arg = A - np.log(n / n_max)
    with np.errstate(invalid="ignore"):
        return n**4 * np.sqrt(0.75 * math.pi * arg) * (1 + B * n / n_max)


# ---------------------------------------------------------------------- the lattice
class _Convolver:
    """Σ_l |n×l|^4/|n−l|^4 f_l for one K by FFT convolutions, in two exact expansions.

    (a) in n:  |n×l|^4 = Σ_k c_k n_x^{4−k} n_y^k · l_x^k l_y^{4−k},  kernel 1/|d|^4;
    (b) in d = n − l (n×l = d×l):  Σ_k c_k d_x^{4−k} d_y^k/|d|^4 · l_x^k l_y^{4−k},
    with c_k = C(4,k)(−1)^k.  Both are exact; their round-off differs: (a) carries the
    factor n^4 explicitly and is accurate at small |n|, (b) is accurate at large |n|
    (its five terms cancel when |n| << |l|).  Each mode takes the better one, switching
    at |n| = 1.5 sqrt(K) (measured: worst relative error 2e-13 at K = 20, 1e-12 at K = 48).
    The five transforms of u_k = l_x^k l_y^{4−k} f are shared: 5 forward + 6 inverse FFTs.
    """

    def __init__(self, K: int):
        self.K = K
        self.L = L = fast_grid_size(4 * K + 1)
        d = np.fft.fftfreq(L, 1.0 / L).round()
        dx, dy = np.meshgrid(d, d, indexing="ij")
        inside = (np.abs(dx) <= 2 * K) & (np.abs(dy) <= 2 * K)
        d4 = (dx**2 + dy**2) ** 2
        w = np.where(inside & (d4 > 0), 1.0 / np.where(d4 > 0, d4, 1.0), 0.0)
        self.coef = np.array([math.comb(4, k) * (-1) ** k for k in range(5)], float)
        self.w_hat = np.fft.rfft2(w)
        # (b): Σ_k c_k ĥ_k, applied term by term in Fourier space
        self.h_hat = np.stack([self.coef[k] * np.fft.rfft2(dx ** (4 - k) * dy**k * w) for k in range(5)])
        r = np.arange(-K, K + 1, dtype=float)
        lx, ly = np.meshgrid(r, r, indexing="ij")
        self.lmono = np.stack([lx**k * ly ** (4 - k) for k in range(5)])               # l_x^k l_y^{4-k}
        self.nmono = np.stack([self.coef[k] * lx ** (4 - k) * ly**k for k in range(5)])  # c_k n_x^{4-k} n_y^k
        self.small = lx**2 + ly**2 <= (1.5 * math.sqrt(K)) ** 2
        self.idx = np.arange(-K, K + 1) % L

    def __call__(self, f: np.ndarray) -> np.ndarray:
        """Σ_l |n×l|^4/|n−l|^4 f_l for f centred (2K+1, 2K+1); result on the same layout."""
        L, ix = self.L, np.ix_(self.idx, self.idx)
        buf = np.zeros((5, L, L))
        buf[(slice(None),) + ix] = self.lmono * f
        u_hat = np.fft.rfft2(buf)
        conv_n = np.fft.irfft2(u_hat * self.w_hat, s=(L, L))[(slice(None),) + ix]
        via_n = np.einsum("kij,kij->ij", self.nmono, conv_n)
        via_d = np.fft.irfft2(np.einsum("kij,kij->ij", u_hat, self.h_hat), s=(L, L))[ix]
        return np.where(self.small, via_n, via_d)


@lru_cache(maxsize=8)
def _convolver(K):
    return _Convolver(K)


def rhs(gamma: np.ndarray, lat: Lattice, g: float) -> np.ndarray:
    """g|n|^4 + ½ Σ_{l≠n} |l|²|n×l|^4/(Γ_l|n−l|^4) by FFT convolutions.

    gamma : ndarray, shape (2K+1, 2K+1), centred layout; the result has the same layout, NaN off
    the lattice ``lat``.
    """
    nx, ny, keep = lat.centred_modes()
    k2 = (nx**2 + ny**2).astype(float)
    f = np.where(keep, k2 / np.where(keep, gamma, 1.0), 0.0)
    out = g * k2**2 + 0.5 * _convolver(lat.K)(f)
    return np.where(keep, out, np.nan)


def rhs_dense(gamma: np.ndarray, lat: Lattice, g: float) -> np.ndarray:
    """The same sum as :func:`rhs`, O(N²) by direct summation (for tests and small K)."""
    nx, ny, keep = lat.centred_modes()
    mx, my = nx[keep].astype(float), ny[keep].astype(float)
    G = gamma[keep]
    dx = mx[:, None] - mx[None, :]
    dy = my[:, None] - my[None, :]
    d4 = (dx**2 + dy**2) ** 2
    cross4 = (mx[:, None] * my[None, :] - my[:, None] * mx[None, :]) ** 4
    term = np.where(d4 > 0, (mx**2 + my**2)[None, :] * cross4 / (G[None, :] * np.where(d4 > 0, d4, 1.0)), 0.0)
    out = np.full(gamma.shape, np.nan)
    out[keep] = g * (mx**2 + my**2) ** 2 + 0.5 * term.sum(axis=1)
    return out


def initial_guess(lat: Lattice, g: float) -> np.ndarray:
    """The paper's asymptotic form with A(g), B(g), floored at g|n|^4 and kept positive (centred)."""
    nm = lat.n_max
    nx, ny, keep = lat.centred_modes()
    n = np.sqrt(np.where(keep, nx**2 + ny**2, 1.0))
    A = max(A_series(g), 0.137)
    B = B_series(min(g, 1.0))
    guess = n**4 * np.sqrt(0.75 * math.pi * np.maximum(A - np.log(n / nm), 0.05)) * np.maximum(1 + B * n / nm, 0.2)
    return np.where(keep, np.maximum(guess, g * n**4), np.nan)


class SCEResult:
    """Converged Γ (centred, NaN off lattice) with the iteration record."""

    def __init__(self, gamma, iterations, residual, lat, g):
        self.gamma, self.iterations, self.residual, self.lat, self.g = gamma, iterations, residual, lat, g


def _iterate(lat: Lattice, g, rhs_fn, tol=TOL, max_iter=MAX_ITER, gamma0=None):
    if not isinstance(lat, Lattice):
        raise TypeError(f"the SCE solver takes a Lattice, got {type(lat).__name__}")
    if not (np.isfinite(g) and g >= 0):
        raise ValueError(f"g must be a finite number >= 0, got {g!r}")
    gam = initial_guess(lat, g) if gamma0 is None else np.array(gamma0, float)
    keep = np.isfinite(gam)
    res, best, best_it = math.inf, math.inf, 0
    for it in range(1, max_iter + 1):
        r = rhs_fn(gam, lat, g)
        new = np.sqrt(gam * r)
        res = float(np.nanmax(np.abs(new[keep] / gam[keep] - 1)))
        gam = new
        if res < tol:
            return SCEResult(gam, it, res, lat, g)
        if res < best * 0.9:
            best, best_it = res, it
        elif it - best_it > STALL_ITER and res < FLOOR_TOL:
            # the iteration has reached the round-off floor of the FFT sums (large K)
            return SCEResult(gam, it, res, lat, g)
    raise RuntimeError(f"SCE iteration did not converge in {max_iter} iterations (residual {res:.3g})")


def solve_dense(lat: Lattice, g: float, tol: float = TOL) -> SCEResult:
    """Dense O(N²)-per-iteration solution (reference for tests)."""
    return _iterate(lat, g, rhs_dense, tol)


def solve(lat: Lattice, g: float, tol: float = TOL) -> SCEResult:
    """The lattice SCE Γ_n by FFT convolutions.

    Returns :class:`SCEResult` with ``gamma``, ndarray shape (2K+1, 2K+1) on the centred layout
    (NaN at the origin and outside the cutoff), converged so that max_n |Γ_new/Γ − 1| < ``tol``,
    and the iteration count and final residual.
    """
    return _iterate(lat, g, rhs, tol)


@lru_cache(maxsize=32)
def _solve_cached(K, g, cutoff, n_max):
    return solve(Lattice(K, cutoff, n_max if cutoff == "disk" else None), g).gamma


def solve_compact(lat: Lattice, g: float) -> np.ndarray:
    """Γ on the compact layout of ``lat`` (0 off the lattice) for the engine."""
    full = _solve_cached(lat.K, float(g), lat.cutoff, float(lat.n_max))
    c = lat.to_compact(np.nan_to_num(full, nan=0.0))
    return np.where(lat.mask, c, 0.0)


# ---------------------------------------------------------------------- summaries
def directional(gamma: np.ndarray):
    """Γ along the axis (n, 0) and the diagonal (n, n) of a centred (2K+1, 2K+1) array.

    Returns (n_axis, axis, n_diag, diagonal), each shape (K,): |n| = 1..K and k√2, k = 1..K
    (NaN where the cutoff excludes the mode).
    """
    K = (gamma.shape[0] - 1) // 2
    k = np.arange(1, K + 1)
    return k.astype(float), gamma[K + k, K], k * math.sqrt(2.0), gamma[K + k, K + k]


def fit_asymptotic(n, gamma_shell, n_max, n_min=1.0):
    """Least-squares fit of (A, B) in :func:`asymptotic` to shell values, relative residuals.

    Returns dict with A, B, their standard errors, rms and max relative residual, and
    the residual per shell (NaN below ``n_min``).
    """
    from scipy.optimize import least_squares

    n = np.asarray(n, float)
    y = np.asarray(gamma_shell, float)
    use = (n >= n_min) & np.isfinite(y)

    def resid(p):
        A, B = p
        arg = np.maximum(A - np.log(n[use] / n_max), 1e-12)
        model = n[use] ** 4 * np.sqrt(0.75 * math.pi * arg) * (1 + B * n[use] / n_max)
        return model / y[use] - 1

    sol = least_squares(resid, x0=[0.3, 0.0], method="lm")
    A, B = sol.x
    r = resid(sol.x)
    dof = max(int(use.sum()) - 2, 1)
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * float(r @ r) / dof
        err = np.sqrt(np.diag(cov))
    except np.linalg.LinAlgError:  # pragma: no cover
        err = np.array([np.nan, np.nan])
    full = np.full(n.shape, np.nan)
    full[use] = r
    return {"A": float(A), "B": float(B), "A_err": float(err[0]), "B_err": float(err[1]),
            "rms": float(np.sqrt(np.mean(r**2))), "max": float(np.max(np.abs(r))), "residual": full}
