"""Integrators (parametrized over the registry): gradient flow, exact OU statistics, symmetry."""

import math

import numpy as np
import pytest
from oracles import ou_zscores, random_hermitian

from fvk import Lattice, RunConfig
from fvk.run.engine import Ensemble, predicted_dt_max
from fvk.numerics.integrators import REGISTRY, Stepper, phi1, phi2
from fvk.numerics.noise import NoiseSource

SCHEMES = sorted(REGISTRY)


def _gamma_lin(lat, g, scheme):
    if REGISTRY[scheme].linear != "sce":
        return None
    from fvk.theory import sce
    return sce.solve_compact(lat, g)


def energy(st, xi):
    lat = st.lat
    bend = 0.5 * st.g * np.sum(lat.weight * lat.k2.astype(float) ** 2 * np.abs(xi) ** 2, axis=(-2, -1))
    return bend + st.N.stretching_energy(xi)


def _phi_reference(k, z):
    """φ_k(z) = Σ_j (−z)^j/(j+k)! to 30 terms (exact in double for z <= 1), closed form above."""
    if z > 1:
        return -math.expm1(-z) / z if k == 1 else (math.expm1(-z) + z) / z**2
    return math.fsum((-z) ** j / math.factorial(j + k) for j in range(30))


def test_phi_functions_series_and_closed_form_agree():
    """Relative error below 1e-15 on both sides of the series switch and far from it (atol 0)."""
    from fvk.numerics.integrators import PHI2_SERIES_Z, SERIES_Z

    z = np.array([1e-12, 1e-6, 0.5 * SERIES_Z, 0.999 * SERIES_Z, 1.001 * SERIES_Z, 1e-3, 1e-2,
                  0.999 * PHI2_SERIES_Z, 1.001 * PHI2_SERIES_Z, 0.3, 1.0, 30.0, 700.0])
    for f, k in ((phi1, 1), (phi2, 2)):
        ref = np.array([_phi_reference(k, float(x)) for x in z])
        np.testing.assert_allclose(f(z), ref, rtol=1e-15, atol=0)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("g", [0.0, 0.1])
def test_energy_decreases_without_noise(scheme, g, rng):
    """Zero noise: a gradient flow, E must fall at every step for a stable dt."""
    K = 4
    lat = Lattice(K)
    cfg = RunConfig(K=K, g=g, integrator=scheme)
    dt = 0.2 * predicted_dt_max(cfg)
    st = Stepper(lat, 2, g, dt, REGISTRY[scheme], gamma_lin=_gamma_lin(lat, g, scheme))
    xi = np.stack([lat.to_compact(random_hermitian(K, rng, scale=0.3)) for _ in range(2)])
    xi = np.ascontiguousarray(xi / np.where(lat.k2 > 0, lat.k2, 1))
    normals = np.zeros_like(xi)                       # no noise: gradient flow
    E = [energy(st, xi)]
    for _ in range(300):
        REGISTRY[scheme].step(st, xi, normals)
        E.append(energy(st, xi))
    E = np.array(E)
    assert np.all(np.diff(E, axis=0) <= 1e-13 * E[:-1]), "energy rose"
    assert np.all(E[-1] < 0.9 * E[0])


@pytest.mark.parametrize("scheme", SCHEMES)
def test_hermitian_and_zero_mode_preserved(scheme):
    cfg = RunConfig(K=5, g=0.1, dt=1e-4, t_total=0.1, t_burn=0.0, realisations=2, integrator=scheme)
    ens = Ensemble(cfg, [0, 1])
    ens.advance(700)
    K = cfg.K
    col = ens.xi[:, :, 0]
    assert np.array_equal(col[:, K + 1:], np.conj(col[:, K:0:-1]))
    assert np.all(ens.xi[:, 0, 0] == 0)
    assert np.all(np.isfinite(ens.xi)) and np.abs(ens.xi).max() > 0


