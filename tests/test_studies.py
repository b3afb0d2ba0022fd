"""Studies: the coupled noise of the dt ladders is exact, and the stability cases end cleanly."""

import numpy as np

from fvk import RunConfig
from fvk.run.engine import Ensemble, predicted_dt_max
from fvk.studies.common import CoupledNoise
from fvk.studies.ladder import ladder
from fvk.studies.stability import stability_case


def _ens(dt, scene="linear", integrator="eem", R=2, noise=None):
    cfg = RunConfig(K=4, g=0.1, dt=dt, t_total=1.0, t_burn=0.0, realisations=R, scene=scene,
                    integrator=integrator, seed=5)
    return Ensemble(cfg, range(R), noise=noise)


def test_factor_one_is_the_plain_stream():
    a = _ens(1e-3)
    b = _ens(1e-3, noise=lambda lat, idx, lam: CoupledNoise(lat, 5, idx, lam, 1e-3, 1))
    a.advance(50)
    b.advance(50)
    assert np.allclose(a.xi, b.xi, rtol=1e-14, atol=0)


def test_coarse_step_is_two_exact_fine_ou_steps():
    """Linear scene, eem = exact OU: one coupled step of 4h equals four steps of h on the same path."""
    fine = _ens(1e-3)
    coarse = _ens(4e-3, noise=lambda lat, idx, lam: CoupledNoise(lat, 5, idx, lam, 1e-3, 4))
    fine.advance(400)
    coarse.advance(100)
    scale = np.abs(fine.xi).max()
    assert np.abs(fine.xi - coarse.xi).max() < 1e-12 * scale
    assert np.abs(fine.xi).max() > 0


def test_coupled_ladder_bias_is_small_and_sharp():
    """Full scene: the paired difference is the difference of the two levels' estimates, and its error is
    far below what two independent runs would give (measured 0.2-6 % of hypot(err0, err1) here; with
    uncoupled noise the ratio would be ~1 give or take the jackknife's scatter at 3 realisations, so 0.3
    fails it)."""
    res = ladder(4, 0.1, "eem", 1e-4, 2, t_total=0.5, t_burn=0.1, R=3, progress=False)
    r = res["S0"]
    assert np.allclose(r["diff"][1], r["value"][1] - r["value"][0], rtol=1e-12, atol=0)
    assert np.all(np.isfinite(r["diff"][1])) and np.all(r["diff_err"][1] < 0.3 * np.hypot(r["err"][0], r["err"][1]))


def test_stability_case_outcomes():
    cfg = RunConfig(K=4, g=0.1, dt=1.0, t_total=2.0, t_burn=0.0, realisations=1)
    dtp = predicted_dt_max(cfg)
    assert stability_case(4, 0.1, "eem", 0.5 * dtp, 300)[0] == "stable"
    outcome, msg = stability_case(4, 0.1, "eem", 3.0 * dtp, 300)
    assert outcome == "diverged" and "try dt <=" in msg


def test_study_config_checked_against_its_schema(tmp_path):
    """A typo in a studies config is one line naming its place, before any study runs (schema
    fvk/studies/studies.schema.yaml); the shipped configs conform."""
    import subprocess
    import sys

    import yaml

    from fvk.studies import load_config

    import pathlib

    config = pathlib.Path(__file__).resolve().parent.parent / "config"
    for name in ("studies.yaml", "studies_tiny.yaml"):
        assert "error" in load_config(str(config / name))
    spec = yaml.safe_load((config / "studies_tiny.yaml").read_text())
    spec["error"]["cases"][0]["levles"] = spec["error"]["cases"][0].pop("levels")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(spec))
    out = tmp_path / "e.nc"
    r = subprocess.run([sys.executable, "-m", "fvk.cli", "study", "error", "--config", str(bad), "--out", str(out)],
                       capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "error/cases/0" in lines[0] and "levles" in lines[0], r.stderr
    assert not out.exists()
