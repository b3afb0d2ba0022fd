"""SCE control variate and stationary starts (model.md §7).

The shadow ζ_n ← E_n ζ_n + σ_n Z_n runs on the simulation's own standard normals Z; its
moments are exact for any dt, E ζ_n(t0) ζ_{-n}(t0+t) = |n|²/(2Γ_n) e^{−Γ_n t}, so
S^cv = S^ξ − (S^ζ − S^ζ_exact) is unbiased.
"""

import dataclasses

import numpy as np
import pytest

from fvk import RunConfig
from fvk.run.config import ConfigError
from fvk.run.engine import Ensemble, predicted_dt_max
from fvk.run.driver import run


def _run(**kw):
    return run(RunConfig(**kw).validate(), progress=False, checkpoint=None)


def _one_of_each_pair(ds):
    nx, ny = np.meshgrid(ds.nx.values, ds.ny.values, indexing="ij")
    one = (ny > 0) | ((ny == 0) & (nx > 0))
    return one, (nx**2 + ny**2)[one].astype(float)


@pytest.mark.parametrize("integrator", ["eem", "etd2"])
def test_linear_scene_bare_shadow_is_exact(integrator):
    """Linear scene, shadow at the bare rate, same start: ζ ≡ ξ, so S^cv is the exact OU result."""
    ds = _run(K=3, g=0.5, dt=2e-3, t_total=2.0, t_burn=0.2, realisations=2, seed=4, scene="linear",
              integrator=integrator, control_variate="bare", init="bare")
    assert np.array_equal(ds.S_plain_mode.values, ds.S_shadow_mode.values, equal_nan=True)     # ρ = 1
    exact = ds.S_shadow_exact_mode.values
    # (S^ξ − S^ζ) + exact to the bit; the run file's S (the internal controls: X = S^ξ here, and S_poisson
    # exact) is e^{−Γt} S_poisson, exact to round-off
    shadow_est = (ds.S_plain_mode.values - ds.S_shadow_mode.values) + exact
    assert np.array_equal(shadow_est, exact, equal_nan=True)
    np.testing.assert_allclose(ds.S_mode.values, exact, rtol=1e-12, atol=1e-14)      # S(0) ~ 0.05-1
    # while the plain estimate carries statistical error of a few per cent
    assert np.nanmax(np.abs(ds.S_plain_mode.values[..., 0] / exact[..., 0] - 1)) > 1e-3
    k2 = ds.nx.values[:, None] ** 2 + ds.ny.values[None, :] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        np.testing.assert_allclose(ds.shadow_rate.values[k2 > 0], 0.5 * k2[k2 > 0] ** 2.0, rtol=1e-15)


def test_linear_scene_flat_start_is_exact_with_the_lags_own_t0():
    """A flat start (ξ(0) = 0 ≠ ζ(0)) breaks ζ ≡ ξ: ξ − ζ = −e^{−Γt} ζ(0) decays at the shadow's rate, so with each
    lag's zero lags over its own t0 (S_plain_zero, S_cross_zero) the internal estimate is still e^{−Γt} S_poisson
    (exact for any start) to round-off, while the zero lags over all t0 (the formula before them) are not: the
    start's transient enters there (negative control, same run)."""
    from fvk.numerics.correlator import internal_estimate

    ds = _run(K=3, g=0.5, dt=2e-3, t_total=2.0, t_burn=0.0, realisations=2, seed=4, scene="linear",
              control_variate="bare", init="flat")
    exact = ds.S_shadow_exact_mode.values
    assert not np.allclose(ds.S_plain_mode.values, exact, equal_nan=True, rtol=1e-2)      # ξ alone is not
    np.testing.assert_allclose(ds.S_mode.values, exact, rtol=1e-10, atol=1e-14)
    first = lambda v: np.moveaxis(ds[v].values, -1, 0)
    decay = first("S_shadow_exact_mode") / ds.S_shadow_exact_mode.values[None, ..., 0]
    old = internal_estimate(first("S_plain_mode"), first("S_cross_mode"), ds.S_poisson_mode.values, decay)
    assert not np.allclose(np.moveaxis(old, 0, -1), exact, equal_nan=True, rtol=1e-6)


