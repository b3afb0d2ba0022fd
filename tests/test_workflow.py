"""The Snakemake sweep: lint, dry-run DAG, schema, a tiny end-to-end sweep, kill and resume."""

import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SNAKEMAKE = shutil.which("snakemake", path=os.path.dirname(sys.executable)) or shutil.which("snakemake")
pytestmark = [pytest.mark.skipif(SNAKEMAKE is None, reason="snakemake not installed"), pytest.mark.slow]


def env():
    e = dict(os.environ)
    e["PATH"] = os.path.dirname(sys.executable) + os.pathsep + e.get("PATH", "")
    return e


def smk(workdir, *args, timeout=600, **kw):
    return subprocess.run([SNAKEMAKE, "-s", os.path.join(REPO, "Snakefile"), "--directory", str(workdir),
                           *args], capture_output=True, text=True, timeout=timeout, env=env(), **kw)


@pytest.fixture
def workdir(tmp_path):
    shutil.copytree(os.path.join(REPO, "config"), tmp_path / "config")
    return tmp_path


def test_lint_clean(workdir):
    r = smk(workdir, "--lint")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Lints for" not in r.stdout + r.stderr


def test_rules_are_snakefmt_clean():
    """The Snakemake catalog's formatting standard (issue 37 item 4): snakefmt --check changes nothing."""
    fmt = shutil.which("snakefmt", path=os.path.dirname(sys.executable)) or shutil.which("snakefmt")
    assert fmt, "snakefmt is in the test extra"
    r = subprocess.run([fmt, "--check", "Snakefile", "workflow/rules"], cwd=REPO, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_default_dry_run_has_40_simulations(workdir):
    """The default sweep's plan; the dry run changes nothing but Snakemake's own .snakemake/ (issue 37 item 1: no
    results folder made, nothing probed left behind)."""
    before = tree(workdir)
    r = smk(workdir, "-n", "--cores", "2")
    assert r.returncode == 0, r.stderr
    assert tree(workdir) == before
    table = r.stdout + r.stderr
    line = next(ln for ln in table.splitlines() if ln.split()[:1] == ["simulate"])
    assert line.split()[1] == "40"
    assert "merge" in table and "fit" in table and "plots" in table


def test_config_override_of_K(workdir):
    r = smk(workdir, "-n", "--cores", "2", "--config", "Kmax=3", "seeds=2")
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in (r.stdout + r.stderr).splitlines() if ln.split()[:1] == ["simulate"])
    assert line.split()[1] == "8"
    assert "--K 3" in subprocess.run([SNAKEMAKE, "-s", os.path.join(REPO, "Snakefile"), "--directory",
                                      str(workdir), "-n", "-p", "--cores", "2", "--config", "Kmax=3"],
                                     capture_output=True, text=True, env=env(), timeout=120).stdout


@pytest.mark.parametrize("override, key", [("Kk=3", "Kk"), ("Kmax=0", "Kmax"), ("scene=cubic", "cubic")])
def test_schema_rejects_bad_config(workdir, override, key):
    r = smk(workdir, "-n", "--cores", "1", "--config", override)
    assert r.returncode != 0
    assert key in r.stdout + r.stderr
    assert not (workdir / "results").exists()


