"""The sweep on a real SLURM cluster: workflow/profiles/slurm end to end, scancel and resume.

Starts a single-node SLURM (munged, mariadb, slurmdbd, slurmctld, slurmd) with
tests/cluster/setup_cluster.sh, which needs root and apt-get; opt in with FVK_CLUSTER_TEST=1
(.ci/run sets it when the machine allows).  Every wait is bounded; the cluster is torn down by PID
file whatever happens.
"""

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
CLUSTER = os.path.join(REPO, "tests", "cluster")
STATE = os.environ.get("FVK_SLURM_DIR", "/tmp/fvk-slurm")
SNAKEMAKE = shutil.which("snakemake", path=os.path.dirname(sys.executable))

pytestmark = [
    pytest.mark.slow,
    pytest.mark.cluster,
    pytest.mark.xdist_group("slurm"),     # one cluster at STATE: its tests on one pytest-xdist worker
    pytest.mark.skipif(os.environ.get("FVK_CLUSTER_TEST") != "1", reason="set FVK_CLUSTER_TEST=1 to run"),
    pytest.mark.skipif(os.geteuid() != 0 or shutil.which("apt-get") is None, reason="needs root and apt-get"),
    pytest.mark.skipif(SNAKEMAKE is None, reason="snakemake not installed"),
]

#: the tiny sweep (2 g x 2 seeds, 2-rank MPI jobs), long enough (~6 s a job) to cancel one mid-run
SWEEP = ["--configfile", "config/tiny.yaml", "--config", "t_total=24.0", "checkpoint_every=0.5"]
SLURM = ["--profile", os.path.join(REPO, "workflow", "profiles", "slurm"),
         "--default-resources", "slurm_partition=debug", "slurm_account=testacct",
         "--slurm-init-seconds-before-status-checks", "5"]
PIDFILES = ["run/slurmd.pid", "run/slurmctld.pid", "run/slurmdbd.pid", "mysql/mysqld.pid", "munge/munged.pid"]


def env():
    e = dict(os.environ, FVK_SLURM_DIR=STATE)
    e["PATH"] = os.path.dirname(sys.executable) + os.pathsep + e.get("PATH", "")
    return e


def sh(*cmd, timeout=30):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env())


@pytest.fixture(scope="module")
def cluster():
    pids = []
    try:
        r = sh(os.path.join(CLUSTER, "setup_cluster.sh"), "dbd", timeout=900)
        assert r.returncode == 0, r.stdout + r.stderr
        pids = [int(open(os.path.join(STATE, p)).read()) for p in PIDFILES]
        yield pids
    finally:
        down = sh(os.path.join(CLUSTER, "teardown.sh"), timeout=120)
        print(down.stdout, down.stderr)
    for pid in pids:                                       # every daemon is gone
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    left = subprocess.run(["pgrep", "-f", "--", "--executor slurm-jobstep"], capture_output=True, text=True)
    assert not left.stdout.strip(), f"job steps outlived the cluster: {left.stdout}"   # and no job step either


def smk(workdir, *args):
    """snakemake in its own session, its output in a file (a pipe could fill and stall it)."""
    log = open(workdir / f"snakemake-{time.time_ns()}.out", "w+")
    p = subprocess.Popen([SNAKEMAKE, "-s", os.path.join(REPO, "Snakefile"), "--directory", str(workdir), *args],
                         stdout=log, stderr=subprocess.STDOUT, text=True, env=env(), start_new_session=True)
    p.log = log
    return p


def output(p):
    p.log.seek(0)
    return p.log.read()


def finish(p, timeout):
    """Wait for snakemake; kill its whole session after `timeout` s (never hangs).  (rc, output)."""
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
        pytest.fail(f"snakemake did not finish in {timeout} s:\n{output(p)[-3000:]}")
    return p.returncode, output(p)


def squeue():
    """{job id: (comment, state)} of the queue."""
    r = sh("squeue", "-h", "-o", "%i|%k|%T")
    assert r.returncode == 0, r.stderr
    return {int(i): (k, s) for i, k, s in (ln.split("|") for ln in r.stdout.split())}


def workdir(base, name):
    d = base / name
    d.mkdir()
    shutil.copytree(os.path.join(REPO, "config"), d / "config")
    return d


#: run facts that differ between any two runs, not results
NOT_RESULTS = {"wall_time_s"}


