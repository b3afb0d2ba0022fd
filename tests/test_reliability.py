"""No lost work, no hang, no traceback: one test per class of bad input or fault (issue 14)."""

import errno
import os
import shutil
import stat
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from fvk import RunConfig, cli, io
from fvk.run import checkpoint as ckpt
from fvk.run import driver as runmod
from inprocess import FVK, fvk, fvk_done

BIN = os.path.dirname(sys.executable)
MPIEXEC = shutil.which("mpiexec", path=BIN) or shutil.which("mpiexec")
TINY = ["--K", "3", "--g", "0.1", "--dt", "1e-3", "--t-total", "0.2", "--t-burn", "0", "--realisations", "2",
        "--quiet"]


def sim(*args, **kw):
    return fvk("simulate", *TINY, *args, **kw)


def one_error_line(r, *words):
    lines = [ln for ln in r.stderr.strip().splitlines() if ln]
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


# ---------------------------------------------------------------- paths
@pytest.mark.parametrize("pair", [("--checkpoint", "out"), ("--fft-wisdom", "out")])
def test_aliasing_paths_refused(tmp_path, pair):
    out = tmp_path / "run.nc"
    out.write_bytes(b"finished result")
    r = sim("--out", str(out), pair[0], str(out))
    assert r.returncode == 2
    one_error_line(r, "same file")
    assert out.read_bytes() == b"finished result"