def test_tiny_sweep_end_to_end(tmp_path):
    """The catalog's test setup as its CI runs it (`snakemake --directory .test`, here a copy): the whole workflow."""
    workdir = tmp_path / ".test"
    shutil.copytree(os.path.join(REPO, ".test"), workdir, ignore=shutil.ignore_patterns("results", ".snakemake"))
    r = smk(workdir, "--cores", "2")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    res = workdir / "results"
    m = xr.open_dataset(res / "merged" / "S.nc")
    assert m.S.dims == ("g", "seed", "n", "t") and m.sizes["g"] == 2 and m.sizes["seed"] == 2
    assert m.S_mode.dims == ("g", "seed", "nx", "ny", "t") and m.sizes["nx"] == 9
    assert list(m.g.values) == [0.0, 0.1] and list(m.seed.values) == [0, 1]
    assert "units" in m.S.attrs and "units" in m.t.attrs
    assert m.n_modes.dims == ("n",) and m.n_samples.dims == ("t",)         # kept once, not per (g, seed)
    assert m.attrs["n_max"] == pytest.approx(m.attrs["K"] * 2**0.5)        # the lattice's radius
    # the merged data are the run files' data
    run = xr.open_dataset(res / "runs" / "g0.1" / "seed1.nc")
    assert np.array_equal(m.S.sel(g=0.1, seed=1).values, run.S.values, equal_nan=True)
    f = xr.open_dataset(res / "fits" / "gamma.nc")
    for v in ("gamma_dyn", "gamma_dyn_err", "gamma_stat", "gamma_stat_err", "gamma_sce", "C",
              "ratio_stat_dyn", "ratio_dyn_sce"):
        assert v in f and f[v].dims[0] == "g"
    # the fits are of the merged data (their physics is tested against oracles elsewhere): Γ^stat is
    # n²/(2 S(0)) of the seed mean of the estimator the file names, the ratio is Γ^stat/Γ^dyn
    est = m[f.attrs["estimator"]].isel(t=0).mean("seed")
    np.testing.assert_allclose(f.gamma_stat.values, m.n.values**2 / (2 * est.values), rtol=1e-12)
    low = f.ratio_stat_dyn.isel(n=slice(0, 3)).values
    assert np.all(np.isfinite(low))
    np.testing.assert_allclose(f.ratio_stat_dyn.values, (f.gamma_stat / f.gamma_dyn).values, rtol=1e-12)
    for name in ("fig1_S_t", "fig2_gamma_dyn", "fig3_gamma_g0", "fig4_ratio", "fig5_sce", "fig6_anisotropy"):
        assert (res / "figures" / f"{name}.png").stat().st_size > 1000
    # the compact outputs for committing: fits, shell S without per-mode fields, figures, README
    pub = tmp_path / "pub"
    r = subprocess.run([sys.executable, "-m", "fvk.cli", "publish", "--results", str(res), "--out", str(pub)],
                       capture_output=True, text=True, timeout=120, env=env())
    assert r.returncode == 0, r.stderr
    sh = xr.open_dataset(pub / "S.nc")
    head = f.attrs["estimator"]                                # the estimate the fits use, per seed
    assert "S_mode" not in sh and sh[head].dtype == np.float32
    assert np.array_equal(sh[head].values, m[head].values.astype(np.float32), equal_nan=True)
    assert all(v == head or "seed" not in sh[v].dims for v in sh.data_vars if "t" in sh[v].dims)
    assert (pub / "gamma.nc").exists() and (pub / "figures" / "fig6_anisotropy.png").exists()
    assert "wall time" in (pub / "README.md").read_text()
    # nothing left to do
    r = smk(workdir, "-n", "--cores", "2")
    assert "Nothing to be done" in r.stdout + r.stderr
    # a self-contained report with the five figures
    r = smk(workdir, "--report", "report.html")
    assert r.returncode == 0, r.stderr[-2000:]
    html = (workdir / "report.html").read_text(errors="replace")
    assert all(f"fig{i}" in html for i in range(1, 7))
    assert '"summary.txt"' in html and "sweep: for each bending parameter" in html   # the summary, the description


def test_sweep_killed_and_resumed(workdir):
    args = ["--cores", "2", "--configfile", "config/tiny.yaml", "--config", "t_total=25.0", "checkpoint_every=0.5",
            "seeds=2", "g_values=[0.1]"]
    res = workdir / "results" / "tiny"
    p = subprocess.Popen([SNAKEMAKE, "-s", os.path.join(REPO, "Snakefile"), "--directory", str(workdir), *args],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env(), start_new_session=True)
    t0 = time.time()
    while not list((res / "checkpoints").glob("*.h5")) if (res / "checkpoints").exists() else True:
        assert p.poll() is None and time.time() - t0 < 120
        time.sleep(0.1)
    time.sleep(1.0)
    os.killpg(p.pid, signal.SIGKILL)                       # snakemake and its jobs, no clean-up
    p.wait(timeout=30)
    assert not (res / "merged" / "S.nc").exists()
    assert smk(workdir, *args, "--unlock").returncode == 0          # the lock a SIGKILL leaves behind
    r = smk(workdir, *args, "--rerun-incomplete")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    logs = "".join(p.read_text() for p in (res / "logs" / "simulate").glob("*.log"))
    assert "resumed from" in logs
    assert (res / "merged" / "S.nc").exists() and not list((res / "checkpoints").glob("*.h5"))


