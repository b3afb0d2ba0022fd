"""Multi-tau correlator against brute-force sums over a stored series."""

import numpy as np
import pytest

from fvk.numerics.correlator import MultiTau, StaticAccumulator, levels_for


def brute(x, p, L):
    """Decimated estimator: level k uses y = x[::2^k]; lag j uses Σ_s y[s]·y[s−j] (re·re + im·im)."""
    out = {}
    for k in range(L):
        y = x[:: 2**k]
        for j in range(0 if k == 0 else p // 2, p):
            if j < len(y):
                prod = (y[j:] * y[: len(y) - j]).reshape(len(y) - j, y.shape[1], -1, 2).sum(-1)
                out.setdefault(j * 2**k, (prod.sum(0), len(y) - j))
    return out


@pytest.mark.parametrize("nsamp", [5, 16, 17, 100, 333])
def test_matches_brute_force(nsamp):
    rng = np.random.default_rng(nsamp)
    R, m, p = 2, 3, 8
    x = rng.standard_normal((nsamp, R, 2 * m))
    L = levels_for(nsamp, p)
    c = MultiTau(R, m, L, p, block=8)
    for s in x:
        c.push(s)
    lags, sums, counts = c.result()
    ref = brute(x, p, L)
    assert sorted(ref) == list(lags)
    for q, lag in enumerate(lags):
        assert counts[q] == ref[lag][1]
        assert np.allclose(sums[:, q], ref[lag][0], rtol=1e-13, atol=1e-13)


def test_levels_cover_requested_lag():
    for want in (1, 15, 16, 1000, 10**6):
        L = levels_for(want, 16)
        assert 15 * 2 ** (L - 1) >= want


def test_state_round_trip_continues_identically():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((200, 2, 4))
    a = MultiTau(2, 2, 5, 8)
    for s in x:
        a.push(s)
    b = MultiTau(2, 2, 5, 8)
    for s in x[:77]:
        b.push(s)
    st = {k: np.array(v) for k, v in b.get_state().items()}
    c = MultiTau(2, 2, 5, 8)
    c.set_state(st)
    for s in x[77:]:
        c.push(s)
    for u, v in zip(a.result(), c.result()):
        assert np.array_equal(u, v)


def test_static_accumulator():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((50, 2, 6))
    s = StaticAccumulator(2, 3)
    for v in x:
        s.push(v)
    lags, sums, counts = s.result()
    assert list(lags) == [0] and counts[0] == 50
    assert np.allclose(sums[:, 0], (x**2).reshape(50, 2, 3, 2).sum((0, 3)))


def brute_cross(x, p, L, later, earlier):
    """Σ_s Re(x_earlier[s−j] conj x_later[s]) on the decimated series (re·re + im·im pairs)."""
    out = {}
    for k in range(L):
        y = x[:: 2**k].reshape(len(x[:: 2**k]), x.shape[1], -1, 2)
        for j in range(0 if k == 0 else p // 2, p):
            if j < len(y):
                prod = (y[j:, :, later] * y[: len(y) - j, :, earlier]).sum(-1)
                out.setdefault(j * 2**k, prod.sum(0))
    return out


@pytest.mark.parametrize("nsamp", [5, 17, 100, 333])
def test_cross_sums_match_brute_force(nsamp):
    """The cross columns (ζ later, ξ earlier) against the direct sum; the auto columns are unchanged, and
    swapping the roles gives other numbers (the sum is not symmetric in time: the negative control)."""
    rng = np.random.default_rng(100 + nsamp)
    R, m, p = 2, 4, 8
    x = rng.standard_normal((nsamp, R, 2 * m))
    L = levels_for(nsamp, p)
    c = MultiTau(R, m, L, p, block=8, cross=(slice(2, 4), slice(0, 2)))
    plain = MultiTau(R, m, L, p, block=8)
    for s in x:
        c.push(s)
        plain.push(s)
    lags, sums, counts = c.result()
    assert sums.shape == (R, len(lags), m + 2)
    assert np.array_equal(sums[..., :m], plain.result()[1])
    ref = brute_cross(x, p, L, slice(2, 4), slice(0, 2))
    swapped = brute_cross(x, p, L, slice(0, 2), slice(2, 4))
    for q, lag in enumerate(lags):
        assert np.allclose(sums[:, q, m:], ref[lag], rtol=1e-13, atol=1e-13)
        if lag > 0 and nsamp > 16:
            assert not np.allclose(sums[:, q, m:], swapped[lag])
    # checkpoint round trip with the cross sums
    b = MultiTau(R, m, L, p, block=8, cross=(slice(2, 4), slice(0, 2)))
    for s in x[: nsamp // 2]:
        b.push(s)
    d = MultiTau(R, m, L, p, block=8, cross=(slice(2, 4), slice(0, 2)))
    d.set_state({k: np.array(v) for k, v in b.get_state().items()})
    for s in x[nsamp // 2:]:
        d.push(s)
    for u, v in zip(c.result(), d.result()):
        assert np.array_equal(u, v)


def brute_own(x, p, L, own, later, earlier):
    """Per lag: Σ over the lag's own t0 (the decimated samples y[s − j] its pairs used) of |y_own|² and of
    Re(y_earlier conj y_later) at equal times."""
    out = {}
    for k in range(L):
        y = x[:: 2**k].reshape(len(x[:: 2**k]), x.shape[1], -1, 2)
        for j in range(0 if k == 0 else p // 2, p):
            if j < len(y):
                t0 = y[: len(y) - j]
                sq = (t0[:, :, own] ** 2).sum(-1).sum(0)
                xr = (t0[:, :, later] * t0[:, :, earlier]).sum(-1).sum(0)
                out.setdefault(j * 2**k, np.concatenate([sq, xr], axis=-1))
    return out


@pytest.mark.parametrize("nsamp", [5, 17, 100, 333])
@pytest.mark.parametrize("block", [8, 64])
def test_own_t0_zero_lags_match_brute_force(nsamp, block):
    """The own-t0 zero lags (after the auto and cross columns) against the direct sums over each lag's own t0,
    at every lag and after a checkpoint round trip; they differ from the full zero lag (negative control)."""
    rng = np.random.default_rng(200 + nsamp)
    R, m, p = 2, 4, 8
    cross = (slice(2, 4), slice(0, 2))
    x = rng.standard_normal((nsamp, R, 2 * m)) + 1.0          # a mean, so no sum is near zero by chance
    L = levels_for(nsamp, p)
    c = MultiTau(R, m, L, p, block=block, cross=cross, own=2)
    plain = MultiTau(R, m, L, p, block=block, cross=cross)
    for s in x:
        c.push(s)
        plain.push(s)
    lags, sums, counts = c.result()
    assert sums.shape == (R, len(lags), m + 2 + 2 + 2)
    assert np.array_equal(sums[..., :m + 2], plain.result()[1])
    ref = brute_own(x, p, L, slice(0, 2), cross[0], cross[1])
    own = sums[..., m + 2:]
    for q, lag in enumerate(lags):
        assert np.allclose(own[:, q], ref[lag], rtol=1e-12, atol=1e-12), lag
    assert np.allclose(own[:, 0, :2], sums[:, 0, :2], rtol=1e-13)            # lag 0: the zero lag itself
    if nsamp > 16:
        assert not np.allclose(own[:, -1, :2], sums[:, 0, :2])
    b = MultiTau(R, m, L, p, block=block, cross=cross, own=2)
    for s in x[: nsamp // 3]:
        b.push(s)
    d = MultiTau(R, m, L, p, block=block, cross=cross, own=2)
    d.set_state({k: np.array(v) for k, v in b.get_state().items()})
    for s in x[nsamp // 3:]:
        d.push(s)
    for u, v in zip(c.result(), d.result()):
        assert np.array_equal(u, v)
    with pytest.raises(ValueError, match="tot"):
        MultiTau(R, m, L, p, block=block, cross=cross, own=2).set_state(plain.get_state())