def test_shadow_moments_match_exact_ou():
    """S^ζ at lags 0 and ~1/Γ_1 within the OU sampling error, every mode.

    For a complex OU mode, Re ζ(t0) ζ*(t0+t) has variance S0²(1+c²)/2 (c = e^{−Γt}); samples dt
    apart are correlated with ρ ≈ e^{−2Γdt}, so the average over N samples and R realisations has
    σ = S0 sqrt((1+c²)/2 (1+ρ)/((1−ρ) N R)).  Each |z| < 4.5 and the mean z² within 3 of its
    standard errors sqrt(2/M) of 1.
    """
    K, g, R = 3, 0.1, 2
    cfg = RunConfig(K=K, g=g, dt=1e-3, t_total=30.0, t_burn=0.0, realisations=R, seed=11,
                    control_variate="sce", init="sce")
    ds = _run(**dataclasses.asdict(cfg))
    one, _ = _one_of_each_pair(ds)
    lam = ds.shadow_rate.values[one]
    S0 = ds.S_shadow_exact_mode.values[..., 0][one]
    zs = []
    for it in (0, int(np.argmin(np.abs(ds.t.values - 1 / lam.min())))):
        t = float(ds.t[it])
        c = np.exp(-lam * t)
        rho = np.exp(-2 * lam * cfg.dt)
        sig = S0 * np.sqrt((1 + c**2) / 2 * (1 + rho) / (1 - rho) / (int(ds.n_samples[it]) * R))
        np.testing.assert_allclose(ds.S_shadow_exact_mode.values[..., it][one], S0 * c, rtol=1e-12)
        zs.append((ds.S_shadow_mode.values[..., it][one] - S0 * c) / sig)
    z = np.concatenate(zs)
    assert np.all(np.abs(z) < 4.5), z
    assert abs(np.mean(z**2) - 1) < 3 * np.sqrt(2 / len(z)), np.mean(z**2)


def test_control_variate_unbiased_and_smaller_spread():
    """Full scene, 16 seeds: S^cv(0) − S^plain(0) = −(S^ζ − exact) has mean 0 (every shell within 4
    seed-to-seed standard errors; t with 15 dof, p ≈ 1e-3 per shell), and the control variate's
    seed-to-seed variance is smaller.  The issue's ρ = 0.89–0.97 means a factor 1/(1−ρ²) = 4.7–16; a
    ratio of two 16-seed sample variances scatters by ~±50 %, so > 2 at the slowest shell and for the
    median shell is a > 2σ margin, and a broken shadow (independent noise: ratio ≈ 1/2) fails it.
    """
    K, g = 3, 0.1
    dt = 0.3 * predicted_dt_max(RunConfig(K=K, g=g))
    cv, plain = [], []
    for seed in range(16):
        ds = _run(K=K, g=g, dt=dt, t_total=2.0, t_burn=0.2, realisations=1, seed=seed, control_variate="sce",
                  init="sce")
        cv.append(ds.S_plain.values[:, 0] - (ds.S_shadow.values[:, 0] - ds.S_shadow_exact.values[:, 0]))
        plain.append(ds.S_plain.values[:, 0])
    cv, plain = np.array(cv), np.array(plain)
    d = cv - plain
    z = d.mean(0) / (d.std(0, ddof=1) / np.sqrt(len(d)))
    assert np.all(np.abs(z) < 4), z
    ratio = plain.var(0, ddof=1) / cv.var(0, ddof=1)
    assert ratio[0] > 2 and np.median(ratio) > 2, ratio


def test_init_sce_statistics():
    """--init sce: ξ_n(0) complex Gaussian with E|ξ_n|² = |n|²/(2Γ_n): |ξ|² is exponential, so the mean
    over R realisations has σ = S0/sqrt(R); every mode within 4.5σ, mean z² within 3 s.e. of 1.
    Hermitian column and ξ_0 = 0 exact; with the shadow at the same rate ζ(0) = ξ(0) to the bit."""
    R = 800
    cfg = RunConfig(K=3, g=0.1, dt=1e-3, t_total=1.0, t_burn=0.0, realisations=R, init="sce",
                    control_variate="sce", scene="linear").validate()
    ens = Ensemble(cfg, range(R))
    lat = ens.lat
    assert np.array_equal(ens.xi, ens.zeta)
    xi = ens.xi
    K = lat.K
    assert np.all(xi[:, 0, 0] == 0)
    assert np.array_equal(xi[:, K + 1:, 0], np.conj(xi[:, K:0:-1, 0]))
    S0 = lat.k2[ens.sel] / (2 * ens.rate("sce")[ens.sel])
    z = (np.mean(np.abs(xi[:, ens.sel]) ** 2, axis=0) - S0) / (S0 / np.sqrt(R))
    assert np.all(np.abs(z) < 4.5), z
    assert abs(np.mean(z**2) - 1) < 3 * np.sqrt(2 / len(z))
    # the draw is realisation-wise: realisation 5 alone equals realisation 5 of the batch
    alone = Ensemble(cfg, [5])
    assert np.array_equal(alone.xi[0], xi[5])


