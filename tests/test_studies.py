"""Studies: the coupled noise of the dt ladders is exact, and the stability cases end cleanly."""

import math
import os
from pathlib import Path

import numpy as np
import pytest

from fvk import RunConfig
from fvk.numerics.lattice import Lattice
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


def test_common_window_rates_see_no_window_edge():
    """One S(t) (two exponentials, so a straight-line fit depends on its points) sampled on the decimating
    correlator's lags at dt and at 2 dt: fitted each on its own lags and window (fit_decay) the two levels
    differ — a time-step "bias" made by the fit alone —, on the common times and window they agree to the bit;
    the common times are lags of every level and the window ends where S/S(0) first falls below e^-2."""
    from fvk.numerics.correlator import MultiTau
    from fvk.studies.ladder import common_window_rates
    from fvk.sweep.analysis import WINDOW_FLOOR, fit_decay

    lag = MultiTau(1, 1, 14).lags()
    lag = np.unique(lag[lag >= 0])
    S = lambda t: 0.7 * np.exp(-t) + 0.3 * np.exp(-5 * t)          # noqa: E731
    amp = np.array([0.8, 1.0, 1.3])                               # three realisations, one shell
    reps = []
    for dt in (1e-3, 2e-3):
        t = lag * dt
        reps.append({"t": t, "S_t": amp[:, None, None] * S(t)[None, :, None]})
    own = [fit_decay(r["t"], r["S_t"].mean(axis=0).T)[0] for r in reps]
    assert abs(own[1] / own[0] - 1) > 1e-3
    cw, tc, S_c = common_window_rates(reps)
    assert cw[0].shape == (4, 1) and np.array_equal(cw[0], cw[1])
    for r in reps:
        assert np.all(np.isclose(tc[:, None], r["t"][None, :], rtol=1e-9, atol=0).any(axis=1))
    assert np.array_equal(S_c[0], S_c[1])
    ratio = S(tc) / S(0)
    end = int(np.flatnonzero(ratio < WINDOW_FLOOR)[0])
    expect = -np.polyfit(tc[:end], np.log(S(tc[:end])), 1)[0]
    assert np.allclose(cw[0], expect, rtol=1e-10)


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


