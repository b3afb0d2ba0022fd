"""Fits on synthetic merged data with known answers: Γ^dyn, Γ^stat, their seed-to-seed errors, C,
the control-variate fields and the shell average."""

import math
import os

import numpy as np
import pytest
import xarray as xr

from fvk.sweep import analysis
from fvk.theory import sce
from fvk.numerics.lattice import Lattice
from fvk.sweep.fit import fit_sweep

K = 6
N_MAX = K * math.sqrt(2)
C0 = 0.8


def _truth(g):
    """Γ_n following the paper's fit form exactly, and n."""
    lat = Lattice(K)
    n = lat.shells()[0]
    x = n / N_MAX
    return n, C0 * N_MAX**4 * x**4 * np.sqrt(sce.A_series(g) - np.log(x))


def _merged(gs, seeds, s_rate, s_amp, rng, t=None, cv=False):
    """Merged-like dataset: per seed S = S0 (1+δ) exp(−Γ (1+ε) t), ε ~ N(0, s_rate²), δ ~ N(0, s_amp²).

    With a control variate: S_shadow = S0' (1 + δ') exp(−Γ' t) with δ' = 0.9 δ + small, S_plain the
    seed data, S = S_plain − (S_shadow − exact)."""
    t = np.concatenate([[0.0], np.geomspace(1e-6, 2.0, 120)]) if t is None else t   # multi-tau-like lags
    n, gam0 = _truth(0.0)
    shape = (len(gs), len(seeds), len(n), len(t))
    S = np.zeros(shape)
    Z = np.zeros(shape)
    X = np.zeros(shape)
    for i, g in enumerate(gs):
        n, gam = _truth(g)
        S0 = n**2 / (2 * gam)                                # Γ^stat = Γ^dyn
        eps = rng.normal(0, s_rate, (len(seeds), len(n)))
        dlt = rng.normal(0, s_amp, (len(seeds), len(n)))
        S[i] = (S0 * (1 + dlt))[..., None] * np.exp(-(gam * (1 + eps))[..., None] * t)
        gz = 1.15 * gam
        ex = (n**2 / (2 * gz))[:, None] * np.exp(-gz[:, None] * t)
        dz = 0.95 * dlt + rng.normal(0, 0.1 * s_amp, dlt.shape)
        Z[i] = (1 + dz)[..., None] * ex
        X[i] = ex
    coords = {"g": gs, "seed": seeds, "n": n, "t": t}
    dims = ("g", "seed", "n", "t")
    ds = xr.Dataset({"S": (dims, S)}, coords=coords, attrs={"K": K, "n_max": N_MAX, "cutoff": "square"})
    if cv:
        ds["S_plain"] = (dims, S)
        ds["S_shadow"] = (dims, Z)
        ds["S_shadow_exact"] = (dims, X)
        ds["S"] = (dims, S - (Z - X))
    return ds


def _theory(gs):
    out = {}
    for g in gs:
        n, gam = _truth(g)
        out[g] = xr.Dataset({"gamma_shell": (("n",), gam)}, coords={"n": n})
    return out


def test_fits_recover_known_rates_and_errors():
    """40 seeds, 2 % rate and 3 % amplitude scatter: Γ^dyn and Γ^stat within 4 standard errors of the
    truth; the seed-to-seed errors within [0.6, 1.4] of Γ s/√N (the sample standard deviation of 40
    seeds scatters by 1/√78 = 11 %, so this is a ±3.5σ band); a 20 % bias would sit 60σ out."""
    rng = np.random.default_rng(7)
    gs, seeds = [0.0, 0.1], list(range(40))
    m = _merged(gs, seeds, 0.02, 0.03, rng)
    f, _ = fit_sweep(m, _theory(gs))
    for g in gs:
        n, gam = _truth(g)
        d = f.sel(g=g)
        ok = np.isfinite(d.gamma_dyn.values)
        assert ok.all()
        z_dyn = (d.gamma_dyn.values - gam)[ok] / d.gamma_dyn_err.values[ok]
        assert np.all(np.abs(z_dyn) < 4), z_dyn
        ratio = d.gamma_dyn_err.values[ok] / (gam[ok] * 0.02 / math.sqrt(40))
        assert np.all((ratio > 0.6) & (ratio < 1.4)), ratio
        # Γ^stat = n²/(2 S0 (1+δ)): relative error ≈ s_amp/√N
        z_stat = (d.gamma_stat.values - gam) / d.gamma_stat_err.values
        assert np.all(np.abs(z_stat) < 4), z_stat
        ratio = d.gamma_stat_err.values / (gam * 0.03 / math.sqrt(40))
        assert np.all((ratio > 0.6) & (ratio < 1.4)), ratio
        np.testing.assert_allclose(d.ratio_dyn_sce.values[ok], 1, atol=4 * 0.02 / math.sqrt(40) * 2)