def test_single_precision_with_control_variate():
    ds = _run(K=3, g=0.1, dt=1e-3, t_total=0.5, t_burn=0.0, realisations=2, precision="single",
              control_variate="sce", init="sce")
    assert np.all(np.isfinite(ds.S.values)) and np.all(np.isfinite(ds.S_plain.values))
    assert ds.attrs["cv_beta"] == 1.0


@pytest.mark.parametrize("opts, option", [
    ({"control_variate": "yes"}, "--control-variate"),
    ({"init": "stationary"}, "--init"),
    ({"init": "sce", "init_amplitude": 1.0}, "--init-amplitude"),
    ({"control_variate": "bare", "g": 0.0}, "--control-variate"),
    ({"init": "bare", "g": 0.0}, "--init"),
])
def test_bad_options_refused(opts, option):
    with pytest.raises(ConfigError) as e:
        RunConfig.from_options(opts)
    assert e.value.option == option


@pytest.mark.parametrize("observables", ["dynamic", "static"])
def test_controls_internal_is_the_same_run_without_s_shadow(observables):
    """--controls internal leaves out the shadow's own auto-correlation (S_shadow), nothing else: every field
    both runs have is the same to the bit (plain, cross and Poisson sums are the same products in the same
    order; S is S_internal, or S_poisson for static runs), and S_shadow is the only field missing."""
    kw = dict(K=4, g=0.1, dt=5e-4, t_total=0.4, t_burn=0.05, realisations=3, seed=3, integrator="etd2", init="sce",
              control_variate="sce", observables=observables)
    every, internal = _run(**kw), _run(**kw, controls="internal")
    assert set(every.data_vars) - set(internal.data_vars) == {"S_shadow", "S_shadow_mode"}
    assert set(internal.data_vars) <= set(every.data_vars)
    for v in internal.data_vars:
        assert np.array_equal(every[v].values, internal[v].values, equal_nan=True), v
    assert internal.attrs["controls"] == "internal" and "controls" not in every.attrs   # default not recorded


def test_controls_internal_needs_a_shadow():
    for opts in ({"controls": "internal", "control_variate": "none"},
                 {"controls": "internal", "scene": "linear"}):           # auto is none in the linear scene
        with pytest.raises(ConfigError) as e:
            RunConfig.from_options(opts)
        assert e.value.option == "--controls" and "needs a shadow" in str(e.value)
    RunConfig.from_options({"controls": "internal", "scene": "linear", "control_variate": "bare"})


@pytest.mark.slow
def test_sweep_of_internal_controls_fits_without_s_shadow(tmp_path):
    """Three seeds with --controls internal merge and fit: the headline S_xfit fits and the Poisson pieces'
    cross-fitted Γ^stat are there, the shadow's optimal-β fits (which need S_shadow) are not."""
    import subprocess
    import sys

    import xarray as xr

    fvk = [sys.executable, "-m", "fvk.cli"]
    common = ["--K", "3", "--g", "0.1", "--dt", "1e-3", "--t-total", "0.4", "--t-burn", "0.05", "--realisations", "1",
              "--integrator", "etd2", "--init", "sce", "--control-variate", "sce", "--controls", "internal", "--quiet",
              "--no-checkpoint"]
    runs = [str(tmp_path / f"r{s}.nc") for s in range(3)]
    for s, out in enumerate(runs):
        r = subprocess.run(fvk + ["simulate", *common, "--seed", str(s), "--out", out], capture_output=True, timeout=120)
        assert r.returncode == 0, r.stderr
    th = str(tmp_path / "th.nc")
    for args in (["theory", "--K", "3", "--g", "0.1", "--out", th], ["merge", "--runs", *runs, "--out", str(tmp_path / "m.nc")],
                 ["fit", "--merged", str(tmp_path / "m.nc"), "--theory", th, "--out", str(tmp_path / "f.nc")]):
        r = subprocess.run(fvk + args, capture_output=True, timeout=120)
        assert r.returncode == 0, r.stderr
    m, f = xr.open_dataset(tmp_path / "m.nc"), xr.open_dataset(tmp_path / "f.nc")
    assert "S_xfit" in m and "S_shadow" not in m
    assert f.attrs["estimator"] == "S_xfit"
    assert np.isfinite(f.gamma_stat.values).all() and np.isfinite(f.gamma_stat_poisson_optbeta.values).all()
    assert "gamma_dyn_optbeta" not in f and "cv_beta_opt" not in f


