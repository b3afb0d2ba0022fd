"""``fvk paper ...``: the paper's analysis as commands, on committed and synthetic data.

The committed tables in README.md and docs/ equal what the commands print from the committed data
(``fvk paper embed --check``); each command's arithmetic is checked on synthetic fits where the answer is known."""

import argparse
import math
import os

import numpy as np
import pytest
import xarray as xr

from inprocess import run_fvk as fvk_in_process
from fvk.cli import embed
from fvk.paper import PaperError, ladder, pairs, startscale, table

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_fvk(*argv):
    """``fvk argv`` in this process, from the checkout's root (the commands' defaults are the committed data)."""
    return fvk_in_process(*argv, cwd=REPO)


#: the pages with generated blocks, each checked by a test of its own (so that the workers share them)
EMBED_PAGES = [os.path.relpath(p, REPO) for p in embed.default_pages(REPO)
               if embed.BLOCK.search(open(p, encoding="utf-8").read())]


def test_every_page_with_blocks_is_checked():
    assert {"README.md", "docs/results/paper.md", "docs/results/k-ladder.md", "docs/results/budget.md"} <= \
        set(EMBED_PAGES)


@pytest.mark.parametrize("page", [pytest.param(p, marks=pytest.mark.slow) if p.startswith("docs/investigations")
                                  else p for p in EMBED_PAGES])        # investigations: the full suite's
def test_the_committed_tables_are_what_the_commands_print(page):
    rc, out, _ = run_fvk("paper", "embed", "--check", page)
    assert rc == 0, out
    assert int(out.split("fvk paper embed: ")[1].split()[0]) >= 1