def test_C_fit_paper_window_and_all_shells():
    """Γ of the fit form with C0: C within 4 σ of C0 in the paper's window (n <= n_max/4) and over all
    shells, χ²/dof finite and O(1); the window attribute names n_max/4."""
    rng = np.random.default_rng(8)
    gs = [0.1, 1.0]
    m = _merged(gs, list(range(20)), 0.02, 0.02, rng)
    f, _ = fit_sweep(m, _theory(gs))
    for g in gs:
        d = f.sel(g=g)
        assert abs(float(d.C) - C0) < 4 * float(d.C_err), (float(d.C), float(d.C_err))
        assert abs(float(d.C_all) - C0) < 4 * float(d.C_all_err)
        assert 0.1 < float(d.C_chi2) < 4 and 0.1 < float(d.C_all_chi2) < 4
    assert "n_max/4" in f.C.attrs["window"]
    # the window matters: a rate that is C0 in the window and 2 C0 above it
    n, gam = _truth(0.1)
    wrong = np.where(n <= N_MAX / 4, gam, 2 * gam)
    err = 0.01 * gam
    C_win = analysis.fit_paper_form(n, wrong, err, N_MAX, sce.A_series(0.1), n_upper=N_MAX / 4).C
    C_all = analysis.fit_paper_form(n, wrong, err, N_MAX, sce.A_series(0.1)).C
    assert abs(C_win - C0) < 1e-9 and C_all > 1.5 * C0


def test_control_variate_fits_and_optimal_beta():
    """With a shadow that tracks the amplitude noise (correlation ≈ 0.99), Γ^stat from the
    control-variate S is within 4 σ of the truth and its seed-to-seed error several times smaller
    than the plain one; the optimal β (true value ≈ 1/0.95 · 1.15 / 1 ≈ 1.2 here) gives an error no
    larger than β = 1, with a jackknife error; the plain fields are kept."""
    rng = np.random.default_rng(9)
    gs = [0.1]
    m = _merged(gs, list(range(12)), 0.0, 0.05, rng, cv=True)
    f, _ = fit_sweep(m, _theory(gs))
    d = f.sel(g=0.1)
    _, gam = _truth(0.1)
    for v in ("gamma_stat", "gamma_stat_plain", "gamma_stat_optbeta"):
        z = (d[v].values - gam) / d[v + "_err"].values
        assert np.all(np.abs(z) < 4), (v, z)
    assert np.median(d.gamma_stat_plain_err.values / d.gamma_stat_err.values) > 3
    assert np.median(d.gamma_stat_optbeta_err.values) <= 1.1 * np.median(d.gamma_stat_err.values)
    beta = d.cv_beta_opt.values
    assert np.all((beta > 0.9) & (beta < 1.5)), beta


def test_cv_optimal_against_direct_formula():
    rng = np.random.default_rng(3)
    P = rng.normal(size=(1, 8, 5))
    Z = 0.5 * P + rng.normal(scale=0.1, size=P.shape)
    X = np.zeros((1, 5))
    est, reps, beta = analysis.cv_optimal(P, Z, X)
    for j in range(5):
        p, z = P[0, :, j], Z[0, :, j]
        b = np.cov(p, z)[0, 1] / np.var(z, ddof=1)
        assert beta[0, j] == pytest.approx(b, rel=1e-12)
        assert est[0, j] == pytest.approx(p.mean() - b * z.mean(), rel=1e-12)
        p1, z1 = np.delete(p, 2), np.delete(z, 2)
        b1 = np.cov(p1, z1)[0, 1] / np.var(z1, ddof=1)
        assert reps[2, 0, j] == pytest.approx(p1.mean() - b1 * z1.mean(), rel=1e-12)