@pytest.mark.slow
def test_dt_pair_study_corrects_a_sweep_end_to_end(tmp_path):
    """fvk study dtpair at a sweep's K, dt and integrator, then fvk fit --dt-bias: the fits gain the rates at
    dt -> 0, equal to the sweep's divided by 1 + the pair's bias (Γ^dyn) and times 1 + the S(0) bias (Γ^stat);
    the pair's bias is Richardson's from its own level differences (order 2, levels one apart: 4/3); a pair for
    another dt is refused in one line, no output written."""
    import subprocess
    import sys

    import xarray as xr

    from oracles import simulate_seeds

    fvk = [sys.executable, "-m", "fvk.cli"]
    runs = simulate_seeds(fvk, tmp_path)
    cfg = tmp_path / "s.yaml"
    cfg.write_text(Path("config/studies_tiny.yaml").read_text().replace(
        "dt_pair: {K: 3, g: [0, 0.1], dt: 2.0e-4, levels: 3", "dt_pair: {K: 3, g: [0.1], dt: 1.0e-3, levels: 2"))
    # the second: the tiny config's section with the sweep's facts from the command line, dt another one
    for args, name in ((["--config", str(cfg)], "p.nc"),
                       (["--K", "3", "--g", "0.1", "--dt", "5e-4", "--levels", "2", "--realisations", "3", "--t-total",
                         "0.2"], "other.nc")):
        r = subprocess.run(fvk + ["study", "dtpair", *args, "--out", str(tmp_path / name), "--quiet"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    r = subprocess.run(fvk + ["study", "dtpair", "--config", str(cfg), "--realisations", "1", "--out",
                              str(tmp_path / "no.nc")], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "dt_pair/realisations" in r.stderr and not (tmp_path / "no.nc").exists()
    th, m_, f_, f0 = (str(tmp_path / x) for x in ("th.nc", "m.nc", "f.nc", "f0.nc"))
    for args in (["theory", "--K", "3", "--g", "0.1", "--out", th], ["merge", "--runs", *runs, "--out", m_],
                 ["fit", "--merged", m_, "--theory", th, "--out", f0],
                 ["fit", "--merged", m_, "--theory", th, "--dt-bias", str(tmp_path / "p.nc"), "--out", f_]):
        r = subprocess.run(fvk + args, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    p, f, plain = xr.open_dataset(tmp_path / "p.nc"), xr.open_dataset(f_), xr.open_dataset(f0)
    np.testing.assert_allclose(p.S0_bias.values, p.S0_diff.values[:, 1] * 4 / 3, rtol=1e-12)
    np.testing.assert_allclose(p.gamma_dyn_bias_err.values, p.gamma_dyn_diff_err.values[:, 1] * 4 / 3, rtol=1e-12)
    b = p.sel(g=0.1)
    d, d0 = f.sel(g=0.1), plain.sel(g=0.1)
    np.testing.assert_allclose(d.gamma_dyn_dt0, d0.gamma_dyn / (1 + b.gamma_dyn_bias.values), rtol=1e-12)
    np.testing.assert_allclose(d.gamma_stat_dt0, d0.gamma_stat * (1 + b.S0_bias.values), rtol=1e-12)
    f1 = 1 + b.gamma_dyn_bias.values
    np.testing.assert_allclose(d.gamma_dyn_dt0_err, np.hypot(d0.gamma_dyn_err / f1, d.gamma_dyn_dt0 *
                                                             b.gamma_dyn_bias_err.values / f1), rtol=1e-12)
    bad = str(tmp_path / "bad.nc")
    r = subprocess.run(fvk + ["fit", "--merged", m_, "--theory", th, "--dt-bias", str(tmp_path / "other.nc"),
                              "--out", bad], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "the pair is for K = 3, etd2 at dt = 0.0005" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not os.path.exists(bad)


def _start_bias_exact(ens, g, dt, block, t_burn, t_meas, estimator, rate_factor=1.0, start=0.0):
    """The exact start bias (relative, per shell) of ``estimator`` over the window of the linear scene's exact OU
    chain from a start of variance ``start`` × S (0: a flat sheet): E|ξ_k|² = S (1 + (start − 1) E^{2k}), E = e^{−λ dt},
    λ = g n⁴ (× ``rate_factor``: a wrong rate for the negative control); the Poisson control adds c (E|ξ_end|² −
    E|ξ_start|²)/N (its martingale has mean 0)."""
    W, _ = ens.lat.shell_matrix(ens.sel)
    k2 = ens.lat.k2[ens.sel].astype(float)
    lam = g * k2**2 * rate_factor
    S = k2 / (2 * g * k2**2)
    L = int(round(block / dt))
    i0, N = int(round(t_burn / block)) * L, max(1, int(round(t_meas / block))) * L
    E2 = np.exp(-2 * lam * dt)
    m = lambda k: (start - 1) * S * E2**k                              # noqa: E731  E|ξ_k|² − S
    plain = (start - 1) * S * E2**i0 * (1 - E2**N) / (1 - E2) / N
    c = 1 / -np.expm1(-2 * ens.shadow_rate[ens.sel] * dt)
    S_sh = W @ S
    beta = {"plain": 0.0, "poisson": 1.0, "xfit": S_sh / (W @ ens.shadow_exact([0.0])[0][ens.sel])}[estimator]
    return (W @ plain + beta * (W @ (c * (m(i0 + N) - m(i0)) / N))) / S_sh, S_sh


@pytest.mark.parametrize("init, scale", [("flat", 1.0), ("bare", 1.5)])
def test_start_bias_by_coupled_starts_is_the_exact_ou_deficit(init, scale):
    """fvk study startbias in the linear scene (exact OU chain, 16 pairs, a flat start or the stationary law's
    variance scaled by 1.5 (init_scale; the start above S)): the start bias of the plain
    mean, of the Poisson estimator (β = 1) and of the cross-fitted one (β = S/S_SCE) over two windows equals the
    exact one within 4 jackknife σ (15 dof) at every shell; the Poisson estimator's at twice the true rate is
    rejected (> 4σ: the test has power); the cross-fitted estimator's bias is zero path by path to O(Γ dt) (its
    control is the chain's own Poisson solution up to O(Γ dt)): at most 1 % of the plain one's where Γ dt <= 1e-3."""
    from fvk.studies.startbias import as_dataset, coupled_starts, window_bias

    K, g, dt, block = 3, 2.0, 1e-4, 0.05
    r = coupled_starts(K, g, dt, "etd2", 0.6, block, 8, 2, 3.0, seed=3, init=init, scene="linear", progress=False,
                       init_scale=scale)
    start = 0.0 if init == "flat" else scale
    ds = as_dataset(r, g)
    ens = Ensemble(RunConfig(K=K, g=g, dt=dt, t_total=0.6, t_burn=0.0, realisations=1, scene="linear",
                             control_variate="sce", observables="static"), [0])
    wrong = 0.0
    for tb, T in ((0.0, 0.3), (0.1, 0.4)):
        for est in ("plain", "poisson", "xfit"):
            x, S = _start_bias_exact(ens, g, dt, block, tb, T, est, start=start)
            b, e = window_bias(ds, tb, T, est, S=S)
            assert np.all(np.abs(b - x) < 4 * e), (tb, T, est, (b - x) / e)
            if est == "poisson":
                xw, _ = _start_bias_exact(ens, g, dt, block, tb, T, est, rate_factor=2.0, start=start)
                wrong = max(wrong, float(np.max(np.abs(b - xw) / e)))
            if est == "xfit":
                plain, _ = _start_bias_exact(ens, g, dt, block, tb, T, "plain", start=start)
                slow = ds.n.values <= 1.5                         # Γ dt <= 1e-3
                assert np.all(np.abs(b[slow]) <= 1e-2 * np.abs(plain[slow])), (b, plain)
    assert wrong > 4, wrong


@pytest.mark.slow
def test_start_bias_study_from_the_command_line(tmp_path):
    """fvk study startbias: the tiny config's section with flags over it; a window past the study's end is refused;
    a flag value the schema refuses fails in one line with nothing written."""
    import subprocess
    import sys

    import xarray as xr

    from fvk.studies.startbias import window_bias

    fvk = [sys.executable, "-m", "fvk.cli", "study", "startbias", "--config", "config/studies_tiny.yaml", "--quiet"]
    out = tmp_path / "sb.nc"
    r = subprocess.run(fvk + ["--t-max", "0.06", "--rounds", "1", "--out", str(out)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    d = xr.open_dataset(out)
    assert d.sizes["block"] == 3 and d.sizes["pair"] == 2 and float(d.attrs["t_max"]) == 0.06
    b, e = window_bias(d.isel(g=0), 0.02, 0.04, "xfit")
    assert b.shape == d.n.shape and np.all(np.isfinite(b)) and np.all(e > 0)
    try:
        window_bias(d.isel(g=0), 0.04, 0.04, "xfit")
        raise AssertionError("a window past the study's end was accepted")
    except ValueError as err:
        assert "runs past" in str(err)
    bad = tmp_path / "no.nc"
    r = subprocess.run(fvk + ["--realisations", "1", "--out", str(bad)], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "start_bias/realisations" in r.stderr and not bad.exists()
    assert len(r.stderr.strip().splitlines()) == 1
    # more pairs with another seed, joined along the pairs (fvk paper join --along pair); one seed twice
    # is refused (the pairs would share their noise)
    more, joined = tmp_path / "more.nc", tmp_path / "joined.nc"
    r = subprocess.run(fvk + ["--t-max", "0.06", "--rounds", "1", "--seed", "7", "--out", str(more)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    join = [sys.executable, "-m", "fvk.cli", "paper", "join", "--along", "pair", "--out", str(joined)]
    r = subprocess.run(join + ["--pairs", str(out), str(more)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    j, m = xr.open_dataset(joined), xr.open_dataset(more)
    assert j.sizes["pair"] == 4
    np.testing.assert_array_equal(j.P_A.values[:, 2:], m.P_A.values)
    r = subprocess.run(join + ["--pairs", str(out), str(out)], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "use the same noise streams" in r.stderr
    # a joined file joins again, keeping every part's seed; a study whose streams overlap a part's is refused, also
    # through a joined file, and also where only a round's or the stationary states' stream is shared (seed 1 of
    # one round draws from streams 1 and 2, the default seed 0's stationary states from 1)
    studies = {}
    for seed in (9, 1):
        studies[seed] = tmp_path / f"s{seed}.nc"
        r = subprocess.run(fvk + ["--t-max", "0.06", "--rounds", "1", "--seed", str(seed), "--out",
                                  str(studies[seed])], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    again = tmp_path / "again.nc"
    r = subprocess.run(join[:-1] + [str(again), str(joined), str(studies[9])], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    a = xr.open_dataset(again)
    assert a.attrs["seeds_pairs"] == "0: 2, 7: 2, 9: 2" and a.attrs["noise_seeds"] == "0, 1, 7, 8, 9, 10"
    assert a.sizes["pair"] == 6
    clash_out = tmp_path / "clash.nc"
    for clash in ([str(again), str(more)], [str(joined), str(studies[1])], [str(out), str(studies[1])]):
        r = subprocess.run(join[:-1] + [str(clash_out), "--pairs"] + clash, capture_output=True, text=True, timeout=60)
        assert r.returncode != 0 and "use the same noise streams" in r.stderr, clash
        assert not clash_out.exists()
    # an output that is one of the inputs is refused before anything is read or written
    before = joined.read_bytes()
    r = subprocess.run(join + ["--pairs", str(joined), str(studies[9])], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "is the same file as --out" in r.stderr and joined.read_bytes() == before


@pytest.mark.slow
def test_lag_start_bias_is_the_pairs_earlier_start():
    """The budget's model of Γ^dyn's start bias (fvk.studies.budget.lag_start_bias), checked where it is exact: the
    linear scene's OU chain from a flat sheet against the same chain from its stationary law (init bare) on the same
    noise, 64 realisations.  The flat start's S(τ)/S(0), over the stationary start's, is (1 − d̄(t_b, T − τ))/(1 − d̄(t_b,
    T)) with d̄ the mean of the deficit e^{−2λt} over the lag's pairs' start times: within 4 jackknife σ at every lag
    and shell where the effect is above 1e-3; the ratio without the lags' own start ranges (1) is rejected.  And
    the fix: normalised by each lag's zero lag over its own t0 (the correlator's S_plain_zero columns), the flat
    start's S(τ)/S₀(τ) is the stationary start's (for the OU chain ⟨ξ(t0) ξ̄(t0 + τ)⟩ = e^{−λτ} Var ξ(t0) from any
    start): the ratio 1 within 4σ everywhere, where the model's prediction is rejected at > 4σ."""
    from fvk.studies.budget import burnin_bias
    from fvk.studies.common import observables, replicas

    K, g, dt, tb, T = 3, 2.0, 1e-4, 0.05, 0.5
    out, own = {}, {}
    for init in ("flat", "bare"):
        cfg = RunConfig(K=K, g=g, dt=dt, t_total=tb + T, t_burn=tb, realisations=64, scene="linear", init=init,
                        seed=4, max_lag=0.2, control_variate="sce").validate()
        ens = Ensemble(cfg, range(cfg.realisations))
        ens.advance(cfg.n_steps)
        obs, n = observables(ens)
        out[init] = obs["S_t"]                                          # (R, lag, n_sh)
        lags, sums, counts = ens.result()
        W, _ = ens.lat.shell_matrix(ens.sel)
        zero = np.einsum("sm,rqm->rqs", W, sums[..., ens.columns["plain_zero"]] / counts[None, :, None])
        own[init] = obs["S_t"] / zero                                  # S(τ)/S₀(τ) per realisation
    t = obs["t"]
    lam = g * n**2 * n**2
    with np.errstate(invalid="ignore", divide="ignore"):             # lags no pair reached: 0/0, not compared
        reps = [a[1:] / a[:1] / (b[1:] / b[:1])
                for a, b in zip(replicas(out["flat"]), replicas(out["bare"]))]      # (lag, n_sh) each
    ratio, err = reps[0], np.sqrt((len(reps) - 2) / (len(reps) - 1) * np.sum((np.array(reps[1:]) - np.mean(reps[1:], 0)) ** 2, 0))
    tau = t[1:, None]
    pred = (1 - burnin_bias(1.0, lam[None], tb, T - tau)) / (1 - burnin_bias(1.0, lam[None], tb, T))
    on = np.abs(pred - 1) > 1e-3
    assert on.sum() > 20
    with np.errstate(invalid="ignore", divide="ignore"):
        z_model, z_null = np.abs(ratio - pred) / err, np.abs(ratio - 1) / err
    assert np.all(z_model[on] < 4), np.max(z_model[on])
    assert np.max(z_null[on]) > 4
    # own t0: per-realisation ratios S(τ)/S₀(τ), flat over stationary on the same noise (the ratio of means would
    # need the sums; the mean of per-realisation ratios is unbiased for the same e^{−λτ} in both)
    d = own["flat"][:, 1:] / own["bare"][:, 1:]
    with np.errstate(invalid="ignore", divide="ignore"):
        m, e = d.mean(axis=0), d.std(axis=0, ddof=1) / np.sqrt(d.shape[0])
        z_own, z_own_model = np.abs(m - 1) / e, np.abs(m - pred) / e
    assert np.all(z_own[on] < 4), np.max(z_own[on])
    assert np.max(z_own_model[on]) > 4


@pytest.mark.slow
def test_start_bias_study_resumes_after_sigkill(tmp_path):
    """fvk study startbias killed by SIGKILL after its first round (a real signal) and run again goes on from its
    progress file and writes the same arrays, to the bit, as a run never interrupted; the progress file is removed
    once the output is written."""
    import signal
    import subprocess
    import sys
    import time

    import xarray as xr

    args = [sys.executable, "-m", "fvk.cli", "study", "startbias", "--config", "config/studies_tiny.yaml", "--quiet",
            "--t-max", "2.0", "--block", "0.5", "--rounds", "3"]
    ref, out = tmp_path / "ref.nc", tmp_path / "cut.nc"
    r = subprocess.run(args + ["--out", str(ref)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    progress = tmp_path / "cut.nc.progress.g0.1.npz"
    p = subprocess.Popen(args + ["--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120:
        if progress.exists():
            with np.load(progress) as f:
                if int(f["rounds_done"]) >= 1:
                    break
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert progress.exists() and not out.exists()
    with np.load(progress) as f:
        assert 1 <= int(f["rounds_done"]) < 3, "the kill came too late to test a resume"
    r = subprocess.run([x for x in args if x != "--quiet"] + ["--out", str(out)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "of 3 rounds done, from" in r.stderr and "stationary states after" not in r.stderr   # it went on
    a, b = xr.open_dataset(ref), xr.open_dataset(out)
    for v in ("P_A", "P_B", "D_A", "D_B", "S_sce"):
        np.testing.assert_array_equal(a[v].values, b[v].values)
    assert not progress.exists()


@pytest.mark.slow
def test_internal_lag_estimate_from_a_cold_start_is_the_exact_ou_expectation():
    """The run's internal lag estimate S_internal(τ) = P(τ) − (X(τ) − e X₀(τ)) + e (S_poisson − P₀(τ)) with each lag's
    own-t0 zero lags, from a flat start, checked where it is exact: the linear scene's OU chain (rate λ = g n⁴) with
    the shadow at the SCE rate Γ_s ≠ λ (e = e^{−Γ_s τ}), 64 realisations, against the same chain from its stationary
    law on the same noise.  For the OU chain E P(τ) = e^{−λτ} E P₀(τ) and E[X(τ) − e X₀(τ)] = 0 from any start, so

        E S_internal(τ) / E S_internal(0) = e^{−λτ} [(1 − e/e^{−λτ}) (1 − d_τ) + (e/e^{−λτ})(1 + b)] / (1 + b),

    d_τ the mean deficit of the lag's own t0 (the correlator's decimated samples, exactly) and b the Poisson
    estimate's start bias (exact, tests' _start_bias_exact): the flat start's ratio over the stationary start's
    within 4 jackknife σ at every lag and shell where the remainder exceeds 1e-3 — the second order left of the
    start (docs/methods/model.md §13) — and the ratio 1 (no remainder) rejected at > 4σ."""
    from fvk.numerics.correlator import levels_for
    from fvk.studies.common import replicas

    K, g, dt, tb, T = 3, 2.0, 1e-4, 0.05, 0.5
    cfgs = {init: RunConfig(K=K, g=g, dt=dt, t_total=tb + T, t_burn=tb, realisations=64, scene="linear", init=init,
                            seed=5, max_lag=0.2, control_variate="sce").validate() for init in ("flat", "bare")}
    est = {}
    for init, cfg in cfgs.items():
        ens = Ensemble(cfg, range(cfg.realisations))
        ens.advance(cfg.n_steps)
        lags, sums, counts = ens.result()
        S = sums / counts[None, :, None]                               # (R, Q, cols) per realisation
        c = ens.columns
        P, X, P0, X0 = (S[..., c[k]] for k in ("plain", "cross", "plain_zero", "cross_zero"))
        A, D, n = ens.poisson.result()
        Sp = ((A + D) / n)[:, None, :]
        e = np.exp(-ens.shadow_rate[ens.sel][None, None, :] * (lags * dt)[None, :, None])
        Si = P - (X - e * X0) + e * (Sp - P0)
        W, nsh = ens.lat.shell_matrix(ens.sel)
        est[init] = np.einsum("sm,rqm->rqs", W, Si)                   # (R, Q, n_sh)
    cfg = cfgs["flat"]
    lam_m = g * ens.lat.k2[ens.sel].astype(float) ** 2
    Gs_m = ens.shadow_rate[ens.sel]
    # the own t0 of each lag: level k's samples i 2^k, i <= n_k − 1 − j, sample s at step burn + s
    p, N = cfg.lags_per_level, cfg.n_steps - cfg.burn_steps + 1
    L = levels_for(cfg.max_lag_samples, p)
    E2 = np.exp(-2 * lam_m * dt)

    def own_deficit(q):
        k = 0 if q < p else next(k for k in range(1, L) if q % 2**k == 0 and p // 2 <= q // 2**k < p)
        j, nk = q // 2**k, (N - 1) // 2**k + 1
        steps = cfg.burn_steps + np.arange(nk - j) * 2**k
        return (E2[None, :] ** steps[:, None]).mean(axis=0)                # mean E^{2 step}: the relative deficit
    # the Poisson estimate's start bias per mode (as _start_bias_exact): its n = N − 1 tracked steps from burn
    c_m = 1 / -np.expm1(-2 * Gs_m * dt)
    S_m = 1 / (2 * g * ens.lat.k2[ens.sel].astype(float))
    i0, Nn = cfg.burn_steps, N - 1
    assert ens.poisson.n == Nn
    plain = -S_m * E2**i0 * (1 - E2**Nn) / (1 - E2) / Nn
    b_m = (plain + c_m * (-S_m * E2**(i0 + Nn) + S_m * E2**i0) / Nn) / S_m
    pred = []
    for q in lags:
        tau = q * dt
        r = np.exp(-(Gs_m - lam_m) * tau)                                # e / e^{−λτ}
        d = own_deficit(q)
        pred.append(((1 - r) * (1 - d) + r * (1 + b_m)) / (1 + b_m))   # per mode, × e^{−λτ} cancels in flat/bare
    pred = np.array(pred)                                                # (Q, m)
    # shells: the expectation of the shell average (modes of one shell share λ, Γ_s): the mode mean
    Wn = W / W.sum(axis=1, keepdims=True)
    pred_sh = pred @ Wn.T
    ratio = est["flat"][:, 1:] / est["flat"][:, :1] / (est["bare"][:, 1:] / est["bare"][:, :1])   # (R, Q−1, n_sh)
    reps = replicas(ratio)
    m, err = reps[0], np.sqrt((len(reps) - 2) / (len(reps) - 1) * np.sum((np.array(reps[1:]) - np.mean(reps[1:], 0)) ** 2, 0))
    on = (np.abs(pred_sh[1:] - 1) > 1e-3) & (err > 0)
    assert on.sum() > 20
    z, z_null = np.abs(m - pred_sh[1:])[on] / err[on], np.abs(m - 1)[on] / err[on]
    assert np.all(z < 4), np.max(z)
    assert np.max(z_null) > 4


def test_stationary_variance_of_the_coupled_starts_is_the_exact_ou_one():
    """fvk.studies.startbias.stationary_variance, the budget's variance constant of S(0) from a study's stationary B
    runs, in the linear scene (exact OU chain at λ = g|n|⁴, 32 pairs, 31 dof): the plain mean's t_max Var(mean/S)
    equals the exact one, t_max/(k N²) Σ_ij E^{2|i−j|} over the run's N steps (|ξ|²'s autocovariance S² E^{2j}, k
    modes a shell), per shell within the χ²_31 band that holds it with probability 1 − 1e-4 (about 0.35–2.1), and
    over the shells in their mean within 4σ (σ = sqrt(2/31)/sqrt(shells)); the same formula at twice the rate is
    rejected; the cross-fitted estimator's constant is under 1 % of the plain one's (its control is the chain's own
    Poisson solution up to O(Γ dt))."""
    from scipy.stats import chi2

    from fvk.studies.startbias import as_dataset, coupled_starts, stationary_variance

    K, g, dt, block, t_max = 3, 2.0, 1e-4, 0.05, 0.6
    r = coupled_starts(K, g, dt, "etd2", t_max, block, 32, 1, 3.0, seed=5, init="bare", scene="linear",
                       progress=False)
    ds = as_dataset(r, g)
    lat = Lattice(K)
    sel = lat.independent
    W, n = lat.shell_matrix(sel)
    k = (W > 0).sum(axis=1)
    lam = g * n**4
    N = int(round(t_max / dt))

    def exact(rate):
        rho = np.exp(-2 * rate * dt)                                # (shell,)
        j = np.arange(1, N)
        return t_max * (N + 2 * np.sum((N - j)[None] * rho[:, None] ** j[None], axis=1)) / (k * N**2)

    v, dof = stationary_variance(ds, "plain")
    assert dof == 31
    lo, hi = chi2.ppf(0.5e-4, dof) / dof, chi2.ppf(1 - 0.5e-4, dof) / dof
    ratio = v / exact(lam)
    assert np.all((ratio > lo) & (ratio < hi)), ratio
    assert abs(np.mean(ratio) - 1) < 4 * math.sqrt(2 / dof / len(n)), ratio
    assert abs(np.mean(v / exact(2 * lam)) - 1) > 4 * math.sqrt(2 / dof / len(n))
    vx, _ = stationary_variance(ds, "xfit")
    assert np.all(vx < 1e-2 * v), vx / v
