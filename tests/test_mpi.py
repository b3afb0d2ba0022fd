"""MPI ensembles and resumable runs: rank invariance, SIGKILL/SIGTERM and resume, refusals."""

import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from procs import wait_for_line

BIN = os.path.dirname(sys.executable)
MPIEXEC = shutil.which("mpiexec", path=BIN) or shutil.which("mpiexec")
FVK = [sys.executable, "-m", "fvk.cli", "simulate"]
RUN = ["--K", "4", "--g", "0.1", "--dt", "5e-4", "--t-total", "1", "--t-burn", "0.1", "--realisations", "3",
       "--seed", "2", "--quiet"]
LONG = ["--K", "6", "--g", "0.1", "--dt", "2e-4", "--t-total", "4", "--t-burn", "0.2", "--realisations", "2",
        "--seed", "9", "--quiet"]

#: the same runs with the SCE control variate and a stationary start (shadow state in checkpoints)
CV = ["--control-variate", "sce", "--init", "sce"]
#: and with the internal controls alone (the correlator's auto-correlations of a subset of its columns)
INTERNAL = CV + ["--controls", "internal"]
with_cv = pytest.mark.parametrize("extra", [[], CV, INTERNAL], ids=["plain", "cv", "internal"])

needs_mpi = pytest.mark.skipif(MPIEXEC is None, reason="mpiexec not found (pip install mpich)")
slow = pytest.mark.slow                # subprocess runs, kills and resumes: minutes in all
#: a toy run for the fast tier (seconds): the headline guarantees, rank invariance and SIGKILL-resume,
#: at every commit; the slow tier repeats them at larger size and with every variant
TOY = ["--K", "3", "--g", "0.1", "--dt", "1e-3", "--t-total", "0.3", "--t-burn", "0.05", "--realisations", "2",
       "--seed", "4", "--quiet"] + CV
TOY_LONG = ["--K", "4", "--g", "0.1", "--dt", "5e-4", "--t-total", "3", "--t-burn", "0.1", "--realisations", "2",
            "--seed", "4", "--quiet"] + CV


def mpirun(n, args, **kw):
    return subprocess.run([MPIEXEC, "-n", str(n)] + FVK + args, capture_output=True, text=True, timeout=300, **kw)


def same(a, b):
    """Every data variable equal to the bit (S, S_shell, and with a control variate S_plain, S_shadow...)."""
    A, B = xr.open_dataset(a), xr.open_dataset(b)
    return set(A.data_vars) == set(B.data_vars) and \
        all(np.array_equal(A[v].values, B[v].values, equal_nan=True) for v in A.data_vars)


@slow
@pytest.mark.mpi
@needs_mpi
@with_cv
def test_rank_invariance_bit_for_bit(tmp_path, extra):
    outs = []
    for n in (1, 2, 3):
        out = tmp_path / f"p{n}.nc"
        r = mpirun(n, RUN + extra + ["--out", str(out)])
        assert r.returncode == 0, r.stderr
        assert xr.open_dataset(out).attrs["ranks"] == n
        outs.append(out)
    serial = tmp_path / "serial.nc"
    assert subprocess.run(FVK + RUN + extra + ["--out", str(serial)], timeout=300).returncode == 0
    if extra:
        assert ("S_shadow" in xr.open_dataset(serial)) == (extra == CV)
        assert "S_poisson_control" in xr.open_dataset(serial) and "S_cross" in xr.open_dataset(serial)
    for o in outs:
        assert same(serial, o)


@slow
@pytest.mark.mpi
@needs_mpi
def test_more_ranks_than_realisations(tmp_path):
    r = mpirun(4, RUN + ["--out", str(tmp_path / "x.nc")])
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(lines) == 1 and "fewer than the 4 MPI ranks" in lines[0]