def test_shell_average_is_mode_count_weighted():
    """Against a direct average over the full centred plane (each ±n counted, ny = 0 column too)."""
    rng = np.random.default_rng(1)
    for lat in (Lattice(5), Lattice(5, cutoff="disk", n_max=4.5)):
        full = rng.normal(size=(2 * lat.K + 1, 2 * lat.K + 1))
        full = 0.5 * (full + full[::-1, ::-1])                  # even in n, as S_n is
        compact = lat.to_compact(full)
        n, _, counts = lat.shells()
        got = lat.shell_average(np.where(lat.mask, compact, 0.0))
        r = np.arange(-lat.K, lat.K + 1)
        k2 = r[:, None] ** 2 + r[None, :] ** 2
        inside = (k2 > 0) & (k2 <= (lat.n_max**2 if lat.cutoff == "disk" else 2 * lat.K**2) + 1e-9)
        for s, nn in enumerate(n):
            sel = inside & (k2 == round(nn**2))
            assert counts[s] == sel.sum()
            assert got[s] == pytest.approx(full[sel].mean(), rel=1e-12)


@pytest.mark.slow
def test_slim_run_file_round_trip(tmp_path):
    """fvk slim drops what can be re-made and casts to float32; fvk merge re-makes it: every per-mode field
    the merge and fits use agrees with the full run file to float32 round-off (S_mode: by the run's own
    formula), so do the shells format 2 re-makes from them and the merged shells, and the slim file is smaller (0.5 x here, where shells dominate; 0.15 x
    at K = 20: 1.25 of 8.2 MB)."""
    import subprocess
    import sys

    from fvk.estimators import RESHELLED, expand_run
    from fvk.sweep.merge import merge_runs

    fvk = [sys.executable, "-m", "fvk.cli"]
    base = ["--K", "4", "--g", "0.1", "--dt", "5e-4", "--t-total", "1.0", "--t-burn", "0.1", "--realisations", "1",
            "--control-variate", "sce", "--init", "sce", "--quiet"]
    full, slim = [], []
    for seed in (0, 1, 2):
        f, s = tmp_path / f"full{seed}.nc", tmp_path / f"slim{seed}.nc"
        assert subprocess.run(fvk + ["simulate", *base, "--seed", str(seed), "--out", str(f)]).returncode == 0
        r = subprocess.run(fvk + ["slim", "--run", str(f), "--out", str(s)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        full.append(str(f))
        slim.append(str(s))
    a = xr.open_dataset(full[0]).load()
    b = expand_run(xr.open_dataset(slim[0]).load())
    with xr.open_dataset(slim[0]) as raw:                    # format 2: the re-makeable shells are not stored
        assert int(raw.attrs["slim"]) == 2 and not set(RESHELLED) & set(raw.data_vars) and "S_shadow" in raw
    for v in ("S_mode", "S_plain_mode", "S_cross_mode", "S_shadow_exact_mode", "S_poisson_mode") + RESHELLED:
        scale = np.nanmax(np.abs(a[v].values))
        assert np.array_equal(np.isnan(a[v].values), np.isnan(b[v].values)), v
        assert np.nanmax(np.abs(a[v].values - b[v].values)) <= 1e-6 * scale, v
    mf, _ = merge_runs(full)
    ms, _ = merge_runs(slim)
    for v in ("S", "S_plain", "S_xfit", "S_poisson"):
        np.testing.assert_allclose(ms[v].values, mf[v].values, rtol=2e-6, atol=1e-7 * float(np.nanmax(mf[v])))
    assert os.path.getsize(slim[0]) < 0.6 * os.path.getsize(full[0])
    # a plain run (no control variate) keeps S_mode itself
    f, sl = tmp_path / "plain.nc", tmp_path / "plain_slim.nc"
    plain = [a for a in base if a not in ("--control-variate", "sce", "--init")]
    assert subprocess.run(fvk + ["simulate", *plain, "--control-variate", "none", "--out", str(f)]).returncode == 0
    assert subprocess.run(fvk + ["slim", "--run", str(f), "--out", str(sl)]).returncode == 0
    a, b = xr.open_dataset(f).load(), expand_run(xr.open_dataset(sl).load())
    assert np.nanmax(np.abs(a.S_mode.values - b.S_mode.values)) <= 1e-6 * np.nanmax(a.S_mode.values)


def test_xfit_of_one_g_does_not_depend_on_the_other_gs(tmp_path):
    """S_xfit of each g is made from that g's runs alone (its own shadow rates): merging two g gives the same
    S_xfit at g = 1 as merging the g = 1 runs by themselves (the merge once took every g's rates from the
    first run, g = 0.1 here)."""
    from fvk import RunConfig
    from fvk.run.driver import run
    from fvk.sweep.merge import merge_runs

    paths = {}
    for g in (0.1, 1.0):
        for seed in (0, 1, 2):
            p = str(tmp_path / f"g{g}_s{seed}.nc")
            run(RunConfig(K=3, g=g, dt=2e-4, t_total=0.4, t_burn=0.05, realisations=1, seed=seed,
                          control_variate="sce", init="sce"), out=p, progress=False, checkpoint=None)
            paths.setdefault(g, []).append(p)
    both, _ = merge_runs(paths[0.1] + paths[1.0])
    alone, _ = merge_runs(paths[1.0])
    np.testing.assert_allclose(both.S_xfit.sel(g=1.0).values, alone.S_xfit.sel(g=1.0).values, rtol=1e-12)


def test_directional_fits_see_each_direction():
    """Per-mode data whose axis modes follow the paper's form with C = 0.9 and diagonal modes with C = 1.1
    (every other mode C0): C_axis and C_diag recover each within 4 jackknife errors (10 seeds, 1 % scatter),
    and tell the directions apart (a fit that mixed them would put both at one value)."""
    rng = np.random.default_rng(12)
    gs, seeds = [0.1], list(range(10))
    m = _merged(gs, seeds, 0.01, 0.01, rng)
    t = m.t.values
    k = np.arange(-K, K + 1)
    nx, ny = np.meshgrid(k, k, indexing="ij")
    r = np.hypot(nx, ny)
    Cm = np.where((nx == 0) | (ny == 0), 0.9, np.where(np.abs(nx) == np.abs(ny), 1.1, C0))
    with np.errstate(divide="ignore", invalid="ignore"):
        gam = Cm * N_MAX**4 * analysis.paper_form(r / N_MAX, sce.A_series(0.1))
    eps = rng.normal(0, 0.01, (len(seeds),) + r.shape)
    S = (r**2 / (2 * gam))[None, ..., None] * np.exp(-(gam * (1 + eps))[..., None] * t)
    S[:, K, K] = np.nan
    m["S_mode"] = (("g", "seed", "nx", "ny", "t"), S[None])
    m = m.assign_coords(nx=k, ny=k)
    f, _ = fit_sweep(m, _theory(gs))
    d = f.sel(g=0.1)
    for key, C in (("C_axis", 0.9), ("C_diag", 1.1)):
        assert abs(float(d[key]) - C) < 4 * float(d[key + "_err"]), (key, float(d[key]), float(d[key + "_err"]))
    assert float(d.C_diag - d.C_axis) > 10 * float(np.hypot(d.C_axis_err, d.C_diag_err))
    assert "statistical error" in f.gamma_dyn_axis_err.attrs["long_name"]


def _pair(gs, n, bS, bD, err=0.0):
    """A dt-pair dataset (the fields fit_sweep reads) with uniform relative biases bS of S(0), bD of Γ^dyn."""
    shape = (len(gs), len(n))
    return xr.Dataset({"S0_bias": (("g", "n"), np.full(shape, bS)), "S0_bias_err": (("g", "n"), np.full(shape, err)),
                       "gamma_dyn_bias": (("g", "n"), np.full(shape, bD)),
                       "gamma_dyn_bias_err": (("g", "n"), np.full(shape, err))},
                      coords={"g": gs, "n": n}, attrs={"K": K, "dt": 1e-4, "integrator": "etd2", "order": 2.0})


def test_dt_correction_is_the_exact_rescaling():
    """Uniform biases b_S = -1.5 %, b_D = +1.4 % with no error: Γ^dyn at dt -> 0 is Γ^dyn/(1 + b_D) and Γ^stat
    Γ^stat (1 + b_S) shell by shell, the ratio and its window mean move by (1 + b_S)(1 + b_D), C and κ by
    1/(1 + b_D) (both scale with Γ^dyn), every error by its factor; with an error on the biases the errors grow
    (quadrature) and the values stay.  A pair for another dt, K or g is refused in one line."""
    from fvk.sweep.fit import check_dt_bias

    rng = np.random.default_rng(11)
    gs = [0.0, 0.1]
    m = _merged(gs, list(range(8)), 0.02, 0.03, rng)
    m.attrs.update(dt=1e-4, integrator="etd2")
    n = m.n.values
    bS, bD = -0.015, 0.014
    f0, _ = fit_sweep(m, _theory(gs))
    f, _ = fit_sweep(m, _theory(gs), dt_bias=_pair(gs, n, bS, bD))
    np.testing.assert_allclose(f.gamma_dyn_dt0, f0.gamma_dyn / (1 + bD), rtol=1e-12)
    np.testing.assert_allclose(f.gamma_dyn_dt0_err, f0.gamma_dyn_err / (1 + bD), rtol=1e-12)
    np.testing.assert_allclose(f.gamma_stat_dt0, f0.gamma_stat * (1 + bS), rtol=1e-12)
    np.testing.assert_allclose(f.gamma_stat_dt0_err, f0.gamma_stat_err * (1 + bS), rtol=1e-12)
    np.testing.assert_allclose(f.ratio_stat_dyn_dt0, f0.ratio_stat_dyn * (1 + bS) * (1 + bD), rtol=1e-12)
    np.testing.assert_allclose(f.qlin_ratio_dt0, f0.qlin_ratio * (1 + bS) * (1 + bD), rtol=1e-12)
    np.testing.assert_allclose(f.C_dt0, f0.C / (1 + bD), rtol=1e-9)
    np.testing.assert_allclose(f.sce_scale_dt0, f0.sce_scale / (1 + bD), rtol=1e-9)
    np.testing.assert_allclose(f.C_dt0_err, f0.C_err / (1 + bD), rtol=1e-9)
    fe, _ = fit_sweep(m, _theory(gs), dt_bias=_pair(gs, n, bS, bD, err=0.01))
    np.testing.assert_allclose(fe.gamma_dyn_dt0, f.gamma_dyn_dt0, rtol=1e-12)
    expect = np.hypot(f.gamma_dyn_dt0_err, f.gamma_dyn_dt0 * 0.01 / (1 + bD))
    np.testing.assert_allclose(fe.gamma_dyn_dt0_err, expect, rtol=1e-12)
    assert np.all(fe.C_dt0_err > f.C_dt0_err) and np.all(fe.qlin_ratio_dt0_err > f.qlin_ratio_dt0_err)
    for change, what in (({"dt": 2e-4}, "dt"), ({"K": K + 1}, "K")):
        bad = _pair(gs, n, bS, bD)
        bad.attrs.update(change)
        with pytest.raises(ValueError, match="the pair is for"):
            check_dt_bias(m, bad)
    with pytest.raises(ValueError, match="no g = 0.1"):
        check_dt_bias(m, _pair([0.0], n, bS, bD))


@pytest.mark.parametrize("k", [2, 6])
def test_variance_ratio_interval_covers_the_true_ratio(k):
    """analysis.variance_ratio on a control-variate pair from the same seeds (plain = control part + residual,
    estimator = the residual, true variance ratio 20; 10 seeds, k modes): over 400 independent sets the 95 % interval
    holds 20 in a fraction within 4 binomial σ (σ = 0.011) of 0.95, and a ratio 4 × off (5, 80) in at most half (with
    k = 2 such an interval spans about 4 × each way: 29 % measured; with k = 6, 1 %)."""
    rng = np.random.default_rng(20261215 + k)
    T = 400
    hits = {5.0: 0, 20.0: 0, 80.0: 0}
    for _ in range(T):
        resid = rng.standard_normal((10, k))
        plain = resid + math.sqrt(19.0) * rng.standard_normal((10, k))
        r, lo, hi = analysis.variance_ratio(plain, resid)
        assert lo < r < hi
        for truth in hits:
            hits[truth] += lo <= truth <= hi
    sigma = math.sqrt(0.95 * 0.05 / T)
    assert abs(hits[20.0] / T - 0.95) < 4 * sigma, hits
    assert hits[5.0] / T < 0.5 and hits[80.0] / T < 0.5, hits
    with pytest.raises(ValueError, match="need >= 3"):
        analysis.variance_ratio(plain[:2], resid[:2])


@pytest.mark.parametrize("seeds", [3, 4, 6])
def test_window_mean_error_reads_its_scatter_at_few_seeds(seeds):
    """fvk fit's window mean over 50 shells whose true errors fall as 1/n, seeds Gaussian about 1: over 400 trials
    its jackknife error must read the scatter of the mean itself, rms(err)/sd(mean) = 1 within 4 sigma
    (sigma 0.05: the sd of 400 trials 3.5 %, the rms of 400 errors of N - 1 dof ~2-4 %).  Weights 1/err² from each
    shell's own N seeds fail it (0.14, 0.28, 0.5 at 3, 4, 6 seeds): they favour the shells whose seeds happen
    to agree."""
    from fvk.sweep.rates import window_mean

    rng = np.random.default_rng(20261224)
    M, R = 50, 400
    n = np.sqrt(np.arange(1, M + 1.0)) + 0.5
    sigma = 1e-3 / n
    got = np.empty((R, 2))
    for k in range(R):
        x = 1 + sigma * math.sqrt(seeds) * rng.standard_normal((seeds, M))
        reps = (x.sum(axis=0) - x) / (seeds - 1)                       # leave-one-seed-out means
        err = analysis.jackknife_error(reps)
        out = window_mean(x.mean(axis=0)[None], reps[None], np.zeros((1, M)), err[None], np.ones(M, bool), n)
        got[k] = out[0, 0], out[1, 0]
    q = math.sqrt(np.mean(got[:, 1] ** 2)) / got[:, 0].std(ddof=1)
    assert abs(q - 1) < 4 * 0.05, q
    assert abs(got[:, 0].mean() - 1) < 4 * got[:, 0].std(ddof=1) / math.sqrt(R)      # and no bias


def _few_seed_fits(seeds, trials, n_ref=0, seed=20261225, smooth=False):
    """C (the paper's form at A = 1.2) and κ (a scale times an anisotropic shape) of 50 shells whose true relative
    errors grow as n^0.3, seeds Gaussian about the model, each fitted as fvk fit fits them (rates.fit_with_syst:
    weights from the replicas' seed count, the radii as rates.sce_scale_fits gives them; ``smooth``: the weights
    smoothed whatever the seed count, as below FEW_SEEDS): (trials, 2 fits, C/err/p)."""
    from fvk.sweep.rates import fit_with_syst

    rng = np.random.default_rng(seed)
    M = 50
    n = np.sqrt(np.arange(1, M + 1.0)) + 0.5
    n_max, A = 4 * n.max(), 1.2
    f = analysis.paper_form(n / n_max, A) * n_max**4
    shape = f * (1 + 0.05 * np.where(np.arange(M) % 2 == 0, 1, -1))
    few = (lambda N: min(N, analysis.FEW_SEEDS - 1)) if smooth else (lambda N: N)      # noqa: E731
    fits = (lambda y, e, err_seeds, **o: analysis.fit_paper_form(n, y, e, n_max, A=A, n_ref=n_ref,
                                                                 err_seeds=few(err_seeds), **o),
            lambda y, e, err_seeds, **o: analysis.fit_scale(y, e, shape, n=n, n_ref=n_ref, err_seeds=few(err_seeds),
                                                            **o))
    out = np.empty((trials, 2, 3))
    for k in range(trials):
        for j, truth in enumerate((f, 0.77 * shape)):
            x = truth * (1 + 2e-3 * n**0.3 * math.sqrt(seeds) * rng.standard_normal((seeds, M)))
            reps = (x.sum(axis=0) - x) / (seeds - 1)
            fit, _ = fit_with_syst(fits[j], x.mean(axis=0), analysis.jackknife_error(reps), np.empty((0, M)), reps)
            out[k, j] = fit.C, fit.C_err, fit.p_value
    return out


@pytest.mark.parametrize("seeds", [3, 4, 6])
def test_c_and_kappa_errors_read_their_scatter_at_few_seeds(seeds):
    """fvk fit's C and κ over 50 shells from few seeds, 300 trials: the jackknife error must read the scatter of
    the estimate, rms(err)/sd = 1 within 4 sigma (sigma 0.06: the sd of 300 trials 4 %, the rms of 300 errors of
    N - 1 dof 2-4 %), and the estimate must be unbiased.  Weights 1/err² from each shell's own N seeds fail it
    (C: 0.12, 0.32, 0.52 and κ: 0.13, 0.25, 0.48 at 3, 4, 6 seeds, checked by dropping err_seeds; at 10 seeds,
    where fvk fit keeps them: the next test)."""
    got = _few_seed_fits(seeds, 300)
    for j, truth in enumerate((1.0, 0.77)):
        q = math.sqrt(np.mean(got[:, j, 1] ** 2)) / got[:, j, 0].std(ddof=1)
        assert abs(q - 1) < 4 * 0.06, (j, q)
        assert abs(got[:, j, 0].mean() - truth) < 4 * got[:, j, 0].std(ddof=1) / math.sqrt(len(got))


def test_own_shell_weights_still_under_read_at_ten_seeds():
    """What docs/methods/overview.md (Errors) says of fvk fit's weights from FEW_SEEDS = 10 seeds on: with each
    shell's own 1/err² the jackknife errors of C and κ read their scatter low (0.80 x for both), the smoothed
    weights read it (1.03).  600 trials: rms(err)/sd within 4 sigma of 1 for the smoothed, below 1 by more than
    4 sigma for the own-shell weights (sigma 0.045: the sd of 600 trials 2.9 %, the rms of their errors ~3 %)."""
    for smooth in (False, True):
        got = _few_seed_fits(10, 600, smooth=smooth, seed=3)
        for j in range(2):
            q = math.sqrt(np.mean(got[:, j, 1] ** 2)) / got[:, j, 0].std(ddof=1)
            assert (abs(q - 1) < 4 * 0.045) if smooth else (q < 1 - 4 * 0.045), (smooth, j, q)


def test_c_and_kappa_p_values_hold_with_smoothed_weights():
    """At 4 seeds with the smoothed weights the χ² reference smooths its own errors the same way, so under the model
    P(p < 0.1) = 0.1 within 4 sigma (sigma = sqrt(0.09/150) = 0.024) for both fits."""
    got = _few_seed_fits(4, 150, n_ref=400, seed=7)
    for j in range(2):
        assert abs(np.mean(got[:, j, 2] < 0.1) - 0.1) < 4 * math.sqrt(0.09 / 150), (j, np.mean(got[:, j, 2] < 0.1))


def test_scale_fit_needs_the_radii_to_smooth():
    with pytest.raises(ValueError, match="radii"):
        analysis.fit_scale(np.ones(5), np.ones(5), np.ones(5), err_seeds=4)


def test_shell_weights_are_one_over_err_squared_from_ten_seeds():
    err, n = np.array([1e-3, 3e-3, 2e-4, 5e-4]), np.array([1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(analysis.shell_weights(err, n, analysis.FEW_SEEDS), 1 / err**2)
    smooth = analysis.shell_weights(err, n, 4)                          # a power law in n: exactly on the line
    np.testing.assert_allclose(analysis.shell_weights(2e-3 * n**-1.5, n, 4), n**3 / 4e-6, rtol=1e-12)
    d = np.diff(smooth)                                                 # a line in ln err: monotone in n
    assert np.all(d > 0) or np.all(d < 0)


def test_nanmax_of_a_shell_no_floor_fits_is_nan_without_a_warning():
    """fvk fit's window systematics over floors: a shell that no floor could fit (g = 1's largest at K = 28) is NaN,
    and the user is not shown numpy's 'All-NaN slice' RuntimeWarning for it."""
    import warnings

    a = np.array([[1.0, np.nan], [3.0, np.nan]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = analysis.nanmax(a, axis=0)
    assert got[0] == 3.0 and np.isnan(got[1])
