"""Time integrators for dξ_n/dt = −g|n|^4 ξ_n − N_n[ξ] + η_n, as data plus a registry.

Every scheme splits the right-hand side into a linear rate λ_n, integrated exactly,
and an explicit remainder F:

    dξ_n/dt = −λ_n ξ_n − F_n[ξ] + η_n,    F_n = N_n − (λ_n − g|n|^4) ξ_n

with λ_n = g|n|^4 ("bare") or the lattice SCE rate Γ_n ("sce", docs/methods/model.md §5, §9).  With
z = λ dt the exact-OU coefficients are

    E  = e^{−z},  h1 = dt φ1(z),  h2 = dt φ2(z),  σ_n = |n| sqrt(dt φ1(2z)),
    φ1(z) = (1 − e^{−z})/z,  φ2(z) = (e^{−z} − 1 + z)/z²,

so the linear scene (F = 0) is the exact Ornstein–Uhlenbeck update for any dt.
Schemes are registered with :func:`register`; the tests parametrize over
:data:`REGISTRY`, so a new scheme is tested the moment it is registered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from fvk.numerics.backend import as_backend, mul_pair, pair
from fvk.numerics.lattice import Lattice
from fvk.numerics.nonlinear import make_cubic_term

__all__ = ["Scheme", "REGISTRY", "register", "get_scheme", "Stepper", "phi1", "phi2", "ou_coefficients"]

#: below this z φ1 uses its Taylor series to z³: the first omitted term, z⁴/120, is below 1e-18
#: (tests/test_integrators.py: 1e-15 against a 30-term reference)
SERIES_Z = 1e-4


def phi1(z):
    """(1 − e^{−z})/z, accurate for z → 0."""
    z = np.asarray(z, float)
    small = np.abs(z) < SERIES_Z
    zs = np.where(small, 1.0, z)
    return np.where(small, 1 - z / 2 + z**2 / 6 - z**3 / 24, -np.expm1(-zs) / zs)


#: φ2 by its Taylor series below this z: the closed form (e^{−z} − 1 + z)/z² loses ~eps/z to
#: cancellation (2e-13 at z = 1e-3, 1e-15 at z = 0.1); 24 series terms are exact in double up to z = 1
PHI2_SERIES_Z = 1.0
_PHI2_COEF = np.array([(-1.0) ** j / math.factorial(j + 2) for j in range(24)])


def phi2(z):
    """(e^{−z} − 1 + z)/z², accurate for z → 0 (Horner series below PHI2_SERIES_Z)."""
    z = np.asarray(z, float)
    small = np.abs(z) < PHI2_SERIES_Z
    zs = np.where(small, 1.0, z)
    series = np.zeros_like(z)
    zz = np.where(small, z, 0.0)                 # the series only where it is used (no overflow elsewhere)
    for c in _PHI2_COEF[::-1]:
        series = series * zz + c
    return np.where(small, series, (np.expm1(-zs) + zs) / zs**2)


def ou_coefficients(lattice: Lattice, lam, dt):
    """(E, σ) of one exact OU step of length dt at rate λ with noise |n|²: ξ ← E ξ + σ Z,
    E = e^{−λ dt}, σ² = |n|² dt φ1(2λ dt) = |n|² (1 − E²)/(2λ); zero off the lattice."""
    mask = lattice.mask
    z = lam * dt
    return np.exp(-z) * mask, np.sqrt(lattice.k2.astype(float) * dt * phi1(2 * z)) * mask


@dataclass(frozen=True)
class Scheme:
    """A registered scheme: ``step(st, xi, normals)`` advances ``xi`` (complex, shape (R, 2K+1, K+1),
    compact layout) in place by one dt; ``normals`` are this step's standard complex normals Z, the
    same shape (``z`` is kept for λ dt, the argument of the φ-functions)."""

    name: str
    step: Callable
    evals: int          #: cubic-term evaluations per step
    stability: float    #: c in the predicted limit dt_max = c / rate_max (fvk.run.engine.predicted_dt_max);
                        #: measured at K = 6, g = 0: eem diverges at c = 0.5, etd2 and eem-sce at 0.87;
                        #: stability map (docs/results/studies.md): 3000-step runs stable at 1.0 x, unstable at 1.4 x the
                        #: limit for g <= 1, K = 4..40; long runs: keep dt <= 0.7 x
    linear: str         #: "bare" (λ = g|n|^4) or "sce" (λ = lattice SCE Γ_n)
    doc: str
    #: weak order of the time-step bias of stationary averages, for Richardson extrapolation
    #: (fvk.studies.dtpair); etd2's 2 observed at K = 20, g = 0 and 0.1 (docs/investigations/dt_extrapolation.md)
    order: float = 1.0
    #: after ``step``: the array whose noise part is exactly this step's σZ, so that
    #: ``predictor(st, xi) − σZ`` is a function of the state before the step alone (the
    #: noise-free part B_k that the Poisson estimator needs, fvk.numerics.correlator.Poisson)
    predictor: Callable = lambda st, xi: xi


REGISTRY: dict[str, Scheme] = {}


def register(scheme: Scheme) -> Scheme:
    if scheme.name in REGISTRY:
        raise ValueError(f"scheme {scheme.name!r} is registered already")
    REGISTRY[scheme.name] = scheme
    return scheme


def get_scheme(name: str) -> Scheme:
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown integrator {name!r} (choose from {', '.join(sorted(REGISTRY))})") from None


class Stepper:
    """Coefficients and buffers of one scheme for a batch of R realisations.

    Parameters
    ----------
    lattice : Lattice
    R : int
    g, dt : float
    scheme : Scheme
    nonlinear : bool
        False for the linear scene (N switched off, its FFTs skipped).
    gamma_lin : ndarray, shape (2K+1, K+1), optional
        Linear rate λ for ``scheme.linear == "sce"`` (compact layout).
    backend : fvk.numerics.backend.ArrayBackend (or an FFT library's name for numpy): where the state,
        coefficients and buffers live; the steps run in its ``xp``.
    effort : FFT planning, "estimate" or "measure" (fvk.numerics.fft).
    """

    def __init__(self, lattice: Lattice, R: int, g: float, dt: float, scheme: Scheme,
                 nonlinear: bool = True, gamma_lin=None, backend=None, dtype=np.float64, effort="estimate"):
        self.lat, self.R, self.g, self.dt, self.scheme = lattice, R, g, dt, scheme
        mask = lattice.mask
        k2 = lattice.k2.astype(float)
        bare = g * k2**2
        if scheme.linear == "sce":
            if gamma_lin is None:
                raise ValueError(f"integrator {scheme.name!r} needs the SCE rates (gamma_lin)")
            lam = np.where(mask, np.asarray(gamma_lin, float), 0.0)
        else:
            lam = bare
        z = lam * dt
        self.lam = lam
        # coefficients computed in float64 on the host, stored in the state's precision on the backend
        self.be = be = as_backend(backend)
        self.xp = be.xp
        real = np.dtype(dtype)
        cplx = np.result_type(real, np.complex64)
        E, sigma = ou_coefficients(lattice, lam, dt)
        # the coefficients as pairs (each value twice: multipliers of the float views, fvk.numerics.backend.mul_pair),
        # shape (2K+1, 2(K+1)); σ is rounded to the state's precision, and its pair kept in float64, so that σZ
        # is formed in float64 from the float64 normals and rounded once, into the state
        self.sigma = sigma.astype(real)              # (2K+1, K+1), host: what the Poisson estimator needs
        self.E = be.asarray(pair(E.astype(real)))
        self.h1 = be.asarray(pair((dt * phi1(z) * mask).astype(real)))
        self.h2 = be.asarray(pair((dt * phi2(z) * mask).astype(real)))
        self.sigma2 = be.asarray(pair(self.sigma, np.float64))
        shift = ((lam - bare) * mask).astype(real)  # F = N − shift ξ
        self.has_shift = bool(np.any(shift != 0))
        self.shift = be.asarray(pair(shift))
        self.neg_shift = be.asarray(pair(-shift))
        self.N = make_cubic_term(lattice, R, backend=be, dtype=real, effort=effort) if nonlinear else None
        self.explicit = self.N is not None or self.has_shift
        shape = (R,) + lattice.shape
        self.f0 = be.zeros(shape, cplx)
        self.f1 = be.zeros(shape, cplx)
        self.a = be.zeros(shape, cplx)
        self._tmp = be.zeros(shape, cplx) if self.has_shift and self.N is not None else None

    def F(self, xi, out):
        """Explicit part F[ξ] = N[ξ] − shift ξ into ``out``."""
        if self.N is not None:
            self.N(xi, out)
            if self.has_shift:
                mul_pair(self.xp, xi, self.shift, self._tmp)
                self.xp.subtract(out, self._tmp, out=out)
        else:
            mul_pair(self.xp, xi, self.neg_shift, out)
        return out


# ---------------------------------------------------------------------- schemes
def _eem_step(st: Stepper, xi, normals):
    # ξ ← E ξ − h1 F[ξ] + σ Z
    xp = st.xp
    if st.explicit:
        f = st.F(xi, st.f0)
        mul_pair(xp, f, st.h1, f)
        mul_pair(xp, xi, st.E, xi)
        xp.subtract(xi, f, out=xi)
    else:
        mul_pair(xp, xi, st.E, xi)
    mul_pair(xp, normals, st.sigma2, st.f1)
    xp.add(xi, st.f1, out=xi)
    st.lat.hermitian_column(xi)


def _etd2_step(st: Stepper, xi, normals):
    # a = E ξ − h1 F[ξ] + σ Z;   ξ ← a − h2 (F[a] − F[ξ])
    if not st.explicit:
        return _eem_step(st, xi, normals)
    xp = st.xp
    f0 = st.F(xi, st.f0)
    a = st.a
    mul_pair(xp, f0, st.h1, a)
    mul_pair(xp, xi, st.E, xi)
    xp.subtract(xi, a, out=a)
    mul_pair(xp, normals, st.sigma2, xi)  # xi is free now; reuse it for σZ
    xp.add(a, xi, out=a)
    f1 = st.F(a, st.f1)
    xp.subtract(f1, f0, out=f1)
    mul_pair(xp, f1, st.h2, f1)
    xp.subtract(a, f1, out=xi)
    st.lat.hermitian_column(xi)


register(Scheme(
    name="eem", step=_eem_step, evals=1, stability=0.4, linear="bare",
    doc="Exponential Euler–Maruyama, linear part and OU noise exact "
        "(Lord & Rougemont 2004; Jentzen & Kloeden 2009)."))

register(Scheme(
    name="etd2", step=_etd2_step, evals=2, stability=0.6, linear="bare",
    doc="Exponential stochastic Heun: ETD2RK corrector (Cox & Matthews 2002) on an EEM "
        "predictor; weak order 2 for additive noise as g→0 (Kloeden & Platen 1992, §15.1).",
    predictor=lambda st, xi: st.a if st.explicit else xi, order=2.0))

register(Scheme(
    name="eem-sce", step=_eem_step, evals=1, stability=0.6, linear="sce",
    doc="Exponential Euler–Maruyama with the lattice SCE Γ_n as the exact linear part "
        "and N − (Γ_n − g|n|^4)ξ explicit (docs/methods/model.md §9)."))