def test_config_file_as_output_refused(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("K: 3\n")
    r = sim("--config", str(cfg), "--out", str(tmp_path / "o.nc"), "--checkpoint", str(cfg))
    assert r.returncode == 2 and cfg.read_text() == "K: 3\n"
    one_error_line(r, "same file")


def test_hard_link_alias_refused(tmp_path):
    a = tmp_path / "a.nc"
    a.write_bytes(b"x")
    os.link(a, tmp_path / "b.h5")
    r = sim("--out", str(a), "--checkpoint", str(tmp_path / "b.h5"))
    assert r.returncode == 2
    one_error_line(r, "same file")


def test_non_regular_and_empty_targets_refused(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for target, word in ((str(fifo), "not a regular file"), ("", "empty path"), (str(tmp_path), "directory")):
        r = sim("--out", target)
        assert r.returncode == 2
        one_error_line(r, "--out", word)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    # the writer itself never renames over a non-regular file, whoever calls it
    with pytest.raises(io.PathError):
        io.write_text(str(fifo), "x")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert [p.name for p in tmp_path.iterdir()] == ["pipe"]         # no temporary file left


def test_checkpoint_path_problems_name_the_checkpoint(tmp_path):
    r = sim("--out", str(tmp_path / "o.nc"), "--checkpoint", str(tmp_path))
    assert r.returncode == 2
    one_error_line(r, "--checkpoint", "directory")


def test_restart_does_not_delete_a_foreign_file(tmp_path):
    precious = tmp_path / "data.nc"
    precious.write_bytes(b"not a checkpoint")
    r = sim("--out", str(tmp_path / "o.nc"), "--checkpoint", str(precious), "--restart")
    assert r.returncode == 2 and precious.read_bytes() == b"not a checkpoint"
    one_error_line(r, "not an fvk checkpoint")


def test_outputs_follow_the_umask(tmp_path):
    r = subprocess.run(["bash", "-c", "umask 022 && exec \"$@\"", "_", *FVK, "simulate", *TINY, "--out",
                        str(tmp_path / "o.nc")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert stat.S_IMODE(os.stat(tmp_path / "o.nc").st_mode) == 0o644


# ---------------------------------------------------------------- values
@pytest.mark.parametrize("args, option", [
    (["--seed", str(2**64)], "--seed"),
    (["--dt", "-1e-4"], "--dt"),
    (["--g", "1e308"], "--g"),
    (["--grid-M", "100000"], "--grid-M"),
    (["--lags-per-level", "100000"], "--lags-per-level"),
    (["--K", "20", "--realisations", "900000"], "--realisations"),
])
def test_bad_values_refused_before_any_work(tmp_path, args, option):
    out = tmp_path / "o.nc"
    r = sim(*args, "--out", str(out))
    assert r.returncode == 2
    one_error_line(r, option)
    assert not out.exists() and not (tmp_path / "o.nc.ckpt.h5").exists()


def test_bad_environment_variable(tmp_path):
    r = sim("--out", str(tmp_path / "o.nc"), env=dict(os.environ, FVK_PROGRESS_EVERY="soon"))
    assert r.returncode == 2
    one_error_line(r, "FVK_PROGRESS_EVERY")


# ---------------------------------------------------------------- signals and full disks
class _CaughtAtOnce(runmod._Signals):
    def __enter__(self):
        super().__enter__()
        self.caught = 15
        return self


def test_sigterm_in_the_last_block_keeps_the_work(tmp_path, monkeypatch):
    """A signal that arrives when every step is done: with a checkpoint, the checkpoint of the last step is kept and
    the run stops at once (the same command then only writes the output); without one, the output is written."""
    monkeypatch.setattr(runmod, "_Signals", _CaughtAtOnce)
    out = str(tmp_path / "o.nc")
    # one step: the signal seen at the first block's end is seen in the last block
    cfg = RunConfig(K=3, g=0.1, dt=1e-3, t_total=1e-3, t_burn=0.0, realisations=1).validate()
    with pytest.raises(runmod.Interrupted, match=r"at the end \(step 1/1\); checkpoint written"):
        runmod.run(cfg, out=out, progress=False)
    assert ckpt.load(out + ".ckpt.h5", cfg)["step"] == 1 and not os.path.exists(out)
    runmod.run(cfg, out=out, progress=False, checkpoint=None)                   # no checkpoint: the output
    assert os.path.exists(out)
    # and a longer run stops at the first block with a checkpoint that exists
    cfg = RunConfig(K=3, g=0.1, dt=1e-3, t_total=0.5, t_burn=0.0, realisations=1).validate()
    out2 = str(tmp_path / "o2.nc")
    with pytest.raises(runmod.Interrupted, match="checkpoint written"):
        runmod.run(cfg, out=out2, progress=False)
    assert os.path.exists(out2 + ".ckpt.h5") and not os.path.exists(out2)


def test_sigterm_while_writing_abandons_the_write_and_keeps_the_last_step(tmp_path, monkeypatch):
    """A real SIGTERM while the output is being written (sent from inside the writer, so at that phase whatever the
    machine's speed): the write is abandoned at once (no output, no temporary file), the checkpoint of the last step
    is kept, and the same call then only writes the output — equal, variable by variable, to an uninterrupted run's."""
    import signal

    cfg = RunConfig(K=4, g=0.1, dt=1e-3, t_total=0.05, t_burn=0.0, realisations=2).validate()
    ref = runmod.run(cfg, out=str(tmp_path / "ref.nc"), progress=False)
    assert not os.path.exists(tmp_path / "ref.nc.ckpt.h5")          # removed once the output is complete
    out = str(tmp_path / "o.nc")
    real = io.write_dataset
    reached = []

    def signalled(ds, path, enc):
        reached.append(path)
        os.kill(os.getpid(), signal.SIGTERM)        # the handler raises at the next bytecode: inside the write
        return real(ds, path, enc)

    with monkeypatch.context() as m:
        m.setattr(io, "write_dataset", signalled)
        with pytest.raises(runmod.Interrupted, match="while writing .*kept in .*no step is repeated"):
            runmod.run(cfg, out=out, progress=False)
    assert reached == [out] and ckpt.load(out + ".ckpt.h5", cfg)["step"] == cfg.n_steps
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.nc.ckpt.h5", "ref.nc"]
    said = []
    ds = runmod.run(cfg, out=out, progress=False, log=said.append)
    assert any(f"at step {cfg.n_steps}/{cfg.n_steps}" in m for m in said), said
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.nc", "ref.nc"]
    for name, v in ref.data_vars.items():
        np.testing.assert_array_equal(ds[name].values, v.values, err_msg=name)


def _interrupted_checkpoint(tmp_path):
    """(out, cfg, checkpoint path) of a K = 3 run stopped by a signal at its first block: a real checkpoint, no output."""
    out = str(tmp_path / "o.nc")
    cfg = RunConfig(K=3, g=0.1, dt=1e-3, t_total=0.5, t_burn=0.0, realisations=1).validate()
    with pytest.MonkeyPatch.context() as m:
        m.setattr(runmod, "_Signals", _CaughtAtOnce)
        with pytest.raises(runmod.Interrupted):
            runmod.run(cfg, out=out, progress=False)
    return out, cfg, out + ".ckpt.h5"


def _enospc(*a, **k):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_full_disk_one_line_and_checkpoint_kept(tmp_path, monkeypatch, capsys):
    out = str(tmp_path / "o.nc")
    base = ["simulate", "--K", "3", "--g", "0.1", "--dt", "1e-3", "--t-total", "0.5", "--t-burn", "0",
            "--realisations", "1", "--quiet", "--out", out]
    # a checkpoint from an interrupted run
    with monkeypatch.context() as m:
        m.setattr(runmod, "_Signals", _CaughtAtOnce)
        assert cli.main(base) == runmod.EXIT_INTERRUPTED
    ck = out + ".ckpt.h5"
    before = open(ck, "rb").read()
    capsys.readouterr()
    # resuming on a full disk: the output cannot be written
    monkeypatch.setattr(xr.Dataset, "to_netcdf", _enospc)
    assert cli.main(base) == runmod.EXIT_NOSPACE
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if "error" in ln]
    assert len(err) == 1 and "no space left" in err[0] and "ENOSPC" in err[0] and out in err[0]
    # the checkpoint kept is the run's last step (saved before the output), a newer one than the signal left
    assert open(ck, "rb").read() != before and not os.path.exists(out)
    cfg = RunConfig(K=3, g=0.1, dt=1e-3, t_total=0.5, t_burn=0.0, realisations=1).validate()
    assert ckpt.load(ck, cfg)["step"] == cfg.n_steps
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.nc.ckpt.h5"]          # no temporary files


def test_full_disk_during_a_checkpoint_keeps_the_previous_one(tmp_path, monkeypatch):
    import h5py

    out, cfg, ck = _interrupted_checkpoint(tmp_path)
    before = open(ck, "rb").read()

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(h5py.File, "create_dataset", full, raising=False)
    monkeypatch.setattr(h5py.Group, "create_dataset", full)
    with pytest.raises(io.NoSpace):
        runmod.run(cfg, out=out, progress=False, checkpoint_every=1e-9)
    assert open(ck, "rb").read() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.nc.ckpt.h5"]


# ---------------------------------------------------------------- MPI: no hang, one message
needs_mpi = pytest.mark.skipif(MPIEXEC is None, reason="mpiexec not found")


@pytest.mark.mpi
@needs_mpi
@pytest.mark.parametrize("args", [["--out", "DIR"], ["--out", "FILE", "--checkpoint", "DIR"], ["--bogus", "1"]])
def test_mpi_early_errors_stop_every_rank_once(tmp_path, args):
    args = [str(tmp_path) if a == "DIR" else str(tmp_path / "o.nc") if a == "FILE" else a for a in args]
    r = subprocess.run([MPIEXEC, "-n", "2", *FVK, "simulate", *TINY, *args], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2
    one_error_line(r)


# ---------------------------------------------------------------- merge, fit, plot
@pytest.fixture(scope="module")
def sweep_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    runs = []
    for seed in (0, 1):
        p = d / f"r{seed}.nc"
        assert sim("--seed", str(seed), "--out", str(p)).returncode == 0
        runs.append(str(p))
    for K in (3, 4):
        assert fvk_done("theory", "--K", str(K), "--g", "0.1", "--out", str(d / f"th{K}.nc")).returncode == 0
    return d, runs


def test_merge_refuses_its_own_input_and_bad_inputs(sweep_files, tmp_path):
    d, runs = sweep_files
    before = open(runs[0], "rb").read()
    r = fvk_done("merge", "--runs", *runs, "--out", runs[0])
    assert r.returncode == 2 and open(runs[0], "rb").read() == before
    one_error_line(r, "same file")
    junk = tmp_path / "junk.nc"
    junk.write_text("not netcdf")
    for bad, word in ((str(tmp_path), "directory"), (str(junk), "not a readable NetCDF"),
                      (str(d / "th3.nc"), "not an fvk run")):
        r = fvk_done("merge", "--runs", runs[0], bad, "--out", str(tmp_path / "m.nc"))
        assert r.returncode == 2
        one_error_line(r, word)
    assert not (tmp_path / "m.nc").exists()


def test_merge_takes_runs_planned_from_other_wisdom(sweep_files, tmp_path):
    """The FFTW wisdom a run planned from is a run fact (round-off of its FFTs), not a setting: runs with
    different wisdom hashes (a sweep resumed from its committed kept runs on a fresh checkout measures new
    wisdom) merge; a run whose setting differs (dt) is still refused, naming it."""
    import shutil

    import netCDF4

    _, runs = sweep_files
    copies = [str(tmp_path / f"c{i}.nc") for i in range(2)]
    for src, dst, h in zip(runs, copies, ("a" * 64, "b" * 64)):
        shutil.copy(src, dst)
        with netCDF4.Dataset(dst, "a") as nc:
            nc.fftw_wisdom_sha256 = h
    m = tmp_path / "m.nc"
    r = fvk_done("merge", "--runs", *copies, "--out", str(m))
    assert r.returncode == 0, r.stderr
    with netCDF4.Dataset(copies[1], "a") as nc:
        nc.dt = float(nc.dt) * 2
    r = fvk_done("merge", "--runs", *copies, "--out", str(tmp_path / "m2.nc"))
    assert r.returncode == 2 and not (tmp_path / "m2.nc").exists()
    one_error_line(r, "dt", "not one sweep")


def test_fit_refuses_theory_of_another_lattice(sweep_files, tmp_path):
    d, runs = sweep_files
    m = tmp_path / "m.nc"
    assert fvk_done("merge", "--runs", *runs, "--out", str(m)).returncode == 0
    r = fvk_done("fit", "--merged", str(m), "--theory", str(d / "th4.nc"), "--out",
                              str(tmp_path / "f.nc"))
    assert r.returncode == 2 and not (tmp_path / "f.nc").exists()
    one_error_line(r, "K = 4", "K = 3")
    r = fvk_done("fit", "--merged", str(m), "--theory", str(d / "th3.nc"), "--out",
                              str(tmp_path / "f.nc"))
    assert r.returncode == 0, r.stderr
    f = xr.open_dataset(tmp_path / "f.nc")
    assert np.isfinite(f.gamma_sce.values).any()
    r = fvk_done("plot", "--merged", str(m), "--fits", str(tmp_path / "f.nc"), "--out",
                              str(tmp_path / "figs"), "--summary", str(m))
    assert r.returncode == 2
    one_error_line(r, "same file")


def test_handmade_checkpoints_refused_in_one_line(tmp_path):
    """Wrong attribute types, a wrong-shaped state: refused as corrupt, never a traceback."""
    import h5py

    from fvk.run import checkpoint as ckpt

    out, cfg, ck = _interrupted_checkpoint(tmp_path)
    good = open(ck, "rb").read()
    with h5py.File(ck, "r+") as f:                    # wrong attribute type
        f.attrs["step"] = "sixty-four"
    with pytest.raises(ckpt.CheckpointError, match="corrupt"):
        ckpt.load(ck, cfg)
    open(ck, "wb").write(good)
    payload = ckpt.load(ck, cfg)
    payload["realisations"][0]["xi"] = np.zeros((2, 2), complex)   # a state of the wrong shape, checksummed
    ckpt.save(ck, payload, cfg)
    r = sim("--out", out, "--t-total", "0.5", "--realisations", "1")
    assert r.returncode == 2
    one_error_line(r, "--checkpoint", "does not fit")


def test_checkpoint_of_the_older_format_refused_in_one_line(tmp_path):
    """A checkpoint of format 1 (before 2026-12-20 the estimators held only the independent modes, so its sums do not
    fit): the run refuses it in one line naming both formats and what to do, and leaves it in place."""
    import h5py

    from fvk.run import checkpoint as ckpt

    out, _, ck = _interrupted_checkpoint(tmp_path)
    with h5py.File(ck, "r+") as f:
        assert int(f.attrs["format"]) == ckpt.FORMAT == 2
        f.attrs["format"] = 1
    r = sim("--out", out, "--t-total", "0.5", "--realisations", "1")
    assert r.returncode == 2
    one_error_line(r, "format 1, expected 2", "--restart")
    assert os.path.exists(ck) and not os.path.exists(out)


def test_orphan_temporary_files_are_cleaned(tmp_path):
    out = tmp_path / "o.nc"
    orphan = tmp_path / ".o.nc.ckpt.h5.abc123.tmp"
    orphan.write_bytes(b"half a checkpoint")
    keep = tmp_path / ".other.nc.x.tmp"
    keep.write_bytes(b"someone else's")
    r = sim("--out", str(out))
    assert r.returncode == 0, r.stderr
    assert not orphan.exists() and keep.exists() and out.exists()


def test_sweep_status(tmp_path):
    """fvk status: a run done, one running (a real second process holds its output's lock, as fvk simulate does),
    one stopped (a checkpoint, nobody writing), one not started; the running job's steps, rate and ETA from its
    progress line, and the sweep's ETA: steps left (360 + 680 + 1000) over its rate, 20 steps/s."""
    import h5py

    res = tmp_path / "res"
    (res / "runs" / "g0.1").mkdir(parents=True)
    (res / "runs" / "g0.1" / "seed0.nc").write_bytes(b"x")
    (res / "checkpoints").mkdir()
    with h5py.File(res / "checkpoints" / "g0.1_seed1.h5", "w") as f:
        f.attrs["step"] = 640
    (res / "logs" / "simulate").mkdir(parents=True)
    (res / "logs" / "simulate" / "g0.1_seed1.log").write_text(
        "fvk: step 640/1000 ( 64.0%)  t = 0.64/1  900 steps/s  ETA 00:00:01\n")
    (res / "logs" / "simulate" / "g0.1_seed2.log").write_text(
        "fvk: step 320/1000 ( 32.0%)  t = 0.32/1  20 steps/s  ETA 00:00:34\n")
    holder = subprocess.Popen([sys.executable, "-c", "import sys; from fvk.io import OutputLock; "
                               f"lock = OutputLock({str(res / 'runs' / 'g0.1' / 'seed2.nc')!r}); print('held', "
                               "flush=True); sys.stdin.read()"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "held"          # the state: the lock is held
        cfg = tmp_path / "c.yaml"
        cfg.write_text(f"g: [0.1]\nseeds: 4\nresults: {res}\n")
        r = fvk_done("status", "--configfile", str(cfg), "-v")
    finally:
        holder.communicate("", timeout=30)
    assert r.returncode == 0, r.stderr
    assert "1/4 runs done, 1 running, 1 stopped, 1 not started" in r.stdout, r.stdout
    assert f"g0.1/seed2: running (pid {holder.pid}), step 320/1000 (32.0%), 20 steps/s, ETA 00:00:34" in r.stdout
    assert "g0.1/seed1: stopped, step 640/1000 (64.0%), 900 steps/s, checkpoint at step 640" in r.stdout
    assert "not started: g0.1/seed3" in r.stdout
    assert "sweep ETA 00:01:42 (the steps left, at the 1 running job's rate)" in r.stdout      # 2040 / 20 s


@pytest.mark.slow
def test_runs_without_own_t0_zero_lags_merge_alone_not_mixed(tmp_path):
    """Run files of an fvk before the lags' own-t0 zero lags (no S_plain_zero, S_cross_zero) still merge and fit
    with the zero lags over all t0 (the formula they were made with; the fits say which: lag_zero), and the
    re-made S_internal is the run's own; a sweep mixing them with new runs is refused in one line, not a traceback."""
    import xarray as xr

    new, old = [], []
    for seed in (0, 1):
        p = tmp_path / f"new{seed}.nc"
        assert sim("--seed", str(seed), "--control-variate", "sce", "--init", "sce", "--out", str(p)).returncode == 0
        new.append(str(p))
        with xr.open_dataset(p) as ds:
            d = ds.load().drop_vars(["S_plain_zero", "S_plain_zero_mode", "S_cross_zero", "S_cross_zero_mode"])
        old.append(str(tmp_path / f"old{seed}.nc"))
        d.to_netcdf(old[-1])
    from fvk.estimators import expand_run

    with xr.open_dataset(new[0]) as ds:
        assert "S_plain_zero_mode" in ds
        assert int(ds.S_plain_zero.sizes["t"]) == int(ds.S.sizes["t"])
        # the run's S is the formula with the own-t0 zero lags, which differ from the zero lag over all t0
        assert not np.allclose(ds.S_plain_zero.values[:, -1], ds.S_plain.values[:, 0])
    r = fvk_done("theory", "--K", "3", "--g", "0.1", "--out", str(tmp_path / "th.nc"))
    assert r.returncode == 0, r.stderr
    for runs, tag in ((new, "own t0"), (old, "all t0")):
        m, f = tmp_path / f"m_{tag[:3]}.nc", tmp_path / f"f_{tag[:3]}.nc"
        r = fvk_done("merge", "--runs", *runs, "--out", str(m))
        assert r.returncode == 0, r.stderr
        r = fvk_done("fit", "--merged", str(m), "--theory", str(tmp_path / "th.nc"), "--out", str(f))
        assert r.returncode == 0, r.stderr
        with xr.open_dataset(f) as fits:
            assert fits.attrs["lag_zero"] == tag
    from fvk.estimators import slim_run

    with xr.open_dataset(new[0]) as ds:                  # a slim file keeps the zero lags and re-makes S from them
        full = ds.load()
    slim, _ = slim_run(full)
    assert "S_plain_zero_mode" in slim and "S_cross_zero_mode" in slim
    np.testing.assert_allclose(expand_run(slim).S_mode.values, full.S_mode.values, rtol=1e-6, atol=1e-9)
    slim_old, _ = slim_run(full.drop_vars(["S_plain_zero_mode", "S_cross_zero_mode"]))
    assert not np.allclose(expand_run(slim_old).S_mode.values, full.S_mode.values, rtol=1e-6, atol=1e-9,
                           equal_nan=True)
    r = fvk_done("merge", "--runs", new[0], old[1], "--out", str(tmp_path / "mix.nc"))
    assert r.returncode == 2 and not (tmp_path / "mix.nc").exists()
    one_error_line(r, "S_plain_zero", "not one sweep")


def test_a_checkpoint_that_cannot_be_removed_is_a_warning(tmp_path):
    """A resumed run whose checkpoint is immutable (chattr +i, as root): the output is complete, the left-behind
    checkpoint one warning, the run a success (in a sweep Snakemake would otherwise delete the finished output)."""
    import shutil
    import subprocess

    if os.geteuid() != 0 or shutil.which("chattr") is None:
        pytest.skip("needs root and chattr to make a file immutable")
    out, cfg, ck = _interrupted_checkpoint(tmp_path)
    if subprocess.run(["chattr", "+i", ck], capture_output=True).returncode != 0:
        pytest.skip("this filesystem does not support immutable files")
    try:
        said = []
        ds = runmod.run(cfg, out=out, progress=False, checkpoint_every=1e9, log=said.append)
        assert ds is not None and os.path.exists(out) and os.path.exists(ck)
        warn = [m for m in said if "warning" in m]        # the final checkpoint could not replace it either
        assert len(warn) == 2 and "could not be saved" in warn[0] and "could not be removed" in warn[1], said
        assert ck in warn[1]
        assert any("resumed" in m for m in said)
    finally:
        subprocess.run(["chattr", "-i", ck], capture_output=True)


def test_resume_with_another_option_names_the_checkpoints_default(tmp_path):
    """A checkpoint made at the default controls ('all', which the record leaves out) resumed with --controls internal:
    the refusal names 'all', not None (issue 38 item 12)."""
    import dataclasses

    from fvk.run import checkpoint as ckpt

    out, cfg, ck = _interrupted_checkpoint(tmp_path)
    other = dataclasses.replace(cfg, controls="internal")
    with pytest.raises(ckpt.CheckpointError) as e:
        ckpt.load(ck, other)
    assert "controls: checkpoint 'all', now 'internal'" in str(e.value) and "None" not in str(e.value)
