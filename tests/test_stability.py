"""Stiff and extreme cases: each works correctly or is refused with a clear message."""

import math
import subprocess
import sys

import numpy as np
import pytest
from oracles import ou_zscores

from fvk import RunConfig
from fvk.run.engine import Divergence, Ensemble, predicted_dt_max
from fvk.run.driver import run

FVK = [sys.executable, "-m", "fvk.cli", "simulate", "--quiet", "--no-checkpoint"]


def test_stiff_full_scene_matches_ou():
    """g = 1e4, full scene, g n_max^4 dt = 102: stable, and S_n(0) = 1/(2 g n²) (the cubic term is a
    1e-5 correction here).  σ of S(0) per mode as in test_integrators (lag-one ρ = e^{−2λdt}); 4.5σ."""
    cfg = RunConfig(K=4, g=1e4, dt=1e-5, t_total=0.05, t_burn=0.005, realisations=2, seed=11)
    assert cfg.g * 32**2 * cfg.dt >= 100
    ds = run(cfg, progress=False)
    z = ou_zscores(ds, cfg.g, cfg.dt, cfg.realisations, 0)
    assert np.all(np.isfinite(z)) and np.all(np.abs(z) < 4.5)


def test_K1_smallest_lattice():
    ds = run(RunConfig(K=1, g=0.1, dt=1e-3, t_total=1.0, t_burn=0.1, realisations=2), progress=False)
    assert ds.S_mode.shape[:2] == (3, 3) and np.isfinite(ds.S_mode.values[0, 1]).all()


def test_t_total_barely_above_dt():
    ds = run(RunConfig(K=2, g=0.1, dt=1e-3, t_total=1.5e-3, t_burn=0.0, realisations=1), progress=False)
    assert ds.attrs["steps"] == 2 and ds.sizes["t"] >= 1 and float(ds.t[0]) == 0


def test_t_total_below_dt_refused(tmp_path):
    r = subprocess.run(FVK + ["--K", "2", "--dt", "1e-2", "--t-total", "4e-3", "--t-burn", "0",
                              "--out", str(tmp_path / "x.nc")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--t-total" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_tiny_dt_works():
    ds = run(RunConfig(K=2, g=0.1, dt=1e-9, t_total=2e-7, t_burn=0.0, realisations=1), progress=False)
    k2 = ds.nx.values[:, None] ** 2 + ds.ny.values[None, :] ** 2
    assert np.all(np.isfinite(ds.S_mode.values[k2 > 0])) and np.all(np.isnan(ds.S_mode.values[k2 == 0]))
    assert np.all(np.isfinite(ds.S.values))


def test_g_zero_exactly():
    ds = run(RunConfig(K=3, g=0.0, dt=5e-4, t_total=1.0, t_burn=0.2, realisations=2), progress=False)
    assert np.isfinite(ds.S.values).all() and (ds.S.values[:, 0] > 0).all()


def test_huge_initial_amplitude_diverges_cleanly():
    cfg = RunConfig(K=4, g=0.1, dt=2e-4, t_total=1.0, t_burn=0.0, realisations=1, init_amplitude=1e3)
    ens = Ensemble(cfg, [0])
    with pytest.raises(Divergence) as e:
        for _ in range(100):
            ens.advance(64)
    assert "try dt <=" in str(e.value)


def test_large_initial_amplitude_relaxes():
    """|n||ξ_n| = 3 initially (10 x the steady state): the stretching energy drains it."""
    cfg = RunConfig(K=4, g=0.1, dt=1e-4, t_total=1.0, t_burn=0.0, realisations=1, init_amplitude=3.0)
    ens = Ensemble(cfg, [0])
    k = np.sqrt(ens.lat.k2)
    a0 = np.abs(ens.xi * k).max()
    ens.advance(64 * 40)
    assert np.isfinite(ens.xi).all() and np.abs(ens.xi * k).max() < a0


@pytest.mark.parametrize("g", [0.0, 1.0, 100.0])
def test_stable_below_predicted_limit(g):
    cfg = RunConfig(K=5, g=g, dt=1.0, t_total=1.0, t_burn=0.0, realisations=1)
    dt = 0.8 * predicted_dt_max(cfg)
    if not math.isfinite(dt):
        pytest.skip("no explicit limit")
    cfg = RunConfig(K=5, g=g, dt=dt, t_total=3000 * dt, t_burn=0.0, realisations=1)
    ens = Ensemble(cfg, [0])
    ens.advance(3000)
    assert np.isfinite(ens.xi).all()