@pytest.mark.parametrize("scheme", SCHEMES)
def test_realisation_independent_of_batch(scheme):
    """Realisation 1 is bit-identical whether it runs alone or in a batch of three."""
    cfg = RunConfig(K=4, g=0.1, dt=2e-4, t_total=1.0, t_burn=0.0, realisations=3, integrator=scheme)
    a = Ensemble(cfg, [0, 1, 2])
    b = Ensemble(cfg, [1])
    a.advance(200)
    b.advance(200)
    assert np.array_equal(a.xi[1], b.xi[0])


def test_noise_chunking_invariant():
    lat = Lattice(3)
    a = NoiseSource(lat, 7, [0, 5], chunk=1)
    b = NoiseSource(lat, 7, [0, 5], chunk=16)
    for _ in range(40):
        assert np.array_equal(a.next(), b.next())


def test_noise_variance_and_symmetry():
    """E|Z|² = 1 on every mode: mean of |Z|² over 64·20 draws × 2 realisations, σ = 1/sqrt(2560)."""
    lat = Lattice(4)
    src = NoiseSource(lat, 1, [0, 1])
    zs = np.array([src.next().copy() for _ in range(64 * 20)])
    p = np.mean(np.abs(zs) ** 2, axis=(0, 1))[lat.independent]
    sigma = 1 / math.sqrt(zs.shape[0] * zs.shape[1])
    assert np.all(np.abs(p - 1) < 5 * sigma)
    K = lat.K
    assert np.array_equal(zs[..., K + 1:, 0], np.conj(zs[..., K:0:-1, 0]))
    assert np.all(zs[..., 0, 0] == 0)


#: the schemes whose linear part is g|n|^4 alone (the SCE-linearised one treats −(Γ−g n^4)ξ explicitly: it has no
#: exact OU limit, and the studies' linear scene shows its error growing with dt)
EXACT_LINEAR = [s for s in SCHEMES if REGISTRY[s].linear != "sce"]


@pytest.mark.parametrize("scheme", EXACT_LINEAR)
def test_linear_scene_exact_ou(scheme):
    """Linear scene: S_n(0) = 1/(2 g n²) and S_n(t) = S_n(0) e^{−g n^4 t}, for any dt.

    g = 1, dt = 0.1: the top mode has g|n|^4 dt = 102.4 (stiff).  For a complex OU mode
    the product Re ξ(t0) ξ*(t0+t) has variance S²(1+c²)/2 with c = e^{−λt}, and samples
    Δ apart are correlated with ρ ≈ e^{−2λΔ}, so an average over N samples and R
    realisations has σ = S(0) sqrt((1+c²)/2 · (1+ρ)/((1−ρ) N R)).  Every independent mode
    must lie within 4.5σ (fixed seed), and the mean z² of S(0) within 3 standard errors
    of 1 (σ(mean z²) = sqrt(2/m) for m independent modes).
    """
    from fvk.run.driver import run
    cfg = RunConfig(K=4, g=1.0, dt=0.1, t_total=250.0, t_burn=10.0, realisations=4, seed=3,
                    integrator=scheme, scene="linear")
    assert cfg.g * 32**2 * cfg.dt >= 100
    ds = run(cfg, progress=False)
    for it in (0, 1, 3):
        z = ou_zscores(ds, cfg.g, cfg.dt, cfg.realisations, it)
        assert np.all(np.abs(z) < 4.5), (float(ds.t[it]), np.abs(z).max())
        if it == 0:
            assert abs(np.mean(z**2) - 1) < 3 * math.sqrt(2 / len(z))


def test_linear_scene_skips_cubic_term():
    cfg = RunConfig(K=3, scene="linear")
    assert Ensemble(cfg, [0]).stepper.N is None


def test_divergence_is_detected():
    from fvk.run.engine import Divergence
    cfg = RunConfig(K=6, g=0.1, dt=5e-3, t_total=5.0, t_burn=0.5, realisations=2)
    ens = Ensemble(cfg, [0, 1])
    with pytest.raises(Divergence, match=r"step \d+ \(t = .*mode n = \(-?\d+, -?\d+\).*try dt <="):
        for _ in range(100):
            ens.advance(64)
            ens.check()
