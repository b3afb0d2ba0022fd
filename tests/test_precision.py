"""Single precision (precision: single): float32 state and FFTs, checked against double."""

import numpy as np
import pytest
from oracles import ou_zscores, random_hermitian

from fvk import Lattice, RunConfig
from fvk.run.engine import Ensemble
from fvk.numerics.nonlinear import CubicTerm
from fvk.run.driver import run
from fvk.studies.common import jackknife, observables

EPS32 = np.finfo(np.float32).eps


def test_cubic_term_single_vs_double(rng):
    """Relative error of the float32 cubic term: round-off of ~10 float32 operations per output
    (products, 2 transform stages of depth log2 M ≈ 6): bound 100 eps32 = 1.2e-5 of the largest |N|."""
    lat = Lattice(6)
    xi = lat.to_compact(random_hermitian(6, rng))[None] * lat.mask
    out64, out32 = np.empty_like(xi), np.empty(xi.shape, np.complex64)
    CubicTerm(lat, 1)(xi, out64)
    CubicTerm(lat, 1, dtype=np.float32)(xi.astype(np.complex64), out32)
    err = np.abs(out32 - out64).max() / np.abs(out64).max()
    assert err < 100 * EPS32 and err > 0


def test_single_precision_linear_scene_is_exact_ou():
    """Stiff linear scene as in test_integrators: S(0) per mode within 4.5σ of 1/(2 g n²)."""
    cfg = RunConfig(K=4, g=100.0, dt=1e-4, t_total=0.6, t_burn=0.05, realisations=4, scene="linear", seed=3,
                    precision="single")
    ds = run(cfg, progress=False, checkpoint=None)
    z = ou_zscores(ds, cfg.g, cfg.dt, cfg.realisations, 0)
    assert np.all(np.abs(z) < 4.5)


@pytest.mark.slow
def test_single_precision_statistics_agree_with_double():
    """Full scene, same seeds: per shell |S0_single − S0_double| within 4.5 σ, σ the two runs'
    jackknife errors (over independent realisations) added in quadrature — conservative, since the
    runs share their noise and are positively correlated."""
    out = {}
    for prec in ("double", "single"):
        cfg = RunConfig(K=5, g=0.1, dt=1e-4, t_total=1.5, t_burn=0.3, realisations=4, seed=8, precision=prec)
        ens = Ensemble(cfg, range(4))
        ens.advance(cfg.n_steps)
        assert ens.xi.dtype == (np.complex64 if prec == "single" else np.complex128)
        reps, _ = observables(ens)
        out[prec] = jackknife(reps["S0"])
    (vd, ed), (vs, es) = out["double"], out["single"]
    z = (vs - vd) / np.hypot(ed, es)
    assert np.all(np.isfinite(z)) and np.all(np.abs(z) < 4.5)
    assert np.any(vs != vd)                                   # really a different computation


@pytest.mark.mpi
def test_single_precision_rank_invariant_and_resumable(tmp_path):
    """--precision single from the CLI: 2 MPI ranks give the serial run's bits; a run stopped at a
    checkpoint and resumed does too (float32 state stored and restored exactly)."""
    import subprocess

    import xarray as xr
    from test_mpi import FVK, MPIEXEC, RUN, mpirun, same

    args = RUN + ["--precision", "single"]
    serial = tmp_path / "serial.nc"
    assert subprocess.run(FVK + args + ["--out", str(serial)], timeout=300).returncode == 0
    assert xr.open_dataset(serial).attrs["precision"] == "single"
    if MPIEXEC:
        r = mpirun(2, args + ["--out", str(tmp_path / "p2.nc")])
        assert r.returncode == 0, r.stderr
        assert same(serial, tmp_path / "p2.nc")
    # resume: a checkpoint of the float32 state, reloaded into a fresh ensemble, continues bit for bit
    from fvk import RunConfig
    from fvk.run import checkpoint as ckpt
    from fvk.run.engine import Ensemble

    cfg = RunConfig(K=4, g=0.1, dt=5e-4, t_total=1.0, t_burn=0.1, realisations=3, seed=2, precision="single")
    a = Ensemble(cfg, range(3))
    a.advance(640)                                    # a noise-chunk boundary (64 steps)
    ckpt.save(str(tmp_path / "c.h5"), a.get_state(), cfg)
    b = Ensemble(cfg, range(3))
    b.set_state(ckpt.load(str(tmp_path / "c.h5"), cfg))
    a.advance(360)
    b.advance(360)
    assert b.xi.dtype == np.complex64 and np.array_equal(a.xi, b.xi)
