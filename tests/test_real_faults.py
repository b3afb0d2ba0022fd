"""Faults produced for real (issue 22): a real full filesystem, real non-UTF-8 and binary files, real
FIFOs, real long and non-UTF-8 names, real signals, a real second process.  Each ends in one line and
the documented exit code, with nothing half-written; the monkeypatched variants stay in
test_reliability.py for what cannot be produced here.
"""

import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from fvk.run.config import ConfigError


from fvk.run.configfile import CONFIG_MAX_BYTES, numeric_strings, read_yaml
from inprocess import FVK, fvk
from procs import wait_for_line

TINY = ["--K", "3", "--g", "0.1", "--dt", "1e-3", "--t-total", "0.2", "--t-burn", "0", "--realisations", "1",
        "--seed", "1", "--quiet"]


def one_line(r, code, *words, errors_only=False):
    """Exit ``code`` and one line on stderr (with ``errors_only``: one error line beside progress notes)."""
    err = r.stderr.decode(errors="replace") if isinstance(r.stderr, bytes) else r.stderr
    lines = [ln for ln in err.strip().splitlines() if ln and (not errors_only or "error" in ln)]
    assert r.returncode == code, err
    assert len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


# ---------------------------------------------------------------- config files
def _write(path, data: bytes):
    with open(path, "wb") as fh:
        fh.write(data)
    return str(path)


BAD_CONFIGS = {
    "binary": (lambda p: _write(p, open(sys.executable, "rb").read(4096)), "binary file"),
    "latin1": (lambda p: _write(p, "# café\nK: 4\n".encode("latin-1")), "not UTF-8 text (byte 0xe9"),
    "utf16": (lambda p: _write(p, "K: 4\n".encode("utf-16")), "UTF-16"),
    "duplicate": (lambda p: _write(p, b"K: 4\nK: 5\n"), "'K' is given twice"),
    "two_spellings": (lambda p: _write(p, b"t_total: 1\nt-total: 2\n"), "'t_total' is given twice"),
    "deep": (lambda p: _write(p, b"K: " + b"[" * 5000 + b"]" * 5000 + b"\n"), "nested too deeply"),
    "long_int": (lambda p: _write(p, b"seed: " + b"1" * 5000 + b"\n"), "cannot be read"),
    "huge": (lambda p: _write(p, b"x: '" + b"a" * (CONFIG_MAX_BYTES + 10) + b"'\n"), "a config file is at most"),
    "fifo": (lambda p: (os.mkfifo(p), str(p))[1], "not a regular file"),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_files_one_line(tmp_path, case):
    """Each real bad file: exit 2, one line naming --config and the reason, nothing written.  A FIFO must not
    block (the subprocess would time out)."""
    make, words = BAD_CONFIGS[case]
    path = make(tmp_path / f"{case}.yaml")
    out = tmp_path / "x.nc"
    r = fvk("simulate", *TINY, "--config", path, "--out", str(out), proc=case == "fifo")
    one_line(r, 2, "--config", words)
    assert not out.exists()


def test_netcdf_file_as_config(tmp_path):
    out = tmp_path / "run.nc"
    assert fvk("simulate", *TINY, "--out", str(out)).returncode == 0
    one_line(fvk("simulate", *TINY, "--config", str(out), "--out", str(tmp_path / "y.nc")), 2, "--config",
             "NetCDF/HDF5 file")
    one_line(fvk("status", "--configfile", str(out)), 2, "--configfile", "NetCDF/HDF5 file")
    latin = _write(tmp_path / "l.yaml", "# café\n".encode("latin-1"))
    one_line(fvk("status", "--configfile", latin), 2, "--configfile", "not UTF-8")


def test_studies_config_uses_the_same_reader(tmp_path):
    path = _write(tmp_path / "s.yaml", b"error: 1\nerror: 2\n")
    one_line(fvk("study", "error", "--config", path, "--out", str(tmp_path / "o.nc")), 2, "given twice")


def test_numeric_strings_taken_as_numbers():
    """PyYAML reads 5e-4 as a string; the workflow turns it into the number where the schema wants one."""
    schema = {"properties": {"dt": {"type": "number"}, "seeds": {"type": ["integer", "array"]},
                             "scene": {"type": "string"}}}
    got = numeric_strings({"dt": "5e-4", "seeds": "3", "scene": "1e3", "K": "x"}, schema)
    assert got == {"dt": 5e-4, "seeds": 3, "scene": "1e3", "K": "x"}
    assert numeric_strings({"dt": "fast"}, schema) == {"dt": "fast"}     # left for the schema to refuse


def test_numeric_strings_in_lists_and_branches():
    """Snakemake's ``--config seeds=[70,71]`` gives ['70', '71']: the workflow's schema (seeds is oneOf an integer
    or an array of integers) takes the numbers meant, item by item; what reads as no number is left to be refused."""
    schema = read_yaml(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "workflow", "schemas",
                                    "config.schema.yaml"), "schema")
    got = numeric_strings({"seeds": ["70", "71"], "g": ["0", "0.1"], "seeds2": ["1"]}, schema)
    assert got == {"seeds": [70, 71], "g": [0.0, 0.1], "seeds2": ["1"]}
    assert isinstance(got["seeds"][0], int)
    assert numeric_strings({"seeds": "4"}, schema) == {"seeds": 4}
    assert numeric_strings({"seeds": ["a", "1.5"]}, schema) == {"seeds": ["a", "1.5"]}