def test_embed_re_makes_a_stale_block(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("text\n<!-- fvk paper table --headline --fits results/paper/gamma.nc -->\n| stale |\n<!-- end -->\n")
    fits = os.path.join(REPO, "results", "paper", "gamma.nc")
    text, changed = embed.refresh(page.read_text().replace("results/paper/gamma.nc", fits))
    assert changed and "| stale |" not in text
    assert text.splitlines()[2].startswith("| g | Γ^stat/Γ^dyn")
    again, changed = embed.refresh(text)
    assert again == text and not changed


def fits(K=20, seeds=10, gs=(0.0, 1.0), cutoff="square", scale=1.0):
    """Synthetic fits of the shape fvk fit writes: Γ^dyn = scale n^4, Γ^stat = Γ^dyn (1 - 0.02 g-free), errors 1 %."""
    n = np.array([1.0, np.sqrt(2), 2.0, 3.0, 5.0])
    G = len(gs)
    gd = scale * np.tile(n ** 4, (G, 1))
    one = np.ones(G)
    ds = xr.Dataset({"gamma_dyn": (("g", "n"), gd), "gamma_dyn_err": (("g", "n"), 0.01 * gd),
                     "gamma_dyn_syst": (("g", "n"), 0.0 * gd), "gamma_stat": (("g", "n"), 0.98 * gd),
                     "gamma_stat_err": (("g", "n"), 0.01 * gd), "gamma_sce": (("g", "n"), 1.3 * gd),
                     "qlin_ratio_dt0": ("g", 0.98 * one), "qlin_ratio_dt0_err": ("g", 0.001 * one),
                     "qlin_ratio_dt0_syst": ("g", 0.002 * one), "sce_scale_dt0": ("g", 0.75 * one),
                     "sce_scale_dt0_err": ("g", 0.0003 * one), "C_dt0": ("g", 1.25 * one),
                     "C_dt0_err": ("g", 0.0004 * one), "A_paper": ("g", 0.137 * one)},
                    coords={"g": list(gs), "n": n})
    ds.attrs.update(K=K, n_max=K * math.sqrt(2), seeds=seeds, cutoff=cutoff)
    return ds


def test_headline_table_prints_each_g_at_dt0():
    rows = table.headline(fits()).splitlines()
    assert len(rows) == 4
    assert rows[3] == "| 1 | 0.9800 ± 0.0010 ± 0.0020 | 0.7500 ± 0.0003 | 1.2500 ± 0.0004 |"
    with pytest.raises(PaperError, match="dt -> 0"):
        table.headline(fits().drop_vars("C_dt0"))


def test_ladder_fixed_n_ratio_and_its_error():
    """Γ^dyn(K)/Γ^dyn(K_ref) at fixed n: 1.1 when the lattice's rates are 1.1 x, its error both lattices' 1 % in
    quadrature (1.1 x 0.01 x √2), and the paper's C-free ratio from the series A."""
    f = {("square", 14): fits(K=14, scale=1.1), ("square", 20): fits(K=20)}
    text = ladder.fixed_n_table(f)
    row = next(line for line in text.splitlines() if line.startswith("| 0 | 2 |"))
    measured, paper, sce = row.split("|")[3].split(" / ")
    q, e = (float(x) for x in measured.split(" ± "))
    assert q == pytest.approx(1.1, abs=5e-5) and e == pytest.approx(1.1 * 0.01 * math.sqrt(2), abs=5e-5)
    A = 0.137
    want = math.sqrt((A - math.log(2 / (14 * math.sqrt(2)))) / (A - math.log(2 / (20 * math.sqrt(2)))))
    assert float(paper) == pytest.approx(want, abs=5e-5) and float(sce) == pytest.approx(1.1, abs=5e-5)


def test_ladder_fixed_n_reference_has_every_g():
    """The reference lattice is the largest with every g and 10 seeds: a larger one with g = 0 alone (K = 34) is a
    column (its other g '—'), not the reference, so that every g keeps its rows."""
    one_g = fits(K=34).sel(g=[0.0])
    text = ladder.fixed_n_table({("square", 20): fits(K=20), ("square", 28): fits(K=28), ("square", 34): one_g})
    assert text.startswith("square, against K = 28:")
    assert "| K = 20: measured / paper / SCE | K = 34: measured / paper / SCE |" in text
    gs = {line.split("|")[1].strip() for line in text.splitlines()[4:]}
    assert gs == {f"{g:g}" for g in fits().g.values}
    assert next(line for line in text.splitlines() if line.startswith("| 1 | 2 |")).rstrip().endswith("| — |")


def test_start_scale_is_the_slow_shells_sce_over_stat():
    res = startscale.scales(fits(), shells=3)
    r, e, m = res[0.0]
    np.testing.assert_allclose(r, 1.3 / 0.98)
    np.testing.assert_allclose(e, r * 0.01 / 0.98)
    assert m == pytest.approx(1.3 / 0.98)


def pair(tmp_path, name, gs, **attrs):
    d = xr.Dataset({"S0_bias": ("g", np.arange(len(gs), dtype=float))}, coords={"g": list(gs)})
    d.attrs.update({"K": 20, "dt": 2.25e-6, "integrator": "etd2", "order": 2, "levels": 2, "realisations": 4,
                    "seed": 1, "t_total": 0.2, "t_burn": 0.1, "init": "sce", "init_scale": 1.0, **attrs})
    p = tmp_path / name
    d.to_netcdf(p)
    return str(p)


def test_join_pairs_along_g_keeps_each_ones_facts_and_refuses_a_mismatch(tmp_path):
    a, b = pair(tmp_path, "a.nc", [0.1], realisations=6), pair(tmp_path, "b.nc", [0.0, 1.0])
    out = pairs.join([a, b])
    assert list(out.g.values) == [0.0, 0.1, 1.0]
    assert out.attrs["realisations"] == 4 and out.attrs["realisations_by_g"] == "0.1: 6, 0: 4, 1: 4"
    with pytest.raises(PaperError, match="a g appears twice"):
        pairs.join([a, a])
    with pytest.raises(PaperError, match="dt"):
        pairs.join([a, pair(tmp_path, "c.nc", [0.5], dt=1e-6)])


def test_join_command_writes_and_refuses_an_output_among_its_inputs(tmp_path):
    a, b = pair(tmp_path, "a.nc", [0.1]), pair(tmp_path, "b.nc", [1.0])
    out = tmp_path / "joined.nc"
    rc, text, _ = run_fvk("paper", "join", "--pairs", a, b, "--out", str(out))
    assert rc == 0 and str(out) in text and xr.open_dataset(out).sizes["g"] == 2
    rc, _, err = run_fvk("paper", "join", "--pairs", a, b, "--out", a)
    assert rc == 2 and len(err.strip().splitlines()) == 1


def test_budget_projects_the_committed_configuration_with_a_given_step_cost(tmp_path):
    """The budget on the committed inputs with the steps' costs from a step-cost file: the error ratios the docs quote
    (they depend on the data alone) and the cost ratio = the configuration's steps x cost over the paper's (10 seeds
    x 1e7 steps per g at 3 x the cost); the newest session holding the steps asked for is the one used."""
    from fvk import RunConfig
    from fvk.paper import stepcosts
    from fvk.run.configfile import read_yaml

    run = RunConfig.of_sweep(read_yaml(os.path.join(REPO, "config", "paper.yaml")), g=0.0)
    c = {"integrator": run.integrator, "controls": run.controls, "precision": run.precision,
         "fft_planning": run.fft_planning}
    keys = stepcosts.step_keys(c)
    costs = tmp_path / "costs.json"
    stepcosts.save(str(costs), {"when": "then", "machine": "m", "us_per_step": {keys["config"]: 999.0}})
    stepcosts.save(str(costs), {"when": "now", "machine": "m", "us_per_step": {keys["config"]: 100.0,
                                                                              keys["paper"]: 300.0}})
    rc, out, err = run_fvk("paper", "budget", "--costs", costs)
    assert rc == 0, err
    assert "Γstat: 0.64 (with +2σ bias: 0.95)" in out and "Γdyn: 0.72 (with +2σ bias: 0.85)" in out
    assert f"{costs}, timed now (m)" in out
    want = (run.t_total / run.dt * 1e-4) / (10.0 / 1e-6 * 3e-4)
    assert f"({want:.3f} of the paper's budget)" in out.strip().splitlines()[-1]
    assert stepcosts.lookup(str(costs), c, derive=True) is None          # no session timed the plain step
    assert stepcosts.lookup(str(costs), c, derive=False)["config"] == pytest.approx(1e-4)


def test_a_step_cost_file_of_another_lattice_or_shape_is_refused(tmp_path):
    from fvk.paper import stepcosts

    bad = tmp_path / "c.json"
    bad.write_text('{"K": 14, "sessions": []}')
    with pytest.raises(PaperError, match="K = 14, not 20"):
        stepcosts.read(str(bad))
    bad.write_text("[1, 2]")
    with pytest.raises(PaperError, match="not a step-cost file"):
        stepcosts.read(str(bad))
    assert stepcosts.read(str(tmp_path / "none.json")) == []


def test_compare_a_sweep_with_itself_is_z_zero():
    rc, out, err = run_fvk("paper", "compare", "--short", "results/paper/gamma.nc", "--long", "results/paper/gamma.nc")
    assert rc == 0, err
    assert "all: chi2 0.0 / 192" in out


def test_a_missing_input_is_one_line_and_exit_2():
    rc, _, err = run_fvk("paper", "table", "--fits", "no/such.nc")
    assert rc == 2 and err.strip() == "fvk paper table: error: --fits: no such file: no/such.nc"
    rc, _, err = run_fvk("paper", "ladder", "--fits", "no/such.nc")
    assert rc == 2 and "no fits found" in err.splitlines()[-1]


def test_every_paper_command_has_help():
    from fvk.cli import build_parser
    from fvk.cli.paper import COMMANDS

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    paper = sub.choices["paper"]
    group = next(a for a in paper._actions if isinstance(a, argparse._SubParsersAction))
    assert set(group.choices) == set(COMMANDS)
    for name, p in group.choices.items():
        assert p.description, name
        for act in p._actions:
            assert act.help, f"fvk paper {name} {act.option_strings or act.dest}: no help"


def test_dt_extrapolation_combines_runs_by_their_realisations(tmp_path):
    """Two independent runs of the same ladder: each bias their realisation-weighted mean, its error from both (a run
    combined with an equal copy keeps its bias and its error falls by √2); the committed runs combine (exit 0)."""
    from fvk.paper.dtextrap import BIASES, combine

    f = os.path.join(REPO, "docs", "investigations", "dt_extrapolation_seed0.nc")
    one = combine([f])[0]
    two = combine([f, f])[0]
    assert two.attrs["realisations"] == 2 * one.attrs["realisations"]
    for v, e in BIASES:
        if v in one:
            np.testing.assert_allclose(two[v].values, one[v].values)
            np.testing.assert_allclose(two[e].values, one[e].values / math.sqrt(2))
    rc, out, err = run_fvk("paper", "dt-extrapolation", "--combine", "docs/investigations/dt_extrapolation_seed0.nc",
                           "docs/investigations/dt_extrapolation_seed1.nc")
    assert rc == 0, err
    assert "production window mean less the bias's" in out


def ladder_fits(limit, slope=-0.2, err=0.002, seeds=None, small=None):
    """Synthetic square-ladder fits whose Γ^stat/Γ^dyn at every shell is limit + slope/K exactly (errors ``err``,
    no window systematic); ``small``: (K, shell index) whose error is 1e-6 (a few-seed fluke)."""
    out = {}
    n = np.array([1.0, math.sqrt(2), 2.0, math.sqrt(5), 3.0, 4.0, 5.0, 6.0])
    for K in (10, 14, 20, 28):
        e = np.full((1, len(n)), err)
        if small and small[0] == K:
            e[0, small[1]] = 1e-6
        r = np.full((1, len(n)), limit + slope / K)
        ds = xr.Dataset({"ratio_stat_dyn": (("g", "n"), r), "ratio_stat_dyn_err": (("g", "n"), e),
                         "ratio_stat_dyn_syst": (("g", "n"), 0 * e),
                         "sce_scale": ("g", [0.77 + 0.1 / K]), "sce_scale_err": ("g", [0.001]),
                         "C": ("g", [1.0 + 0.1 / K]), "C_err": ("g", [0.001])}, coords={"g": [0.0], "n": n})
        ds.attrs.update(K=K, seeds=(seeds or {}).get(K, 10), cutoff="square")
        out[K] = ds
    return out


def test_line_fit_is_weighted_least_squares():
    """Against numpy's weighted polyfit with the unscaled covariance (the errors as given)."""
    from fvk.paper.continuum import line_fit

    rng = np.random.default_rng(3)
    x = 1 / np.array([10.0, 14, 20, 28])
    e = np.array([0.004, 0.003, 0.002, 0.005])
    y = 0.99 - 0.3 * x + e * rng.standard_normal(4)
    c, ce, a, chi2, dof = line_fit(x, y, e)
    p, cov = np.polyfit(x, y, 1, w=1 / e, cov="unscaled")
    assert c == pytest.approx(p[1], rel=1e-10) and a == pytest.approx(p[0], rel=1e-10)
    assert ce == pytest.approx(math.sqrt(cov[1, 1]), rel=1e-8)
    assert chi2 == pytest.approx(float(np.sum(((y - np.polyval(p, x)) / e) ** 2)), rel=1e-8) and dof == 2
    c0, ce0, _, _, dof0 = line_fit(np.zeros(4), y, e)                 # the constant form: the weighted mean
    assert c0 == pytest.approx(np.sum(y / e ** 2) / np.sum(1 / e ** 2)) and dof0 == 3
    assert ce0 == pytest.approx(1 / math.sqrt(np.sum(1 / e ** 2)))


def test_the_continuum_limit_and_its_verdict():
    """A ladder converging as 1/K to 1 extrapolates to 1 exactly (χ² 0) with verdict → 1; one converging to 0.98 is
    < 1 at > 2σ; the constant form, blind to the trend, calls the first < 1 (why more than one form is shown)."""
    from fvk.paper.continuum import extrapolate, ladder_values, verdict

    to_one = extrapolate(ladder_values(ladder_fits(1.0), 0.0, "ratio_stat_dyn", 2.0))
    c, ce, chi2, dof, _ = to_one["1/K"]
    assert c == pytest.approx(1.0, abs=1e-12) and chi2 == pytest.approx(0, abs=1e-12) and verdict(c, ce) == "→ 1"
    assert verdict(*to_one["const"][:2]) == "< 1"
    below = extrapolate(ladder_values(ladder_fits(0.98), 0.0, "ratio_stat_dyn", 2.0))["1/K"]
    assert below[0] == pytest.approx(0.98, abs=1e-12) and verdict(*below[:2]) == "< 1"


def test_few_seed_errors_take_student_t_and_are_pooled_across_shells():
    """K = 28 of 3 seeds: its error is t_68(2 dof) = 1.32 x the jackknife error (not 1 x); a shell whose 3-seed error
    is a fluke (1e-6) is raised to the reference lattice's error there times the median error ratio (here 1)."""
    from scipy import stats

    from fvk.paper.continuum import ladder_values

    t2, t9 = stats.t.ppf(0.5 + 0.6826894921370859 / 2, 2), stats.t.ppf(0.5 + 0.6826894921370859 / 2, 9)
    vals = dict((K, e) for K, _, e in ladder_values(ladder_fits(1.0, seeds={28: 3}), 0.0, "ratio_stat_dyn", 3.0))
    assert vals[28] == pytest.approx(0.002 * t2) and vals[20] == pytest.approx(0.002 * t9)
    fluke = ladder_fits(1.0, seeds={28: 3}, small=(28, 4))            # shell index 4: |n| = 3
    vals = dict((K, e) for K, _, e in ladder_values(fluke, 0.0, "ratio_stat_dyn", 3.0))
    assert vals[28] == pytest.approx(0.002 * t2)
    assert dict((K, e) for K, _, e in ladder_values(ladder_fits(1.0, small=(28, 4)), 0.0, "ratio_stat_dyn",
                                                    3.0))[28] == pytest.approx(1e-6 * t9)   # 10 seeds: kept


def test_each_g_takes_each_lattices_sweep_with_the_most_seeds():
    """K = 28 as a 3-seed sweep of two g beside a 10-seed one of g = 0: g = 0 takes the 10 seeds (and Student's t for
    9 dof), g = 0.1 the 3; the header names both counts."""
    from scipy import stats

    from fvk.paper.continuum import ladder_values, table

    few = ladder_fits(1.0, seeds={28: 3})
    many = ladder_fits(0.99, seeds={28: 10})
    fits = {K: xr.concat([f, f.assign_coords(g=[0.1])], "g") for K, f in few.items()}
    fits[28] = ladder.combine(fits[28], many[28])
    np.testing.assert_array_equal(fits[28].ratio_stat_dyn.sel(g=0.0), many[28].ratio_stat_dyn.sel(g=0.0))
    np.testing.assert_array_equal(fits[28].ratio_stat_dyn.sel(g=0.1), few[28].ratio_stat_dyn.sel(g=0.0))
    t2, t9 = (stats.t.ppf(0.5 + 0.6826894921370859 / 2, dof) for dof in (2, 9))
    assert dict((K, e) for K, _, e in ladder_values(fits, 0.0, "ratio_stat_dyn", 3.0))[28] == pytest.approx(0.002 * t9)
    assert dict((K, e) for K, _, e in ladder_values(fits, 0.1, "ratio_stat_dyn", 3.0))[28] == pytest.approx(0.002 * t2)
    text = table(fits)
    assert "K = 28 (3/10 seeds)" in text
    at0 = next(r for r in text.splitlines() if r.startswith("| 0 | Γ^stat/Γ^dyn, \\|n\\| = 2 |"))
    assert f" {0.99 - 0.2 / 28:.4f} ± " in at0           # K = 28's cell is the 10-seed sweep's (the others: 1 - 0.2/K)


def test_continuum_command_on_the_committed_ladder():
    rc, out, err = run_fvk("paper", "continuum")
    assert rc == 0, err
    assert "K = 28" in out and "the fixed shells together" in out


def test_local_rate_and_late_fits_on_known_decays():
    """A pure exponential has one local rate and the same fitted rate from every start; a sum of two exponentials
    starts at the weighted mean rate and settles to the slower one, and the fits from later starts approach it."""
    from fvk.paper.localrate import fit_from, local_rates

    t = np.concatenate([[0.0], np.geomspace(1e-6, 2.0, 120)])
    one = np.exp(-3.0 * t)[None, :]
    _, rate = local_rates(t, one)
    np.testing.assert_allclose(rate[0][np.isfinite(rate[0])], 3.0, rtol=1e-9)
    rng = np.random.default_rng(0)
    S = np.stack([np.stack([np.exp(-3.0 * t), np.exp(-5.0 * t)]) * (1 + 1e-3 * rng.standard_normal((2, 1)))
                  for _ in range(6)])                                    # (seed, shell, t): a factor per seed
    for t0 in (0.0, 1e-4, 1e-3):
        gamma, reps = fit_from(t, S, t0)
        np.testing.assert_allclose(gamma, [3.0, 5.0], rtol=1e-9)
        assert reps.shape == (6, 2)
    two = (0.5 * np.exp(-1.0 * t) + 0.5 * np.exp(-10.0 * t))[None, :]
    mid, rate = local_rates(t, two)
    assert rate[0, 0] == pytest.approx(5.5, rel=1e-3)                  # the weighted mean at t -> 0
    late = rate[0][(mid > 1.0) & np.isfinite(rate[0])]
    assert late.size and np.all(np.abs(late - 1.0) < 0.02)             # the slower rate once the fast one is gone
    g0 = fit_from(t, np.stack([np.stack([two[0]])] * 3), 0.0)[0][0]
    g3 = fit_from(t, np.stack([np.stack([two[0]])] * 3), 1e-1)[0][0]
    assert g0 > g3 > 1.0                                               # later starts fit the slower decay


def test_local_rate_command_reproduces_the_headline_window_mean():
    """From t = 0 the command's window mean is the fits' own qlin_ratio (same rule, same weights), the published
    0.9814 at g = 0; from 10⁻³ it is higher."""
    import xarray as xr

    rc, out, err = run_fvk("paper", "local-rate")
    assert rc == 0, err
    row = next(ln for ln in out.splitlines() if ln.startswith("| 0 |"))
    cells = [c.strip() for c in row.split("|")[2:5]]
    t0, t3 = (float(c.split(" ± ")[0]) for c in (cells[0], cells[2]))
    with xr.open_dataset(os.path.join(REPO, "results", "paper", "gamma.nc")) as f:
        assert t0 == pytest.approx(float(f.qlin_ratio.sel(g=0)), abs=5e-5)
    assert t3 > t0


def test_fits_at_a_bound_or_nan_are_warned_about():
    """A free A at its search's bound and a NaN C are named in fit_warnings and in the summary's Warnings (issue 37
    item 7: the summary printed A = 999 +- 4.9e+02 and chi2/dof nan without a word); the committed fits have none."""
    import xarray as xr

    from fvk.sweep.fit import fit_warnings
    from fvk.sweep.plots import summary

    with xr.open_dataset(os.path.join(REPO, "results", "ladder", "k10", "gamma.nc")) as f:
        fits = f.load()
    assert fit_warnings(fits) == [] and "Warnings:" not in summary(fits)
    fits["A_freeA"][0] = 999.4
    fits["C"][1] = np.nan
    warn = fit_warnings(fits)
    assert any("g = 0:" in w and "bound of its search" in w for w in warn)
    assert any("g = 0.01:" in w and "C of the paper's form is NaN" in w for w in warn)
    assert "Warnings:" in summary(fits)


def test_timestep_table_shows_each_integrators_order():
    """fvk paper timestep on the committed error study: one row per ladder entry; at the top shell the S(0) bias
    of etd2 falls by more than 3 per halving of dt (second order) and that of eem by 1.6-2.6 (first order), so a
    table with a wrong column, scale or sign fails."""
    from fvk.paper.timestep import table as timestep

    err = xr.open_dataset(os.path.join(REPO, "results", "studies", "error_vs_runtime.nc"))
    rows = [r.split("|")[1:-1] for r in timestep(err).splitlines()[2:] if r.startswith("| ")]
    assert len(rows) == int(np.isfinite(err.dt.values).sum())
    for K in (10, 20):
        for name, lo, hi in (("etd2", 3.0, 99.0), ("eem", 1.6, 2.6)):
            mine = sorted((float(r[2]), abs(float(r[4].split("/")[1].split("±")[0]))) for r in rows
                          if int(r[0]) == K and r[1].strip() == name)
            for (dt1, b1), (dt2, b2) in zip(mine, mine[1:]):
                assert dt2 == pytest.approx(2 * dt1) and lo < b2 / b1 < hi, (K, name, dt1, b1, b2)


def test_ladder_combines_two_sweeps_of_one_lattice_per_g():
    """fvk paper ladder with a 3-seed sweep of g = 0, 0.1 and a 10-seed one of g = 0 on the same lattice: g = 0 from
    the 10 seeds, g = 0.1 from the 3, the counts per g kept and printed."""
    few = ladder_fits(1.0, seeds={28: 3})[28]
    few = xr.concat([few, few.assign_coords(g=[0.1])], "g")
    many = ladder_fits(0.99, seeds={28: 10})[28]
    both = ladder.combine(few, many)
    assert list(both.g.values) == [0.0, 0.1] and list(both.seeds.values) == [10, 3]
    np.testing.assert_array_equal(both.ratio_stat_dyn.sel(g=0.0), many.ratio_stat_dyn.sel(g=0.0))
    np.testing.assert_array_equal(both.ratio_stat_dyn.sel(g=0.1), few.ratio_stat_dyn.sel(g=0.1))
    assert ladder.seeds(both) == "3/10" and ladder.seeds(both, 0.0) == "10" and int(both.attrs["seeds"]) == 3


def test_cv_summary_is_the_shell_median_of_each_estimators_ratio():
    """fvk paper cv --summary on the committed production sets: each cell is the median (and range) over the shells
    of the per-shell table's column, and the estimators rank as measured: shadow < internal < cross-fitted."""
    from fvk.paper.cv import summary, table

    sets = [xr.open_dataset(os.path.join(REPO, "results", "cv_production", f"g{g}.nc")) for g in ("0.1", "0")]
    rows = summary(sets).splitlines()[2:]
    assert len(rows) == 3
    meds = [[float(c.split("(")[0].strip(" *")) for c in r.split("|")[2:-1]] for r in rows]
    for j, (ds, col) in enumerate(((sets[0], 4), (sets[1], 4), (sets[0], 8), (sets[1], 8))):
        assert meds[2][j] == pytest.approx(np.median([r[col] for r in table(ds)]), abs=0.05)
        assert meds[0][j] < meds[1][j] < meds[2][j]


def test_ladder_figures_are_drawn_from_synthetic_fits(tmp_path):
    """fvk paper ladder's figures from synthetic square-ladder fits holding what each figure reads: every figure file is
    written (the ratio figure among them)."""
    from fvk.paper import ladder as lad

    fits = {}
    for K, f in ladder_fits(1.0, seeds={28: 3}).items():
        n = f.n.values
        one = ("g", "n"), np.ones((1, len(n)))
        f = f.assign(gamma_dyn=(one[0], n[None, :] ** 4), gamma_dyn_err=(one[0], 0.01 * n[None, :] ** 4),
                     gamma_dyn_syst=one, gamma_sce=(one[0], n[None, :] ** 4), A_freeA=("g", [0.1]),
                     A_freeA_err=("g", [0.01]), A_paper=("g", [0.137]), C_syst=("g", [0.001]),
                     C_axis=("g", [1.0]), C_axis_err=("g", [0.01]), C_diag=("g", [1.0]), C_diag_err=("g", [0.01]),
                     sce_scale_syst=("g", [0.0]))
        f.attrs.update(n_max=K * math.sqrt(2), integrator="etd2")
        fits[("square", K)] = f
    lad.figures(fits, str(tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k_ladder_fits.png", "k_ladder_gamma_square.png",
                                                         "k_ladder_ratio.png"]


def test_systematics_of_exact_decays_are_zero_and_the_headline_is_fvk_fits():
    """fvk paper systematics: per-seed S = a_seed,n e^{−Γ_n t} with mean amplitude n²/(2Γ_n) (Γ^stat = Γ^dyn) and Γ_n on
    the paper's form: every choice gives the ratio 1 and C = C0 exactly, so every move is 0; a fast early component
    raises the ratio when the fit starts later, and that move is counted.  On the committed sweep the headline column
    is fvk fit's window mean (gamma.nc's qlin_ratio) to 1e-4."""
    from fvk.paper import systematics
    from fvk.sweep.analysis import paper_form

    rng = np.random.default_rng(2)
    n_max, A, C0 = 8.0, 1.5, 0.9
    n = np.array([1.0, np.sqrt(2), 2.0, np.sqrt(5), 3.0, 4.0, 5.0, 6.0])
    G = n_max**4 * C0 * paper_form(n / n_max, A)
    t = np.arange(400) * 2e-5
    a = rng.uniform(0.8, 1.2, (6, len(n)))
    a /= a.mean(axis=0)
    S = (a * (n**2 / (2 * G)))[:, :, None] * np.exp(-G[None, :, None] * t)
    v = systematics.variants(t, n, S, n_max, A)
    for k, (ratio, _, C, _) in v.items():
        if np.isfinite(ratio):
            assert ratio == pytest.approx(1.0, abs=1e-9) and C == pytest.approx(C0, rel=1e-9), k
    assert all(x == pytest.approx(0.0, abs=1e-9) for x in systematics.moves(v).values())
    fast = S * (1 + 0.2 * np.exp(-40 * G[None, :, None] * t)) / 1.2         # the same S(0), faster at first
    mv = systematics.moves(systematics.variants(t, n, fast, n_max, A))
    assert mv[("start", "ratio")] > 1e-3
    shells = xr.open_dataset(os.path.join(REPO, "results", "paper", "S.nc"))
    fits = xr.open_dataset(os.path.join(REPO, "results", "paper", "gamma.nc"))
    out = systematics.tables(shells.isel(g=[0]).load(), fits)
    assert f"| 0 | {float(fits.qlin_ratio.sel(g=0)):.4f} ±" in out


def test_studies_sections_from_the_committed_study_files(tmp_path):
    """fvk paper studies: the linear scene's exact schemes (eem, etd2: the linear part integrated exactly) have a mean
    z² near Student-t's (R − 1)/(R − 3) = 3 at R = 4 and eem-sce's explicit remainder does not; the statistical error
    falls about as T^−1/2; a missing study file is one line naming the command that makes it."""
    import re

    rc, out, err = run_fvk("paper", "studies", "--section", "linear")
    assert rc == 0, err
    z2 = {(m.group(1), m.group(2)): float(m.group(3))
          for m in re.finditer(r"\* (\S+), dt = (\S+):.*mean z² ([\d.]+)", out)}
    assert len(z2) == 9
    assert all(v < 5 for (name, _), v in z2.items() if name in ("eem", "etd2"))
    assert all(v > 20 for (name, _), v in z2.items() if name == "eem-sce")
    rc, out, err = run_fvk("paper", "studies", "--section", "statistics")
    assert rc == 0, err
    slopes = [float(x) for x in re.findall(r"log-log slope (-?[\d.]+)", out)]
    assert len(slopes) == 6 and all(-0.75 < s < -0.4 for s in slopes), slopes
    rc, _, err = run_fvk("paper", "studies", "--section", "stability", "--studies", tmp_path)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "fvk study stability" in err, err


def test_startbias_table_is_the_text_and_the_window_means_are_of_window_bias():
    """``fvk paper startbias --table`` (the budget page's embedded table) holds the text output's numbers, and each
    row's mean over n <= n_max/4 is the mean of fvk.studies.startbias.window_bias over those shells (its error the
    shells' errors in quadrature over their count), on the committed scaled-start study."""
    import re

    from fvk.numerics.lattice import Lattice
    from fvk.paper.constants import measured_constants
    from fvk.studies.startbias import window_bias

    f = "results/studies/start_bias_scaled.nc"
    rc, text, _ = run_fvk("paper", "startbias", "--file", f)
    rc2, table, _ = run_fvk("paper", "startbias", "--file", f, "--table")
    assert rc == rc2 == 0
    num = re.compile(r"[+-]\d+\.\d+")              # signed: the biases (the errors are unsigned)
    rows_t = [num.findall(l) for l in text.splitlines() if "|" in l and num.search(l)]
    rows_m = [num.findall(l) for l in table.splitlines() if l.startswith("| [")]
    assert len(rows_t) == len(rows_m) > 0
    assert rows_t == rows_m                       # the signed values: each shell's bias and the mean, same digits
    with xr.open_dataset(os.path.join(REPO, f)) as ds:
        d = ds.sel(g=0.0).load()
    n_max = Lattice(int(ds.attrs["K"])).n_max
    w = d.n.values <= n_max / 4 * (1 + 1e-12)
    mc = measured_constants(os.path.join(REPO, "results/cv_production/g0.nc"), n_max)   # β = S/S_SCE's S
    b, e = window_bias(d, 0.05, 0.4, "xfit", np.interp(d.n.values, mc["n"], mc[("S0", "mean")]))
    line = next(l for l in table.splitlines() if l.startswith("| [0.05, 0.45] | xfit"))
    mean, err = (float(x) for x in re.findall(r"[+-]?\d+\.\d+", line.split("|")[-2]))
    assert abs(mean - 100 * b[w].mean()) <= 5e-4 and abs(err - 100 * np.sqrt((e[w] ** 2).sum()) / w.sum()) <= 5e-4


def test_few_seed_scalar_errors_are_pooled_through_the_shells_gamma_dyn_errors():
    """κ of a 3-seed K = 28 whose jackknife error is a fluke (1e-6) is raised to the 10-seed reference's κ error
    (0.001) times the median ratio of the two lattices' relative Γ^dyn errors over their shells (2 here), then
    Student's t for 2 dof; the same lattice at 10 seeds keeps its own error."""
    from scipy import stats

    from fvk.paper.continuum import ladder_values

    def with_gamma(fits, ratio_at_28):
        for K, f in fits.items():
            rel = 0.01 * (ratio_at_28 if K == 28 else 1.0)
            f["gamma_dyn"] = (("g", "n"), np.ones((1, f.sizes["n"])) * f.n.values ** 4)
            f["gamma_dyn_err"] = f["gamma_dyn"] * rel
        return fits

    t2 = stats.t.ppf(0.5 + 0.6826894921370859 / 2, 2)
    fits = with_gamma(ladder_fits(1.0, seeds={28: 3}), 2.0)
    fits[28]["sce_scale_err"] = ("g", [1e-6])
    vals = dict((K, e) for K, _, e in ladder_values(fits, 0.0, "sce_scale"))
    assert vals[28] == pytest.approx(0.001 * 2.0 * t2, rel=1e-9)
    fits = with_gamma(ladder_fits(1.0), 2.0)
    fits[28]["sce_scale_err"] = ("g", [1e-6])
    t9 = stats.t.ppf(0.5 + 0.6826894921370859 / 2, 9)
    assert dict((K, e) for K, _, e in ladder_values(fits, 0.0, "sce_scale"))[28] == pytest.approx(1e-6 * t9)


def test_summary_says_what_few_seed_errors_are_worth():
    """The summary of a few-seed sweep says how many degrees of freedom its errors have (6 seeds: t_68 = 1.11, ~32 %
    uncertain; 4: 1.20, ~41 %) and which weights its window mean, C and κ took (smoothed across shells where the
    fit's comment says so, as fvk fit's do below 10 seeds; the older disk K = 14 fits' own 1/err²; a fits file
    whose window mean alone was smoothed says that); a 10-seed one's does not carry the line."""
    from fvk.sweep import analysis, fit
    from fvk.sweep.plots import summary

    with xr.open_dataset(os.path.join(REPO, "results/ladder/disk_k14/gamma.nc")) as old, \
            xr.open_dataset(os.path.join(REPO, "results/ladder/k28/g0/gamma.nc")) as many:
        assert int(old.attrs["seeds"]) == 4 and int(many.attrs["seeds"]) == 10
        few = many.load().copy()
        few.attrs["seeds"] = 6                          # the comments fvk fit writes at any seed count
        six = ("(6 seeds: every error here has 5 degrees of freedom, itself uncertain by ~32 % and a 68 % interval "
               "1.11 x ")
        four = ("(4 seeds: every error here has 3 degrees of freedom, itself uncertain by ~41 % and a 68 % interval "
                "1.20 x ")
        few["qlin_ratio"].attrs["comment"] = fit._weights("ratio_stat_dyn_err")          # as fvk fit writes it
        for key in ("C", "sce_scale"):                  # as fvk fit wrote them before C and κ were smoothed
            assert analysis.SMOOTHED_WEIGHTS not in few[key].attrs["comment"]
        assert six + "wide; the window mean weights its shells by their errors smoothed across shells (C and kappa " \
                     "by their own 1/err^2), and" in summary(few)
        for key in ("C", "sce_scale"):                  # as fvk fit writes them now
            few[key].attrs["comment"] = fit._weights("gamma_dyn_err")
        assert six + "wide; the window mean, C and kappa weight their shells by their errors smoothed across shells, " \
                     "and fvk paper continuum" in summary(few)
        assert four + "wide; the 1/err^2 weights come from them too" in summary(old.load())
        assert "degrees of freedom, itself" not in summary(many.load())