def same_data(a, b):
    """Every data variable and coordinate of two datasets equal bit for bit (run facts aside)."""
    assert set(a.data_vars) == set(b.data_vars) and set(a.coords) == set(b.coords)
    for v in sorted(set(a.data_vars) - NOT_RESULTS) + list(a.coords):
        assert a[v].dims == b[v].dims, v
        assert np.array_equal(a[v].values, b[v].values, equal_nan=a[v].dtype.kind == "f"), v


def test_slurm_sweep_equals_local_and_resumes_after_scancel(cluster, tmp_path):
    local, remote = workdir(tmp_path, "local"), workdir(tmp_path, "slurm")
    t0 = time.time()
    rc, out = finish(smk(local, "--cores", "2", *SWEEP), timeout=300)
    assert rc == 0, out[-3000:]
    t_local = time.time() - t0

    # the slurm sweep; cancel the first simulate job once it has written a checkpoint.  --retries 0 so
    # that this run gives up (as one whose retries are exhausted would); the profile's own retries
    # would resubmit the job by themselves, resuming the same way.
    cmd = [*SLURM, *SWEEP, "--retries", "0"]
    t0 = time.time()
    p = smk(remote, *cmd)
    try:
        victim, name, run_file = cancel_a_simulation(p, remote, t0)
    except BaseException:
        os.killpg(p.pid, signal.SIGKILL)
        raise
    rc, out = finish(p, timeout=300)
    assert rc != 0, "the sweep finished although one of its jobs was cancelled"
    state = sh("sacct", "-X", "-n", "-P", "-j", str(victim), "-o", "State").stdout.split()
    assert state and state[0].startswith("CANCELLED"), state
    assert (remote / "results" / "tiny" / "checkpoints" / f"{name}.h5").exists()   # the work so far survived
    assert not (remote / "results" / "tiny" / run_file).exists()

    # re-running the same command resumes the cancelled job from its checkpoint and finishes the sweep
    rc, out = finish(smk(remote, *cmd), timeout=400)
    assert rc == 0, out[-3000:]
    log = (remote / "results" / "tiny" / "logs" / "simulate" / f"{name}.log").read_text()
    assert "resumed from" in log, log[-2000:]
    assert not list((remote / "results" / "tiny" / "checkpoints").glob("*.h5"))
    t_slurm = time.time() - t0

    # 2 ranks under srun, bit for bit the local result
    run = xr.open_dataset(remote / "results" / "tiny" / "runs" / "g0.1" / "seed1.nc")
    assert int(run.attrs["ranks"]) == 2
    for f in ("merged/S.nc", "fits/gamma.nc"):
        res = "results/tiny/" + f
        with xr.open_dataset(local / res) as a, xr.open_dataset(remote / res) as b:
            same_data(a, b)
    print(f"local sweep {t_local:.0f} s, slurm sweep incl. cancel and resume {t_slurm:.0f} s")


def cancel_a_simulation(p, remote, t0):
    """scancel the first running simulate job that has written a checkpoint; its job id, run name, file."""
    ckpt_dir = remote / "results" / "tiny" / "checkpoints"
    victim = None
    while victim is None:
        assert p.poll() is None, output(p)[-3000:]
        assert time.time() - t0 < 240, "no simulate job running with a checkpoint after 240 s"
        running = {i: c for i, (c, s) in squeue().items() if s == "RUNNING" and c.startswith("rule_simulate")}
        ckpts = list(ckpt_dir.glob("*.h5")) if ckpt_dir.exists() else []
        for i, comment in running.items():
            g, seed = comment.rsplit("_", 2)[-2:]             # the plugin's rule_simulate_wildcards_0.1_1
            if any(c.name == f"g{g}_seed{seed}.h5" for c in ckpts):
                victim, name, run_file = i, f"g{g}_seed{seed}", f"runs/g{g}/seed{seed}.nc"
                break
        time.sleep(0.5)
    time.sleep(1.0)
    assert sh("scancel", str(victim)).returncode == 0
    return victim, name, run_file


def test_serial_job_on_slurm(cluster, tmp_path):
    """ranks: 1 (the default config) runs on SLURM too: one task, no MPI launcher."""
    d = workdir(tmp_path, "serial")
    target = "results/tiny/runs/g0/seed0.nc"
    rc, out = finish(smk(d, target, *SLURM, "--configfile", "config/tiny.yaml", "--config", "ranks=1"),
                     timeout=240)
    assert rc == 0, out[-3000:]
    assert "srun" not in next(ln for ln in out.splitlines() if "fvk.cli simulate" in ln)
    with xr.open_dataset(d / target) as run:
        assert int(run.attrs["ranks"]) == 1