def test_sigint_to_snakemake_alone_then_plain_rerun(workdir):
    """A real SIGINT to snakemake alone (not its jobs) while a simulation runs: Snakemake waits for the job, which
    writes its run file, and records it as incomplete.  The workflow does not edit Snakemake's records (issue 37
    item 1): the plain re-run stops with Snakemake's own message, fvk status counts the run done, and Snakemake's
    own `--cleanup-metadata FILE` keeps it, so the re-run goes on without simulating it again."""
    args = ["--cores", "1", "--configfile", "config/tiny.yaml", "--config", "t_total=25.0", "seeds=2",
            "g_values=[0.1]"]
    res = workdir / "results" / "tiny"
    p = subprocess.Popen([SNAKEMAKE, "-s", os.path.join(REPO, "Snakefile"), "--directory", str(workdir), *args],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env())
    lock = res / "runs" / "g0.1" / ".seed0.nc.lock"
    t0 = time.time()
    while not lock.exists():                                    # the job is running: it holds its output's lock
        assert p.poll() is None and time.time() - t0 < 120
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=300)
    assert p.returncode != 0 and "Terminating processes on user request" in out, out[-2000:]
    run = res / "runs" / "g0.1" / "seed0.nc"
    assert run.exists()
    r = smk(workdir, *args)
    assert r.returncode != 0 and "IncompleteFilesException" in r.stdout + r.stderr and "--cleanup-metadata" in \
        r.stdout + r.stderr, r.stderr[-2000:]
    s = subprocess.run([sys.executable, "-m", "fvk.cli", "status", "--configfile", "config/tiny.yaml", "--results",
                        str(res), "-v"], cwd=workdir, capture_output=True, text=True, env=env())
    assert s.returncode == 0 and "runs done" in s.stdout and "g0.1/seed0" not in s.stdout, s.stdout + s.stderr
    # it drops the incomplete mark, then exits 1 saying the job's metadata "was not present" (the job never
    # reported back): expected, as its message says
    smk(workdir, "--cleanup-metadata", str(run.relative_to(workdir)))
    before = run.stat().st_mtime_ns
    r = smk(workdir, *args)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert run.stat().st_mtime_ns == before and (res / "merged" / "S.nc").exists()


def test_kept_runs_carry_a_sweep_over_a_fresh_checkout(workdir):
    """keep_runs: every run is kept as a slim run file that the merge reads; with the run files, checkpoints and
    Snakemake's records gone (a fresh checkout of what was committed), the same command re-makes no
    simulation and gives the same merged S to float32 round-off."""
    args = ["--cores", "2", "--configfile", "config/tiny.yaml", "--config", "seeds=2", "g_values=[0.1]",
            "keep_runs=kept"]
    r = smk(workdir, *args)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    res = workdir / "results" / "tiny"
    kept = sorted((workdir / "kept").rglob("*.nc"))
    assert len(kept) == 2
    before = xr.open_dataset(res / "merged" / "S.nc").load()
    shutil.rmtree(res)
    shutil.rmtree(workdir / ".snakemake")
    r = smk(workdir, *args)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "rule simulate" not in r.stdout + r.stderr and not (res / "runs").exists()
    after = xr.open_dataset(res / "merged" / "S.nc")
    np.testing.assert_allclose(after["S"].values, before["S"].values, rtol=1e-6, atol=1e-7)
    s = subprocess.run([sys.executable, "-m", "fvk.cli", "status", "--configfile", "config/tiny.yaml"],
                       cwd=workdir, capture_output=True, text=True, env=env())
    assert s.returncode == 0


def test_theory_gets_the_simulations_lattice(workdir):
    """A disk sweep with n_max: the theory jobs are built on the same lattice (K, cutoff and n_max), so
    `fvk fit` finds theory and runs alike (theory.smk once passed K and cutoff only)."""
    cfg = workdir / "disk.yaml"
    cfg.write_text((workdir / "config" / "tiny.yaml").read_text().replace("cutoff: square", "") +
                   "\ncutoff: disk\nn_max: 3.5\n")
    r = smk(workdir, "-n", "-p", "--cores", "1", "--configfile", str(cfg))
    assert r.returncode == 0, r.stderr[-2000:]
    theory = [ln for ln in r.stdout.splitlines() if "fvk.cli theory" in ln]
    assert theory and all("--cutoff disk" in ln and "--n-max 3.5" in ln and "--K 4" in ln for ln in theory), theory