def test_read_yaml_accepts_a_plain_config(tmp_path):
    path = _write(tmp_path / "ok.yaml", "\ufeff# UTF-8 with a BOM: ü\nK: 4\ng: [0, 0.1]\n".encode("utf-8"))
    assert read_yaml(path) == {"K": 4, "g": [0, 0.1]}
    with pytest.raises(ConfigError):
        read_yaml(str(tmp_path / "missing.yaml"))


# ---------------------------------------------------------------- numbers and defaults
@pytest.mark.parametrize("args, option", [
    (["--dt", "1e-320"], "--dt"),
    (["--t-total", "1e308"], "--t-total"),
    (["--dt", "1e-300"], "--dt"),
])
def test_extreme_step_counts_one_short_line(tmp_path, args, option):
    line = one_line(fvk("simulate", *TINY, *args, "--out", str(tmp_path / "x.nc")), 2, option, "1e12")
    assert len(line) < 200, line


def test_huge_g_no_numpy_warning(tmp_path):
    r = fvk("simulate", *TINY, "--g", "1e30", "--out", str(tmp_path / "x.nc"), proc=True)
    assert r.returncode == 0, r.stderr
    assert "RuntimeWarning" not in r.stderr
    from fvk.numerics.integrators import phi1, phi2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.isfinite(phi2(np.array([1e40, 1e-3]))).all() and np.isfinite(phi1(np.array([1e40]))).all()


def test_the_built_in_defaults_run(tmp_path):
    """A user's first command, with every run option at its default (an empty --config too), runs: the
    default K and dt sit at 0.57 x eem's predicted stability limit."""
    from fvk import RunConfig
    from fvk.run.engine import SAFE_FRACTION, predicted_dt_max

    d = RunConfig()
    assert d.dt <= SAFE_FRACTION * predicted_dt_max(d)
    empty = _write(tmp_path / "empty.yaml", b"")
    r = fvk("simulate", "--t-total", "0.05", "--t-burn", "0.01", "--config", empty, "--out", str(tmp_path / "d.nc"),
            proc=True)
    assert r.returncode == 0, r.stderr
    assert "warning" not in r.stderr


# ---------------------------------------------------------------- output names
def test_long_names(tmp_path):
    """Every name the filesystem takes is written (the temporary name is shortened); a name it does not take,
    or a default checkpoint name that becomes too long, is refused in one line."""
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    ok = "a" * (limit - 3 - len(".ckpt.h5")) + ".nc"
    r = fvk("simulate", *TINY, "--out", str(tmp_path / ok))
    assert r.returncode == 0, r.stderr
    longest = "b" * (limit - 3) + ".nc"
    assert fvk("simulate", *TINY, "--no-checkpoint", "--out", str(tmp_path / longest)).returncode == 0
    assert (tmp_path / longest).exists()
    one_line(fvk("simulate", *TINY, "--out", str(tmp_path / longest)), 2, "--checkpoint (default", "bytes")
    one_line(fvk("simulate", *TINY, "--out", str(tmp_path / ("c" * (limit + 1)))), 2, "--out", "bytes")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([ok, longest])


def test_non_utf8_name_and_trailing_slash(tmp_path):
    bad = os.fsencode(str(tmp_path)) + b"/bad\xff\xfe.nc"
    r = subprocess.run([os.fsencode(a) for a in FVK + ["simulate", *TINY, "--out"]] + [bad], capture_output=True,
                       timeout=120)
    one_line(r, 2, "--out", "not a UTF-8 name")
    one_line(fvk("simulate", *TINY, "--out", str(tmp_path / "new.nc") + "/"), 2, "--out", "ends with '/'")
    assert list(tmp_path.iterdir()) == []                 # nothing made, no folder 'new.nc'