def _wait_for(path, proc, timeout=60, rewritten=False):
    """Poll until ``path`` exists (with ``rewritten``: until it has been written a second time, so the
    signal that follows lands after a checkpoint and while the run goes on — no fixed sleep)."""
    t0 = time.time()
    first = None
    while True:
        assert proc.poll() is None, "run ended before writing a checkpoint"
        assert time.time() - t0 < timeout, "no checkpoint appeared"
        try:
            mtime = os.stat(path).st_mtime_ns
        except FileNotFoundError:
            mtime = None
        if mtime is not None:
            if not rewritten or (first is not None and mtime != first):
                return
            first = first if first is not None else mtime
        time.sleep(0.02)


def _wait_for_progress(proc):
    """Read the run's stderr until its first progress line (the step loop is running); returns what was read."""
    return wait_for_line(proc, "steps/s")


@slow
@with_cv
def test_sigkill_then_resume_is_identical(tmp_path, extra):
    args = LONG + extra
    ref = tmp_path / "ref.nc"
    assert subprocess.run(FVK + args + ["--out", str(ref), "--no-checkpoint"], timeout=300).returncode == 0
    out = tmp_path / "run.nc"
    ck = str(out) + ".ckpt.h5"
    p = subprocess.Popen(FVK + args + ["--out", str(out), "--checkpoint-every", "0.3"])
    _wait_for(ck, p, rewritten=True)                  # after a checkpoint, with the run going on
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    assert not out.exists()
    r = subprocess.run(FVK + args + ["--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "resumed from" in r.stderr
    assert same(ref, out)
    assert not os.path.exists(ck), "checkpoint must be removed once the output is complete"


@slow
def test_sigterm_writes_checkpoint_and_exits_3(tmp_path):
    out = tmp_path / "run.nc"
    ck = str(out) + ".ckpt.h5"
    args = [a for a in LONG if a != "--quiet"] + ["--progress-every", "0.05"]
    p = subprocess.Popen(FVK + args + ["--out", str(out), "--checkpoint-every", "1000"],
                         stderr=subprocess.PIPE, text=True)
    head = _wait_for_progress(p)                      # inside the step loop
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    err = head + err
    assert p.returncode == 3, err
    assert os.path.exists(ck) and not out.exists()
    assert "checkpoint written" in err


@slow
@pytest.mark.mpi
@needs_mpi
@with_cv
def test_resume_on_another_rank_count(tmp_path, extra):
    args = LONG + extra
    ref = tmp_path / "ref.nc"
    assert subprocess.run(FVK + args + ["--out", str(ref), "--no-checkpoint"], timeout=300).returncode == 0
    out = tmp_path / "run.nc"
    ck = str(out) + ".ckpt.h5"
    p = subprocess.Popen([MPIEXEC, "-n", "2"] + FVK + args + ["--out", str(out), "--checkpoint-every", "0.3"])
    _wait_for(ck, p, rewritten=True)
    p.send_signal(signal.SIGTERM)                     # mpiexec forwards it to the ranks
    p.wait(timeout=60)
    assert os.path.exists(ck) and not out.exists()
    r = subprocess.run(FVK + args + ["--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert same(ref, out)


def _make_checkpoint(tmp_path):
    out = tmp_path / "run.nc"
    ck = str(out) + ".ckpt.h5"
    p = subprocess.Popen(FVK + LONG + ["--out", str(out), "--checkpoint-every", "0.2"])
    _wait_for(ck, p)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    return out, ck


@slow
def test_mismatched_checkpoint_refused(tmp_path):
    out, ck = _make_checkpoint(tmp_path)
    args = [a if a != "0.1" else "0.2" for a in LONG]            # --g 0.2
    r = subprocess.run(FVK + args + ["--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "g: checkpoint 0.1, now 0.2" in r.stderr and "--restart" in r.stderr
    assert os.path.exists(ck) and not out.exists()              # nothing overwritten
    r = subprocess.run(FVK + args + ["--out", str(out), "--restart"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and out.exists()


@slow
def test_corrupt_checkpoint_refused(tmp_path):
    out, ck = _make_checkpoint(tmp_path)
    with open(ck, "r+b") as f:                                   # flip bytes in the middle
        f.seek(os.path.getsize(ck) // 2)
        f.write(b"\x00garbage\xff" * 8)
    r = subprocess.run(FVK + LONG + ["--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "corrupt" in r.stderr and "--restart" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    with open(ck, "wb") as f:
        f.write(b"not hdf5")
    r = subprocess.run(FVK + LONG + ["--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "corrupt" in r.stderr


@slow
@pytest.mark.mpi
@needs_mpi
def test_divergence_under_mpi_stops_every_rank(tmp_path):
    """A rank that diverges inside a block must not leave the others waiting in a collective."""
    out = tmp_path / "x.nc"
    r = mpirun(2, ["--K", "6", "--g", "0.1", "--dt", "5e-3", "--t-total", "5", "--t-burn", "0.5",
                   "--realisations", "2", "--no-checkpoint", "--out", str(out)], )
    assert r.returncode == 4
    errs = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(errs) == 1 and "diverged at step" in errs[0]
    assert not out.exists()


MEASURE = ["--fft-planning", "measure"]


@slow
@pytest.mark.mpi
@needs_mpi
def test_measure_planning_rank_invariant_with_shared_wisdom(tmp_path):
    """FFTW_MEASURE plans from one wisdom file: 1, 2 ranks and serial bit-identical; the output
    names the wisdom by its hash."""
    w = str(tmp_path / "wisdom.npz")
    outs = []
    for n in (1, 2):
        out = tmp_path / f"p{n}.nc"
        r = mpirun(n, RUN + MEASURE + ["--fft-wisdom", w, "--out", str(out)])
        assert r.returncode == 0, r.stderr
        outs.append(out)
    assert os.path.exists(w)
    serial = tmp_path / "serial.nc"
    assert subprocess.run(FVK + RUN + MEASURE + ["--fft-wisdom", w, "--out", str(serial)],
                          timeout=300).returncode == 0
    for o in outs:
        assert same(serial, o)
    a = xr.open_dataset(serial).attrs
    assert a["fft_planning"] == "measure" and len(a["fftw_wisdom_sha256"]) == 64


@slow
def test_measure_planning_resume_uses_checkpoint_wisdom(tmp_path):
    """SIGKILL, then resume with a *different* wisdom file present: the checkpoint's wisdom wins and
    the result equals the uninterrupted run planned from that same wisdom."""
    w = str(tmp_path / "w.npz")
    args = LONG + MEASURE + ["--fft-wisdom", w]
    out = tmp_path / "run.nc"
    ck = str(out) + ".ckpt.h5"
    p = subprocess.Popen(FVK + args + ["--out", str(out), "--checkpoint-every", "0.3"])
    _wait_for(ck, p, rewritten=True)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    os.replace(w, str(tmp_path / "first.npz"))
    other = str(tmp_path / "other.npz")
    r = subprocess.run(FVK + LONG + MEASURE + ["--fft-wisdom", other, "--out", str(tmp_path / "x.nc"),
                                              "--t-total", "0.01", "--t-burn", "0", "--no-checkpoint"], timeout=300)
    assert r.returncode == 0 and os.path.exists(other)            # a separately measured wisdom file
    r = subprocess.run(FVK + LONG + MEASURE + ["--fft-wisdom", other, "--out", str(out)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    ref = tmp_path / "ref.nc"
    assert subprocess.run(FVK + LONG + MEASURE + ["--fft-wisdom", str(tmp_path / "first.npz"), "--out", str(ref),
                                                  "--no-checkpoint"], timeout=300).returncode == 0
    assert same(ref, out)
    assert xr.open_dataset(ref).attrs["fftw_wisdom_sha256"] == xr.open_dataset(out).attrs["fftw_wisdom_sha256"]


@pytest.mark.mpi
@needs_mpi
def test_rank_invariance_toy(tmp_path):
    """Fast tier: a toy run with the control variates on 2 MPI ranks equals the serial run bit for bit
    (every data variable: S, the plain, shadow, cross and Poisson fields)."""
    serial, par = tmp_path / "serial.nc", tmp_path / "p2.nc"
    assert subprocess.run(FVK + TOY + ["--out", str(serial)], timeout=120).returncode == 0
    r = mpirun(2, TOY + ["--out", str(par)])
    assert r.returncode == 0, r.stderr
    assert xr.open_dataset(par).attrs["ranks"] == 2 and "S_poisson_control" in xr.open_dataset(par)
    assert same(serial, par)


def _toy_killed_after_a_checkpoint(tmp_path):
    """(uninterrupted output, output path, checkpoint path) of TOY_LONG SIGKILLed after its second checkpoint write
    (waited for, no sleep)."""
    ref, out = tmp_path / "ref.nc", tmp_path / "run.nc"
    assert subprocess.run(FVK + TOY_LONG + ["--out", str(ref), "--no-checkpoint"], timeout=120).returncode == 0
    ck = str(out) + ".ckpt.h5"
    p = subprocess.Popen(FVK + TOY_LONG + ["--out", str(out), "--checkpoint-every", "0.1"])
    _wait_for(ck, p, rewritten=True)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    assert not out.exists()
    return ref, out, ck


def test_sigkill_resume_toy(tmp_path):
    """Fast tier: SIGKILL after a checkpoint, resume, and the result equals the uninterrupted run bit for bit
    (shadow and estimator state included); its wall_time_s counts the stepping before the kill too."""
    ref, out, ck = _toy_killed_after_a_checkpoint(tmp_path)
    before = _checkpoint_wall(ck)
    assert before > 0
    r = subprocess.run(FVK + TOY_LONG + ["--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "resumed from" in r.stderr, r.stderr
    assert same(ref, out)
    assert xr.open_dataset(out).attrs["wall_time_s"] > before


@pytest.mark.mpi
@needs_mpi
def test_a_serial_checkpoint_resumed_on_two_ranks_keeps_its_wall_time(tmp_path):
    """Rank 0 reads the checkpoint and scatters it: the stepping time it records still reaches every rank's total
    (no 'does not record' warning), and the result is the uninterrupted run's."""
    ref, out, ck = _toy_killed_after_a_checkpoint(tmp_path)
    before = _checkpoint_wall(ck)
    r = mpirun(2, TOY_LONG + ["--out", str(out)])
    assert r.returncode == 0 and "resumed from" in r.stderr, r.stderr
    assert "does not record" not in r.stderr
    assert same(ref, out)
    assert xr.open_dataset(out).attrs["wall_time_s"] > before


def _checkpoint_wall(path):
    """The stepping wall time a checkpoint records (None where it records none)."""
    import h5py

    with h5py.File(path, "r") as f:
        return float(f["meta/wall_time_s"][()]) if "meta/wall_time_s" in f else None


def test_resume_from_a_checkpoint_without_its_wall_time_says_so(tmp_path):
    """A checkpoint written before fvk kept the stepping time (re-saved here without it, checksum and all): the
    resumed run warns that its wall_time_s counts from the resume, and still equals the uninterrupted run."""
    import json

    import h5py

    from fvk.run import checkpoint as ckpt
    from fvk.run.config import RunConfig

    ref, out, ck = _toy_killed_after_a_checkpoint(tmp_path)
    with h5py.File(ck, "r") as f:
        cfg = RunConfig.from_options(json.loads(f.attrs["config"]))
    payload = ckpt.load(ck, cfg)
    assert payload.pop("wall_time_s") > 0
    ckpt.save(ck, payload, cfg)
    assert _checkpoint_wall(ck) is None
    r = subprocess.run(FVK + TOY_LONG + ["--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "does not record the stepping time before it" in r.stderr, r.stderr
    assert same(ref, out)