def test_studies_target_dry_run(workdir):
    """`snakemake studies` plans the seven study files and the report, from config/studies.yaml."""
    r = smk(workdir, "-n", "--cores", "2", "studies")
    assert r.returncode == 0, r.stderr
    table = r.stdout + r.stderr
    line = next(ln for ln in table.splitlines() if ln.split()[:1] == ["study"])
    assert line.split()[1] == "7"
    assert "simulate" not in table


def test_studies_target_end_to_end_tiny(workdir):
    """The studies target at toy size: five study files, three figures and the summary."""
    r = smk(workdir, "--cores", "2", "studies", "--config", "studies_config=config/studies_tiny.yaml",
            "results=results/tiny")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    res = workdir / "results" / "tiny" / "studies"
    for f in ("work_precision", "stability_map", "stat_error_vs_T"):
        assert (res / f"{f}.png").stat().st_size > 1000
    summary = (res / "summary.md").read_text()
    for part in ("Time-step bias", "Recommended", "Linear scene", "Statistical error", "Stability",
                 "Single against double", "Control variate"):
        assert part in summary
    for f in sorted(res.glob("*.nc")):              # CF: a unit on every number a study writes
        d = xr.open_dataset(f)
        bare = [v for v in list(d.data_vars) + list(d.coords) if d[v].dtype.kind in "fiu" and "units" not in d[v].attrs]
        assert not bare, (f.name, bare)
    st = xr.open_dataset(res / "stability.nc")
    assert st.stable.sel(multiple=0.5).all() and not st.stable.sel(g=0.0, multiple=4.0).any()
    cv = xr.open_dataset(res / "control_variate.nc")
    f = cv.f_beta1.sel(K=3, g=0.1).values
    assert np.all(np.isfinite(f[np.isfinite(cv.n.sel(K=3, g=0.1).values)]))
    # 4 blocks x 2 realisations = 8 samples per shell: with no reduction (f = 1) f_beta1 is a ratio of two
    # 7-dof variances, above F(7, 7)'s 95 % point at a shell with probability 0.05 (blocks taken independent),
    # at >= 5 of the 9 shells with probability 3e-5; a shadow on other noise would give f ~ 0.5
    from scipy import stats

    assert np.count_nonzero(f > stats.f.ppf(0.95, 7, 7)) >= 5, f
    b = xr.open_dataset(res / "burnin.nc")
    assert list(b.init.values) == ["flat", "sce"] and b.S0.sel(init="flat").values[0, 0] < b.S0.sel(init="sce").values[0, 0]


def test_config_override_of_g_and_values_checked_before_any_job(workdir):
    r = smk(workdir, "-n", "-p", "--cores", "2", "--config", "g_values=[0.5, 2]", "seeds=2")
    assert r.returncode == 0, r.stderr
    out = r.stdout + r.stderr
    assert "--g 0.5" in out and "--g 2" in out and "--g 0.1" not in out
    for override, words in (("integrator=rk4", ("config integrator", "rk4")),        # the schema's enum
                            ("seedz=3", ("config seedz: not a known key", "did you mean 'seeds'?")),
                            ("K_max=3", ("config K_max", "did you mean 'Kmax'?")),
                            ("seeds=1", ("config seeds: 1 seed", "at least 2")),
                            ("seeds=3.0", ("config seeds", "not an integer: 3.0")),
                            ("sample_every=100000000", ("config sample_every",)),
                            ("results=/proc/fvk", ("config results",))):
        r = smk(workdir, "-n", "--cores", "1", "--configfile", "config/tiny.yaml", "--config", override)
        assert r.returncode != 0
        assert all(w in r.stdout + r.stderr for w in words), r.stderr[-1500:]
        assert len((r.stdout + r.stderr).strip().splitlines()) <= 6, r.stdout + r.stderr      # not the schema


