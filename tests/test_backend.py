"""The array-backend seam (fvk.numerics.backend): the step takes every array and transform from its backend.

A *guarded* backend — numpy underneath, but its arrays refuse to meet a plain host array in any ufunc,
as device arrays refuse host ones — runs a whole control-variate ensemble (cubic term, etd2, shadow,
Poisson estimator, sampling, divergence guard, checkpoint state): any host array left in the step raises.
It must give bit for bit what numpy (with numpy's FFT, the guarded backend's transforms) gives.  A backend is
registered by name (fvk.numerics.backend.register); only numpy is, here.
"""

import numpy as np
import pytest

from fvk import RunConfig
from fvk.numerics import backend as bk
from fvk.numerics import fft
from fvk.run.engine import Ensemble


class Guarded(np.ndarray):
    """An ndarray that refuses ufuncs with plain ndarrays among their arrays (scalars are fine)."""

    def __array_ufunc__(self, ufunc, method, *inputs, out=None, **kw):
        arrays = list(inputs) + list(out or ())
        plain = [a for a in arrays if isinstance(a, np.ndarray) and not isinstance(a, Guarded) and a.ndim > 0]
        if plain:
            raise TypeError(f"host array {plain[0].shape} {plain[0].dtype} in {ufunc.__name__} on the backend")
        args = [a.view(np.ndarray) if isinstance(a, Guarded) else a for a in inputs]
        if out is not None:
            kw["out"] = tuple(o.view(np.ndarray) for o in out)
        res = getattr(ufunc, method)(*args, **kw)
        if out is not None:
            return out[0] if len(out) == 1 else out
        return res.view(Guarded) if isinstance(res, np.ndarray) else res


class GuardedPlan:
    """numpy's FFT between guarded arrays, as a device library's plan would run."""

    def __init__(self, src, dst, axes, kind, n):
        self._plan = fft.Plan(src.view(np.ndarray), dst.view(np.ndarray), axes, kind, backend="numpy", n=n)

    def __call__(self):
        self._plan()


class GuardedBackend(bk.ArrayBackend):
    name = "guarded"
    xp = np

    @property
    def fft_name(self):
        return "numpy"

    def empty(self, shape, dtype):
        return np.empty(shape, dtype).view(Guarded)

    def zeros(self, shape, dtype):
        return np.zeros(shape, dtype).view(Guarded)

    def asarray(self, a, dtype=None):
        return np.array(a, dtype=dtype).view(Guarded)          # a copy: the backend owns its arrays

    def to_host(self, a):
        return np.asarray(a).view(np.ndarray)

    def plan(self, src, dst, axes, kind, n=None, effort="estimate"):
        return GuardedPlan(src, dst, axes, kind, n)


def _run(backend, steps=256, **kw):          # a multiple of the noise chunk (checkpointable)
    cfg = RunConfig(**{"K": 4, "g": 0.1, "dt": 5e-4, "t_total": 1.0, "t_burn": 0.05, "realisations": 2, "seed": 3,
                       "integrator": "etd2", "init": "sce", **kw})
    ens = Ensemble(cfg, range(cfg.realisations), backend=backend)
    ens.advance(steps)
    ens.check()
    state = ens.get_state()
    return ens, state


@pytest.mark.parametrize("kw", [{}, {"precision": "single"}, {"integrator": "eem-sce", "observables": "static"}],
                         ids=["cv-etd2", "single", "eem-sce-static"])
def test_guarded_backend_is_numpy_bit_for_bit(kw):
    ens_g, st_g = _run(GuardedBackend(), **kw)
    ens_n, st_n = _run(bk.NumpyBackend("numpy"), **kw)
    assert isinstance(ens_g.xi, Guarded) and type(ens_n.xi) is np.ndarray
    assert np.array_equal(ens_g.xi.view(np.ndarray), ens_n.xi)
    for i in st_n["realisations"]:
        a, b = st_g["realisations"][i], st_n["realisations"][i]
        assert type(a["xi"]) is np.ndarray and np.array_equal(a["xi"], b["xi"])
        assert np.array_equal(a["zeta"], b["zeta"])
        for k in b["est"]:
            assert np.array_equal(a["est"][k], b["est"][k]), k
    for x, y in zip(ens_g.result(), ens_n.result()):
        assert np.array_equal(x, y)


def test_the_guard_catches_a_host_array():
    """Negative control: the guarded backend refuses the step when one coefficient is left on the host."""
    be = GuardedBackend()
    cfg = RunConfig(K=4, g=0.1, dt=5e-4, t_total=1.0, t_burn=0.05, realisations=2, integrator="etd2")
    ens = Ensemble(cfg, range(2), backend=be)
    ens.stepper.h1 = be.to_host(ens.stepper.h1)
    with pytest.raises(TypeError, match="host array"):
        ens.advance(1)


