"""fvk paper cv (fvk.paper.cv): compact files of one configuration combined, S(0) cross-fitted over all seeds."""

import os
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

HERE = os.path.dirname(os.path.abspath(__file__))

from fvk.paper import PaperError  # noqa: E402
from fvk.paper.cv import combine, poisson_control  # noqa: E402

from fvk.sweep import analysis  # noqa: E402

ATTRS = {"K": 2, "g": 0.1, "integrator": "etd2", "dt": 1e-5, "t_total": 1.0, "t_burn": 0.1, "realisations": 1,
         "n_max": 2.83, "init": "sce"}


def _compact(P, D, S, seeds, keep_control):
    """A compact file as cv_production.measure writes it (float32), S0_xfit cross-fitted over its own seeds."""
    x = analysis.poisson_xfit(P, D, S)
    v = {"S0_plain": P * 1.1, "S0_poisson": P, "S0_xfit": x, "S0_sce": np.broadcast_to(S, P.shape)}
    if keep_control:
        v["S0_poisson_control"] = D
    ds = xr.Dataset({k: (("seed", "mode"), np.asarray(a, np.float32)) for k, a in v.items()},
                    coords={"seed": seeds, "nx": ("mode", [1, 0, 1]), "ny": ("mode", [0, 1, 1])}, attrs=ATTRS)
    return ds


@pytest.mark.parametrize("keep_control", [True, False])
def test_combined_halves_cross_fit_as_the_whole(keep_control):
    """Two files of 6 seeds each, cross-fitted within themselves (and, as files before 2026-12-20, without D):
    combined, S0_xfit equals the cross-fit over all 12 seeds to float32 round-off, not the halves' own values."""
    rng = np.random.default_rng(5)
    S = np.array([0.5, 0.5, 0.25])                      # the shadow's exact S(0), per mode
    P = S * 0.8 * (1 + 0.05 * rng.standard_normal((12, 3)))
    D = 0.1 * S * rng.standard_normal((12, 3))
    whole = analysis.poisson_xfit(P, D, S)
    a = _compact(P[:6], D[:6], S, list(range(6)), keep_control)
    b = _compact(P[6:], D[6:], S, list(range(6, 12)), keep_control)
    np.testing.assert_allclose(poisson_control(a), D[:6], rtol=0, atol=1e-6 * S.max())
    ds = combine([a, b])
    assert list(ds.seed.values) == list(range(12))
    np.testing.assert_allclose(ds.S0_xfit.values, whole, rtol=1e-6)
    halves = np.concatenate([a.S0_xfit.values, b.S0_xfit.values])
    assert np.abs(halves - whole).max() > 1e-4 * S.max()       # the halves' own cross-fit is another one


def test_combine_refuses_other_configurations_and_shared_seeds():
    S = np.array([0.5, 0.5, 0.25])
    P, D = np.tile(S, (3, 1)) * [[0.8], [0.9], [0.85]], np.zeros((3, 3)) + 0.01
    a = _compact(P, D, S, [0, 1, 2], True)
    b = _compact(P, D, S, [3, 4, 5], True)
    b.attrs = {**ATTRS, "dt": 2e-5}
    with pytest.raises(PaperError, match="dt"):
        combine([a, b])
    with pytest.raises(PaperError, match="more than one file"):
        combine([a, _compact(P, D, S, [2, 3, 4], True)])


def test_command_line_with_several_files(tmp_path):
    """``--from`` takes several files: a committed file and a copy with other seeds give twice its seeds."""
    f = os.path.join(HERE, "..", "docs", "investigations", "paper_cv_g0.nc")
    ds = xr.open_dataset(f)
    other = tmp_path / "other.nc"
    ds.assign_coords(seed=ds.seed.values + 1000).to_netcdf(other)
    r = subprocess.run([sys.executable, "-m", "fvk.cli", "paper", "cv", "--from", f,
                        str(other)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    n = 2 * ds.sizes["seed"]
    assert f"jackknife over the {n} seeds" in r.stdout and "S(0) plain / cross-fitted >= 15" in r.stdout
