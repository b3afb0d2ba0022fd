"""The cubic term against the direct triple sum, and as the gradient of the stretching energy."""

import numpy as np
import pytest
from conftest import BACKENDS
from oracles import random_hermitian, triple_sum

from fvk import Lattice, nonlinear_term, stretching_energy
from fvk.numerics.nonlinear import CubicTerm


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("cutoff", ["square", "disk"])
@pytest.mark.parametrize("K", [2, 3, 4])
def test_equals_triple_sum(K, cutoff, backend, rng):
    for _ in range(2):
        xi = random_hermitian(K, rng, cutoff)
        got = nonlinear_term(xi, cutoff=cutoff, backend=backend)
        ref = triple_sum(xi, cutoff)
        assert np.abs(got - ref).max() / np.abs(ref).max() < 1e-12


def test_exact_on_every_grid_at_or_above_4K_plus_1(rng):
    K = 3
    xi = random_hermitian(K, rng)
    ref = triple_sum(xi)
    for M in (13, 14, 15, 16, 20):
        assert np.abs(nonlinear_term(xi, M=M) - ref).max() / np.abs(ref).max() < 1e-12


def test_two_thirds_grid_aliases(rng):
    """A 2/3-rule grid (M ≈ 3K) is *not* the triple sum: the oracle can tell."""
    K = 4
    xi = random_hermitian(K, rng)
    ref = triple_sum(xi)
    lat = Lattice(K, M=3 * K + 1, aliased=True)
    term = CubicTerm(lat, 1)
    out = np.empty((1,) + lat.shape, complex)
    term(np.ascontiguousarray(lat.to_compact(xi))[None], out)
    err = np.abs(lat.to_centred(out[0]) - ref).max() / np.abs(ref).max()
    assert err > 1e-2


def test_grid_below_bound_refused():
    with pytest.raises(ValueError, match="4K\\+1"):
        Lattice(5, M=20)


def test_hermitian_output_and_zero_mean(rng):
    K = 5
    xi = random_hermitian(K, rng)
    N = nonlinear_term(xi)
    assert N[K, K] == 0
    assert np.array_equal(N, np.conj(N[::-1, ::-1]))


def test_rejects_non_hermitian(rng):
    xi = random_hermitian(3, rng)
    xi[3 + 1, 3 + 2] += 1.0
    with pytest.raises(ValueError, match="Hermitian"):
        nonlinear_term(xi)


@pytest.mark.parametrize("cutoff", ["square", "disk"])
def test_gradient_of_stretching_energy(cutoff, rng):
    """dE/dε along a Hermitian direction δ equals Σ_n conj(N_n) δ_n (model.md §3).

    Central differences with ε = 1e-4 have truncation error O(ε²) ≈ 1e-8 relative;
    round-off is ~1e-16/ε² · E ≈ 1e-8 relative too, so 1e-6 is a safe bound.
    """
    K = 4
    xi = random_hermitian(K, rng, cutoff)
    d = random_hermitian(K, rng, cutoff)
    N = nonlinear_term(xi, cutoff=cutoff)
    analytic = float(np.real(np.sum(np.conj(N) * d)))
    eps = 1e-4
    ep = stretching_energy(xi + eps * d, cutoff=cutoff)
    em = stretching_energy(xi - eps * d, cutoff=cutoff)
    fd = (ep - em) / (2 * eps)
    assert abs(fd - analytic) < 1e-6 * abs(analytic)


def test_stretching_energy_direct(rng):
    """½ Σ_{q≠0} |P_q|²/|q|^4 with P_q = Σ ½|l2×l3|² ξ ξ summed directly."""
    K = 3
    xi = random_hermitian(K, rng)
    r = np.arange(-K, K + 1)
    P = {}
    for a in range(2 * K + 1):
        for b in range(2 * K + 1):
            for c in range(2 * K + 1):
                for d in range(2 * K + 1):
                    q = (r[a] + r[c], r[b] + r[d])
                    cr = (r[a] * r[d] - r[b] * r[c]) ** 2
                    P[q] = P.get(q, 0) + 0.5 * cr * xi[a, b] * xi[c, d]
    E = 0.5 * sum(abs(v) ** 2 / (q[0] ** 2 + q[1] ** 2) ** 2 for q, v in P.items() if q != (0, 0))
    assert abs(stretching_energy(xi) - E) < 1e-12 * E


def test_aliased_product_only_by_name(tmp_path):
    """A run below 4K+1 needs ``product: aliased`` (refused otherwise, naming the option); its run file
    says so, its cubic term is the aliased one (differs from the exact run on the same noise), and an
    exact configuration's record has no ``product`` key (kept runs and checkpoints of earlier versions,
    whose hash lacks it, stay valid)."""
    import xarray as xr

    from fvk import RunConfig
    from fvk.run import run
    from fvk.run.config import ConfigError

    with pytest.raises(ConfigError, match="--product aliased"):
        RunConfig(K=4, grid_M=13)
    with pytest.raises(ConfigError, match="--grid-M"):
        RunConfig(K=4, product="aliased")
    exact = RunConfig(K=4, g=0.1, dt=1e-3, t_total=0.05, t_burn=0.01, realisations=1, seed=3)
    assert "product" not in exact.as_dict()
    al = RunConfig(**{**exact.as_dict(), "grid_M": 13, "product": "aliased"})
    assert al.as_dict()["product"] == "aliased" and al.hash() != exact.hash()
    a, e = (run(c, out=str(tmp_path / f"{name}.nc"), progress=False) for name, c in (("a", al), ("e", exact)))
    assert xr.open_dataset(tmp_path / "a.nc").attrs["product"] == "aliased"
    assert "product" not in xr.open_dataset(tmp_path / "e.nc").attrs
    assert not np.allclose(a.S_plain.values, e.S_plain.values, rtol=1e-6)