def test_symlink_output_refused(tmp_path):
    target = tmp_path / "run.nc"
    assert fvk("simulate", *TINY, "--out", str(target)).returncode == 0
    before = target.read_bytes()
    os.symlink("run.nc", tmp_path / "link.nc")
    one_line(fvk("simulate", *TINY, "--out", str(tmp_path / "link.nc")), 2, "--out", "symbolic link")
    assert os.path.islink(tmp_path / "link.nc") and target.read_bytes() == before


def test_status_results_must_be_a_folder(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    one_line(fvk("status", "--results", str(f)), 2, "--results", "not a folder")


# ---------------------------------------------------------------- real signals, a real second process
LONG = ["--K", "6", "--g", "0.1", "--dt", "2e-4", "--t-total", "4", "--t-burn", "0.2", "--realisations", "1",
        "--quiet"]


def _handler_installed(pid, sig=signal.SIGTERM, timeout=30.0):
    """Wait until process ``pid`` catches ``sig`` (its SigCgt mask in /proc), without a fixed sleep."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            with open(f"/proc/{pid}/status") as fh:
                for line in fh:
                    if line.startswith("SigCgt:") and int(line.split()[1], 16) >> (sig - 1) & 1:
                        return True
        except OSError:
            return False
        time.sleep(0.002)
    return False


def _stepping(args):
    """A real ``fvk simulate`` started with progress lines and read until the first one: it is stepping."""
    p = subprocess.Popen(FVK + ["simulate", *[a for a in args if a != "--quiet"], "--progress-every", "0.05"],
                         stderr=subprocess.PIPE, text=True)
    return p, wait_for_line(p, "steps/s")


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_sigterm_during_start_up_exits_3(tmp_path):
    """The first moment the process catches SIGTERM — before numpy, FFTW, the SCE solve — a real SIGTERM stops it at
    once with exit 3 and one line: no step was taken, nothing is written (no checkpoint, no output, no lock)."""
    out = tmp_path / "run.nc"
    p = subprocess.Popen(FVK + ["simulate", *LONG, "--out", str(out)], stderr=subprocess.PIPE)
    assert _handler_installed(p.pid)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 3 and b"Traceback" not in err, err
    assert b"during start-up, before any step: nothing to save" in err
    assert sorted(os.listdir(tmp_path)) == []


#: a lattice where every phase is long beside the 10 s bound on this kind of machine: the SCE solve of
#: start-up takes 10-15 s, one step 0.4 s, forming the run file took 50 s before it was one pass (lattice.py)
BIG = ["--K", "256", "--g", "1", "--dt", "1e-10", "--t-burn", "0", "--realisations", "1", "--max-lag", "4e-10",
       "--progress-every", "0.05"]


def _signalled(tmp_path, phase, t_total):
    """(exit code, stderr, seconds from SIGTERM to exit) of a K = 256 run sent SIGTERM once it printed ``phase``."""
    out = tmp_path / "big.nc"
    p = subprocess.Popen(FVK + ["simulate", *BIG, "--t-total", t_total, "--out", str(out)], stderr=subprocess.PIPE,
                         text=True)
    head = wait_for_line(p, phase, timeout=600)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    return p.returncode, head + err, time.monotonic() - t0, out


@pytest.mark.slow
def test_sigterm_honoured_within_seconds_in_every_phase(tmp_path):
    """Issue 38 item 8: SIGTERM at K = 256 in start-up (the SCE solve), stepping (blocks sized to about half a
    second, not 64 steps) and writing: each exits well within 10 s, with nothing lost — start-up writes nothing,
    stepping keeps a checkpoint the same command resumes from, writing is abandoned with the checkpoint of the last
    step kept (saved before the write), from which the same command only writes the output."""
    code, err, took, out = _signalled(tmp_path, "fvk: start-up:", "1e-7")
    assert code == 3 and "before any step: nothing to save" in err and "Traceback" not in err, err
    assert took < 10 and not out.exists() and not os.path.exists(f"{out}.ckpt.h5"), (took, err)

    code, err, took, out = _signalled(tmp_path, "steps/s", "1e-7")           # 1000 steps: minutes
    assert code == 3 and "checkpoint written" in err and "Traceback" not in err, err
    assert took < 10 and not out.exists() and os.path.exists(f"{out}.ckpt.h5"), (took, err)
    os.unlink(f"{out}.ckpt.h5")

    code, err, took, out = _signalled(tmp_path, "fvk: writing", "4e-10")      # 4 steps, then the run file
    assert code == 3 and "while writing" in err and "Traceback" not in err, err
    assert took < 10 and not out.exists() and os.path.exists(f"{out}.ckpt.h5"), (took, err)
    assert [f for f in os.listdir(tmp_path) if f.endswith(".tmp")] == []       # the abandoned write left nothing
    r = subprocess.run(FVK + ["simulate", *BIG, "--t-total", "4e-10", "--out", str(out)], capture_output=True,
                       text=True, timeout=600)                                  # the same command: only the write
    assert r.returncode == 0 and "at step 4/4" in r.stderr and "steps/s" not in r.stderr, r.stderr
    assert out.exists() and not os.path.exists(f"{out}.ckpt.h5")
    import xarray as xr

    with xr.open_dataset(out) as ds:
        assert int(ds.attrs["steps"]) == 4 and np.isfinite(ds["S"].values).all()


def test_second_run_on_the_same_output_refused(tmp_path):
    """A real second process on the same --out is refused in one line while the first holds it (stepping); the
    first, stopped by SIGTERM, keeps its checkpoint, and its lock file is gone afterwards."""
    out = tmp_path / "run.nc"
    first, _ = _stepping([*LONG, "--out", str(out)])
    lock = tmp_path / ".run.nc.lock"
    assert lock.exists()
    one_line(fvk("simulate", *LONG, "--out", str(out)), 2, "--out", "another fvk process", f"pid {first.pid}")
    first.send_signal(signal.SIGTERM)
    _, err = first.communicate(timeout=120)
    assert first.returncode == 3, err
    assert os.path.exists(f"{out}.ckpt.h5") and not out.exists() and not lock.exists()


def test_two_runs_on_one_checkpoint_refused(tmp_path):
    """Two real processes with other seeds and outputs but one --checkpoint: the second is refused in one line naming
    the first's pid, before it writes anything (before: both ran, the file held one run's state and the other resumed
    from step 0).  The first, stopped by SIGTERM, keeps its checkpoint."""
    ck = tmp_path / "shared.ckpt.h5"
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    first, _ = _stepping([*LONG, "--seed", "1", "--checkpoint", str(ck), "--out", str(a)])
    lock = tmp_path / ".shared.ckpt.h5.lock"
    assert lock.exists()
    one_line(fvk("simulate", *LONG, "--seed", "2", "--checkpoint", str(ck), "--out", str(b)), 2, "--checkpoint",
             "another fvk process", f"pid {first.pid}")
    assert not b.exists()
    first.send_signal(signal.SIGTERM)
    _, err = first.communicate(timeout=120)
    assert first.returncode == 3, err
    assert ck.exists() and not lock.exists()


@pytest.mark.slow
def test_runs_started_together_share_one_new_wisdom(tmp_path):
    """Four real processes started at once on one --fft-wisdom file that does not exist yet (a sweep's first
    jobs) plan from one wisdom: every run file records the same hash, the one the file holds.  Without the
    lock each measured its own (four different hashes, and the sweep's merge refused the runs: seen at K = 14)."""
    import hashlib

    import xarray as xr

    from fvk.run.wisdom import read_wisdom

    w = tmp_path / "wisdom.npz"
    args = ["--K", "12", "--g", "0.1", "--dt", "1e-5", "--t-total", "2e-4", "--t-burn", "0", "--realisations", "1",
            "--fft-planning", "measure", "--fft-wisdom", str(w), "--no-checkpoint", "--quiet"]
    procs = [subprocess.Popen(FVK + ["simulate", *args, "--seed", str(i), "--out", str(tmp_path / f"r{i}.nc")],
                              stderr=subprocess.PIPE) for i in range(4)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    hashes = set()
    for i in range(4):
        with xr.open_dataset(tmp_path / f"r{i}.nc") as ds:
            hashes.add(ds.attrs["fftw_wisdom_sha256"])
    assert hashes == {hashlib.sha256(b"".join(read_wisdom(w))).hexdigest()}
    assert sorted(os.listdir(tmp_path)) == ["r0.nc", "r1.nc", "r2.nc", "r3.nc", "wisdom.npz"]   # no lock file left


# ---------------------------------------------------------------- a real full filesystem
def _tmpfs(path, size):
    os.makedirs(path, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    return r.returncode == 0


needs_root = pytest.mark.skipif(os.geteuid() != 0, reason="mounting a small tmpfs needs root (.ci/run is root)")


@needs_root
def test_real_full_disk_one_line(tmp_path):
    """A 64 KiB tmpfs: netCDF4 reports the full disk only as 'NetCDF: HDF error'; fvk says 'no space left'
    in one line, exit 5, and leaves no temporary file (with and without a checkpoint)."""
    full = tmp_path / "full"
    if not _tmpfs(full, "64k"):
        pytest.skip("mount -t tmpfs failed here")
    try:
        run = ["simulate", "--K", "10", "--g", "0.1", "--dt", "2e-5", "--t-total", "0.004", "--t-burn", "0.0004",
               "--realisations", "1", "--seed", "1", "--quiet", "--out", str(full / "o.nc")]
        one_line(fvk(*run, "--no-checkpoint"), 5, "no space left", "o.nc", "no checkpoint had been written")
        assert os.listdir(full) == []
        one_line(fvk(*run), 5, "no space left")
        assert os.listdir(full) == []
        # fvk theory too: exit 5 like every other command (it said 2), nothing left behind
        one_line(fvk("theory", "--K", "40", "--g", "0.1", "--out", str(full / "theory.nc")), 5, "no space left")
        assert os.listdir(full) == []
    finally:
        subprocess.run(["umount", "--lazy", str(full)])      # an fd HDF5 failed to close may hold it


@pytest.mark.slow
@needs_root
def test_real_full_disk_keeps_the_checkpoint(tmp_path):
    """A checkpoint written elsewhere, copied onto a tmpfs with little room beyond it: the resumed run cannot
    write its output, says so in one line with exit 5, and the checkpoint is unchanged; given room, the same
    command resumes and finishes."""
    import shutil

    work = tmp_path / "work"
    work.mkdir()
    out = work / "o.nc"
    args = ["simulate", *LONG, "--out"]
    p, _ = _stepping(args[1:] + [str(out)])
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=120)
    assert p.returncode == 3
    ck = str(out) + ".ckpt.h5"
    size = os.path.getsize(ck)
    full = tmp_path / "full"
    if not _tmpfs(full, str(size + 48 * 1024)):
        pytest.skip("mount -t tmpfs failed here")
    try:
        shutil.copy(ck, full / "o.nc.ckpt.h5")
        before = (full / "o.nc.ckpt.h5").read_bytes()
        one_line(fvk(*args, str(full / "o.nc")), 5, "no space left", "checkpoint", "is kept", errors_only=True)
        assert (full / "o.nc.ckpt.h5").read_bytes() == before
        assert sorted(os.listdir(full)) == ["o.nc.ckpt.h5"]
        shutil.move(str(full / "o.nc.ckpt.h5"), ck)          # room again: the same command resumes
        r = fvk(*args, str(out))
        assert r.returncode == 0 and "resumed from" in r.stderr, r.stderr
        assert out.exists() and not os.path.exists(ck)
    finally:
        subprocess.run(["umount", "--lazy", str(full)])      # an fd HDF5 failed to close may hold it


def test_reader_gone_no_traceback(tmp_path):
    """A real broken pipe (`fvk status -v | head`, the reader gone before fvk writes): exit 141 as a shell
    pipeline reports it, and no traceback."""
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    r_fd, w_fd = os.pipe()
    os.close(r_fd)                                   # nobody will read: the first write gets EPIPE
    try:
        p = subprocess.run(FVK + ["status", "--configfile", os.path.join(repo, "config", "tiny.yaml"),
                                  "--results", str(tmp_path), "-v"], stdout=w_fd, stderr=subprocess.PIPE,
                           text=True, timeout=60)
    finally:
        os.close(w_fd)
    assert p.returncode == 141, p.stderr
    assert "Traceback" not in p.stderr


@needs_root
def test_real_full_disk_study_keeps_its_rounds(tmp_path):
    """fvk study startbias on a 24 KiB tmpfs: its rounds' progress file fits, its output does not: 'no space left'
    in one line, exit 5, no output and no temporary file, the progress file kept for the same command to go on."""
    full = tmp_path / "full"
    if not _tmpfs(full, "24k"):
        pytest.skip("mount -t tmpfs failed here")
    try:
        r = fvk("study", "startbias", "--config", "config/studies_tiny.yaml", "--quiet", "--rounds", "1",
                "--out", str(full / "sb.nc"))
        one_line(r, 5, "no space left")
        assert os.listdir(full) == ["sb.nc.progress.g0.1.npz"], os.listdir(full)
    finally:
        subprocess.run(["umount", "--lazy", str(full)])      # an fd HDF5 failed to close may hold it