@pytest.mark.slow
def test_xfit_jackknife_replicas_are_cross_fitted_again(tmp_path):
    """S_xfit couples its seeds (each seed's coefficients come from the others), so its jackknife replica for a
    left-out seed s must be the mean of the other seeds' S_xfit cross-fitted *without* s: recomputed here from
    the run files themselves (xfit_modes on the two remaining runs, shell-averaged), against fvk merge's
    S_xfit_loo; it differs from the plain leave-one-out mean of S_xfit, and fvk fit's error of Γ^stat is the
    jackknife of Γ^stat of these replicas."""
    import subprocess
    import sys

    import xarray as xr

    from fvk.numerics.lattice import Lattice
    from fvk.sweep import analysis
    from fvk.sweep.merge import xfit_modes

    from oracles import simulate_seeds

    fvk = [sys.executable, "-m", "fvk.cli"]
    runs = simulate_seeds(fvk, tmp_path)
    th, m_, f_ = (str(tmp_path / x) for x in ("th.nc", "m.nc", "f.nc"))
    for args in (["theory", "--K", "3", "--g", "0.1", "--out", th], ["merge", "--runs", *runs, "--out", m_],
                 ["fit", "--merged", m_, "--theory", th, "--out", f_]):
        assert subprocess.run(fvk + args, timeout=120).returncode == 0
    m, f = xr.open_dataset(m_), xr.open_dataset(f_)
    ds = [xr.load_dataset(p) for p in runs]
    lat = Lattice(3)
    on = np.isfinite(ds[0].S_plain_mode.values[..., 0])
    loo = m.S_xfit_loo.sel(g=0.1).transpose("seed", "n", "t").values
    for k in range(3):
        _, est = xfit_modes([d for i, d in enumerate(ds) if i != k], on)
        full = np.full((2, ds[0].sizes["t"]) + on.shape, np.nan)
        full[:, :, on] = np.moveaxis(est, -1, 1)
        want = np.moveaxis(lat.shell_average_centred(full), 1, -1).mean(axis=0)
        np.testing.assert_allclose(loo[k], want, rtol=1e-12)
    S = m.S_xfit.sel(g=0.1).transpose("seed", "n", "t").values
    plain = (S.sum(axis=0)[None] - S) / 2
    assert np.max(np.abs(loo[:, :, 0] / plain[:, :, 0] - 1)) > 1e-6          # the re-fit moves the replicas
    n = m.n.values
    err = analysis.jackknife_error(analysis.gamma_stat(n, loo[:, :, 0]))
    np.testing.assert_allclose(f.gamma_stat_err.sel(g=0.1).values, err, rtol=1e-10)


def test_init_scale_scales_the_start_and_nothing_else():
    """--init-scale k: ξ(0) is sqrt(k) times the unscaled start on the same draws (its variance k|n|²/(2Γ)); the
    shadow's start is unchanged; k = 1 is the unscaled start to the bit; refused with a flat start or k <= 0."""
    base = dict(K=4, g=0.1, dt=1e-3, t_total=0.01, t_burn=0.0, realisations=2, seed=3, init="sce",
                control_variate="sce")
    one = Ensemble(RunConfig(**base).validate(), range(2))
    same = Ensemble(RunConfig(**base, init_scale=1.0).validate(), range(2))
    big = Ensemble(RunConfig(**base, init_scale=1.44).validate(), range(2))
    assert np.array_equal(one.xi, same.xi)
    np.testing.assert_allclose(big.xi, 1.2 * one.xi, rtol=1e-15, atol=0)
    assert np.array_equal(big.zeta, one.zeta)
    assert "init_scale" not in RunConfig(**base).as_dict()                 # the default is not recorded
    assert RunConfig(**base, init_scale=1.44).as_dict()["init_scale"] == 1.44
    for bad, words in ((dict(init_scale=0.0), "> 0"), (dict(init_scale=float("nan")), "> 0"),
                       (dict(init="flat", init_scale=2.0), "only applies")):
        with pytest.raises(ConfigError, match=words):
            RunConfig(**{**base, **bad})