def test_the_workflow_runs_the_installed_fvk_of_its_own_checkout(workdir, tmp_path):
    """Issue 37 item 4: the rules call the installed package (no PYTHONPATH in a job's command), and a workflow whose
    checkout is not the fvk installed here (a copy of the workflow beside another version) is refused in one line
    naming both and the pip command, before any job."""
    r = smk(workdir, "-n", "-p", "--cores", "2", "--configfile", "config/tiny.yaml")
    assert r.returncode == 0, r.stderr[-1500:]
    out = r.stdout + r.stderr
    assert "PYTHONPATH" not in out and "mpiexec -n 2 python -m fvk.cli simulate" in out
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(os.path.join(REPO, "Snakefile"), other)
    for d in ("workflow", "config"):
        shutil.copytree(os.path.join(REPO, d), other / d)
    r = subprocess.run([SNAKEMAKE, "-s", str(other / "Snakefile"), "--directory", str(workdir), "-n"],
                       capture_output=True, text=True, timeout=300, env=env())
    out = (r.stdout + r.stderr).strip()
    assert r.returncode != 0 and f"not this workflow's {other}" in out and f"pip install -e {other}" in out, out
    assert len(out.splitlines()) <= 6, out


def tree(root):
    """Every file under root (but Snakemake's own .snakemake/) with its bytes, and every folder."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs if d != ".snakemake"]
        out[os.path.relpath(dirpath, root)] = None
        for f in files:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, root)] = open(p, "rb").read()
    return out


def test_corrupt_or_deleted_run_file_is_remade(workdir):
    """A truncated run file: the sweep refuses to start, in one line naming it, and changes nothing (issue 37 item
    1: parse time repairs nothing); `fvk status --repair` moves it aside, and the sweep re-makes it bit for bit.  A
    deleted run file with the merged file present: re-made, and the merge after it (the runs are targets)."""
    args = ["--cores", "2", "--configfile", "config/tiny.yaml", "--config", "seeds=2", "g_values=[0.1]"]
    r = smk(workdir, *args)
    assert r.returncode == 0, r.stderr[-2000:]
    res = workdir / "results" / "tiny"
    run = res / "runs" / "g0.1" / "seed0.nc"
    good = xr.open_dataset(run).S.values
    data = run.read_bytes()
    run.write_bytes(data[: len(data) // 2])                      # truncated by something outside fvk
    (res / "runs" / "g0.1" / "seed1.nc").unlink()                # and one deleted
    before = tree(workdir)
    for extra in (["-n"], []):
        r = smk(workdir, *extra, *args)
        out = r.stdout + r.stderr
        assert r.returncode != 0 and "seed0.nc is not a readable run file" in out and "--repair" in out, out[-2000:]
        assert "Traceback" not in out and tree(workdir) == before
    s = subprocess.run([sys.executable, "-m", "fvk.cli", "status", "--configfile", "config/tiny.yaml", "--results",
                        str(res), "--repair"], cwd=workdir, capture_output=True, text=True, env=env())
    assert s.returncode == 0 and f"moved to {run}.corrupt" in s.stdout, s.stdout + s.stderr
    assert (res / "runs" / "g0.1" / "seed0.nc.corrupt").read_bytes() == data[: len(data) // 2]
    merged = (res / "merged" / "S.nc").stat().st_mtime_ns
    r = smk(workdir, *args)
    assert r.returncode == 0, r.stderr[-2000:]
    assert np.array_equal(xr.open_dataset(run).S.values, good, equal_nan=True)   # same seed, same bits
    assert (res / "runs" / "g0.1" / "seed1.nc").exists() and (res / "merged" / "S.nc").stat().st_mtime_ns > merged
    # the same folder asked for another dt: its runs are stale, refused before any job (issue 38 item 4), also
    # with Snakemake's own records gone (a fresh checkout of kept runs, a copied folder)
    shutil.rmtree(workdir / ".snakemake")
    before = run.read_bytes()
    r = smk(workdir, "-n", *args, "dt=4e-4")
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "made with other options than this sweep's" in out, out[-2000:]
    assert "dt = 0.0005 (the sweep: 0.0004)" in out and "(and 1 more run)" in out
    assert run.read_bytes() == before


def test_init_scale_by_g_reaches_each_gs_jobs(workdir):
    """init_scale_by_g gives each g's simulate jobs their own --init-scale (YAML mapping, or 'G:SCALE,...' on the
    command line; g the sweep lacks are not used); a g without a scale, a scale <= 0 or not a number are refused,
    before any job (nothing written)."""
    base = ["-n", "-p", "--cores", "1", "--config", "Kmax=3", "seeds=2", "g_values=[0, 0.1]", "init=sce"]
    for bad, words in (("0:1.44", "no scale for g = 0.1"), ("0:1.44,0.1:0", "finite number > 0"),
                       ("0:1.44,0.1:x", "not a number")):
        r = smk(workdir, *base, f"init_scale_by_g={bad}")
        assert r.returncode != 0 and words in r.stdout + r.stderr, r.stdout + r.stderr
        assert "Traceback" not in r.stdout + r.stderr
        assert not (workdir / "results").exists()
    r = smk(workdir, *base[:-1], "init=flat", "init_scale_by_g=0:1.44,0.1:1.38")
    assert r.returncode != 0 and "init_scale" in r.stdout + r.stderr and "only applies" in r.stdout + r.stderr
    r = smk(workdir, *base, "init_scale_by_g=0:1.44,0.1:1.38,1:1.13")        # g the sweep lacks: not used
    assert r.returncode == 0, r.stderr
    cmds = [ln for ln in r.stdout.splitlines() if " simulate " in ln]
    assert any("--init-scale 1.44 --g 0 " in c for c in cmds) and any("--init-scale 1.38 --g 0.1 " in c for c in cmds)
    assert len(cmds) == 4


def test_a_results_folder_with_a_space_a_quote_and_a_semicolon(workdir):
    """Every path reaches the jobs' shell commands quoted (issue 38 item 1): the tiny sweep, one g, into a results
    folder named "thesis runs;'$HOME" beside a decoy file "thesis" that an unquoted '> {log}' would truncate and a
    ';' would end the command at: the sweep completes there and the decoy is untouched."""
    (workdir / "x").mkdir()
    decoy = workdir / "x" / "thesis"
    decoy.write_text("my thesis\n")
    odd = "x/thesis runs;'$HOME"
    r = smk(workdir, "--cores", "2", "--configfile", "config/tiny.yaml", "--config", f"results={odd}",
            "g_values=[0.1]")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert decoy.read_text() == "my thesis\n"
    assert (workdir / odd / "merged" / "S.nc").exists() and (workdir / odd / "fits" / "gamma.nc").exists()
    assert not (workdir / "x" / "thesis runs").exists() and not (workdir / "$HOME").exists()
    (workdir / "nl.yaml").write_text('results: "a\\nb"\n')        # what no shell command can pass: refused
    r = smk(workdir, "-n", "--cores", "1", "--configfile", "config/tiny.yaml", str(workdir / "nl.yaml"))
    assert r.returncode != 0 and "newline or NUL" in r.stdout + r.stderr, r.stdout + r.stderr


def test_cores_bound_the_mpi_ranks(workdir):
    """--cores 1 scales a 2-rank simulate job (config/tiny.yaml: ranks 2) to one process, as Snakemake says it scales
    threads; --cores 2 runs it under mpiexec -n 2 (issue 37 item 2: every job started 2 ranks whatever --cores)."""
    for cores, want, unwanted in (("1", "python -m fvk.cli simulate", "-n 2"), ("2", "mpiexec -n 2 python -m fvk.cli "
                                                                                   "simulate", None)):
        r = smk(workdir, "-n", "-p", "--cores", cores, "--configfile", "config/tiny.yaml")
        assert r.returncode == 0, r.stderr[-2000:]
        cmds = [ln for ln in r.stdout.splitlines() if "fvk.cli simulate" in ln]
        assert cmds and all(want in c for c in cmds), cmds[:1]
        assert unwanted is None or not any(unwanted in c for c in cmds)


def test_the_rules_conda_env_lists_every_runtime_dependency():
    """workflow/envs/fvk.yaml holds pyproject's runtime dependencies with the same lower bounds (conda names;
    issue 37 item 4: it pinned nothing and lacked jsonschema, which fvk imports)."""
    import re
    import tomllib

    import yaml

    deps = tomllib.load(open(os.path.join(REPO, "pyproject.toml"), "rb"))["project"]["dependencies"]
    conda = {"netCDF4": "netcdf4", "matplotlib": "matplotlib-base"}
    env = yaml.safe_load(open(os.path.join(REPO, "workflow", "envs", "fvk.yaml")))["dependencies"]
    have = dict(re.match(r"([A-Za-z0-9_.-]+)\s*(.*)", d).groups() for d in env)
    for d in deps:
        name, bound = re.match(r"([A-Za-z0-9_.-]+)\s*(.*)", d).groups()
        name = conda.get(name, name)
        assert name in have, f"{name} missing from workflow/envs/fvk.yaml"
        assert have[name].replace(" ", "") == bound.replace(" ", ""), (name, have[name], bound)