def test_a_backend_is_registered_by_name_once(monkeypatch):
    """A new backend is one registered factory: selectable by name from fvk.numerics.backend.BACKENDS, refused if
    the name is taken, and (here the guarded one) a run through it is numpy's bit for bit.  A real device backend
    (CuPy) would be compared with numpy to round-off the same way before any production run."""
    monkeypatch.setattr(bk, "BACKENDS", dict(bk.BACKENDS))
    bk.register("guarded", lambda fft_name: GuardedBackend())
    with pytest.raises(ValueError, match="registered already"):
        bk.register("guarded", lambda fft_name: GuardedBackend())
    _, a = _run(bk.BACKENDS["guarded"](None), steps=64)
    _, b = _run(bk.NumpyBackend("numpy"), steps=64)
    for i in b["realisations"]:
        assert np.array_equal(a["realisations"][i]["xi"], b["realisations"][i]["xi"])


def test_as_backend():
    be = bk.NumpyBackend("numpy")
    assert bk.as_backend(be) is be
    assert bk.as_backend("numpy").fft_name == "numpy"
    assert bk.as_backend(None).fft_name == ("fftw" if fft.HAVE_FFTW else "numpy")
    with pytest.raises(ValueError, match="unknown FFT backend"):
        bk.as_backend("cuda")


@pytest.mark.parametrize("cdt, rdt, odt", [(np.complex128, np.float64, np.complex128), (np.complex64, np.float32, np.complex64),
                                           (np.complex128, np.float64, np.complex64)],
                         ids=["double", "single", "float64-noise-into-single"])
def test_mul_pair_is_the_mixed_multiply_bit_for_bit(rng, cdt, rdt, odt):
    """mul_pair (a complex array times a real one, on float views) gives the mixed complex-by-real multiply's values
    exactly, on strided row slices like the cubic term's; and a negative control: a pair whose two copies differ
    (a wrong pair) does not."""
    c = (rng.standard_normal((3, 9, 5)) + 1j * rng.standard_normal((3, 9, 5))).astype(cdt)
    r = rng.standard_normal((9, 5)).astype(rdt)
    want = np.empty(c.shape, odt)
    np.multiply(c, r, out=want)
    got = np.empty(c.shape, odt)
    bk.mul_pair(np, c, bk.pair(r), got)
    assert np.array_equal(got, want)
    rows = np.empty((3, 4, 5), odt)                      # a row slice (last axis whole), as in the cubic term
    bk.mul_pair(np, c[:, 2:6], bk.pair(r)[2:6], rows)
    assert np.array_equal(rows, want[:, 2:6])
    bad = bk.pair(r)
    bad[..., 1::2] *= 1 + 2 ** -10                      # the imaginary parts' copy off by a little
    bk.mul_pair(np, c, bad, got)
    assert not np.array_equal(got, want)


@pytest.mark.parametrize("kw", [{}, {"cutoff": "disk", "n_max": 3.5}, {"observables": "static"}],
                         ids=["square", "disk", "static"])
def test_compact_layout_estimator_equals_the_gathered_modes(kw):
    """The estimators run on whole compact layouts and Ensemble.result picks the independent modes: the same sums,
    bit for bit (double), as a correlator fed with the gathered independent modes of the state and the shadow."""
    from fvk.numerics.correlator import MultiTau, StaticAccumulator

    cfg = RunConfig(K=4, g=0.1, dt=5e-4, t_total=0.2, t_burn=0.0, realisations=2, seed=5, integrator="etd2",
                    init="sce", controls="all", **kw)
    ens = Ensemble(cfg, range(2))
    m, idx = ens.m, ens.sel_idx
    e = ens.estimator
    if cfg.observables == "dynamic":
        ref = MultiTau(2, 2 * m, e.L, e.p, cross=(slice(m, 2 * m), slice(0, m)), auto=2 * m, own=m)
    else:
        ref = StaticAccumulator(2, 2 * m)
    buf = np.empty((2, 2 * m), complex)

    def push():
        buf[:, :m] = ens.xi.reshape(2, -1)[:, idx]
        buf[:, m:] = ens.zeta.reshape(2, -1)[:, idx]
        ref.push(buf.view(np.float64))

    push()
    for _ in range(300):
        ens.advance(1)
        push()
    lags, sums, counts = ens.result()
    rl, rs, rc = ref.result()
    assert np.array_equal(lags, rl) and np.array_equal(counts, rc)
    assert sums.shape == rs.shape and np.array_equal(sums, rs)
    assert np.any(sums != 0)
