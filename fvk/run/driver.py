"""Drive a run: ensembles over MPI ranks, progress, divergence guard, checkpoints, output.

Realisations 0..R−1 are split into contiguous blocks over the ranks; each rank batches
its block.  All ranks advance in blocks of at most :data:`BLOCK` steps and about
:data:`BLOCK_SECONDS` of wall time (one step at first; rank 0 sizes each next block from the last one's
rate) and meet in an ``allreduce`` after each, where they agree on stopping, checkpointing,
divergence and the next block's length: a signal is honoured within about a second at any lattice.  Results
are gathered to rank 0 *per realisation* and summed in realisation order, so the output is bit-for-bit the same
for any number of ranks.  A run with an output and a checkpoint saves the checkpoint of its last step before it
forms and writes the output, so that a signal there abandons the write at once (exit 3) and loses no step:
the same command then only writes the output.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from fvk.run import checkpoint as ckpt
from fvk.run.config import RunConfig
from fvk.run.engine import Divergence, Ensemble
from fvk.io import NoSpace
from fvk.estimators import form_estimates
from fvk.numerics.noise import DEFAULT_CHUNK
from fvk.run.progress import Progress, progress_every_default
from fvk.run.progress import Signals as _Signals, WriteStopped as _WriteStopped
from fvk.run.wisdom import shared_wisdom

__all__ = ["run", "ensemble_dataset", "Interrupted", "EXIT_INTERRUPTED", "EXIT_DIVERGED", "EXIT_NOSPACE", "SerialComm", "world"]

#: the most steps between synchronisation points (the noise chunk; a checkpoint can fall anywhere in a chunk)
BLOCK = DEFAULT_CHUNK
#: the wall time of a block, about: the ranks meet (a signal, a due checkpoint, divergence) this often
BLOCK_SECONDS = 0.5
#: exit code after SIGTERM/SIGINT with a checkpoint written
EXIT_INTERRUPTED = 3
#: exit code after a divergence
EXIT_DIVERGED = 4
#: exit code when the disk is full (the last good checkpoint is kept)
EXIT_NOSPACE = 5


class Interrupted(RuntimeError):
    """Stopped by a signal after writing a checkpoint."""


class SerialComm:
    """The subset of an mpi4py communicator used here, for one process."""

    rank, size = 0, 1

    def gather(self, x, root=0):
        return [x]

    def scatter(self, xs, root=0):
        return xs[0]

    def bcast(self, x, root=0):
        return x

    def Get_rank(self):
        return 0

    def Get_size(self):
        return 1


def _launched_by_mpi() -> bool:
    keys = ("PMI_RANK", "PMI_SIZE", "PMIX_RANK", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALRANKID", "HYDRA_CONTROL_FD")
    return any(k in os.environ for k in keys)


def world():
    """MPI.COMM_WORLD when launched by mpiexec/srun, else a :class:`SerialComm`."""
    if not _launched_by_mpi():
        return SerialComm()
    from mpi4py import MPI

    return MPI.COMM_WORLD


def _agree(comm, values, op=None):
    """Every rank's element-wise maximum of the integers ``values`` (one Allreduce; ``op``: :func:`_max`'s), so that
    all ranks decide alike; the values themselves on one rank."""
    if comm.Get_size() == 1:
        return tuple(values)
    send = np.array(values, np.int64)
    recv = np.empty_like(send)
    comm.Allreduce(send, recv, op=op or _max(comm))
    return tuple(int(v) for v in recv)


def _max(comm):
    if isinstance(comm, SerialComm):
        return None
    from mpi4py import MPI

    return MPI.MAX


def split(R: int, size: int) -> list[np.ndarray]:
    """Contiguous blocks of realisation indices, one per rank."""
    return np.array_split(np.arange(R), size)


def default_checkpoint(out: str | None) -> str | None:
    return None if out is None else out + ".ckpt.h5"


def run(cfg: RunConfig, out: str | None = None, comm=None, checkpoint: str | None = "auto",
        checkpoint_every: float = ckpt.CHECKPOINT_EVERY, restart: bool = False, progress: bool = True,
        backend=None, log=None, progress_every: float | None = None,
        wisdom_file: str | None = None):
    """Run ``cfg``; returns the dataset on rank 0 (None elsewhere), writing ``out`` if given.

    ``backend``: the step's array backend (fvk.numerics.backend; None or an FFT library's name: numpy).

    ``wisdom_file`` (with ``fft_planning: measure``): FFTW wisdom to plan from, written by the first
    run that needs it, so that separate runs (any rank count) make the same plans.
    Raises :class:`Divergence` (no output written), :class:`Interrupted` (checkpoint
    written) or :class:`fvk.run.checkpoint.CheckpointError`.
    """
    comm = comm or SerialComm()
    rank, size = comm.Get_rank(), comm.Get_size()
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    if size > cfg.realisations:
        raise ValueError(f"{size} MPI ranks but only {cfg.realisations} realisations: "
                         f"use at most {cfg.realisations} ranks or more --realisations")
    if checkpoint == "auto":
        checkpoint = default_checkpoint(out)
    ens, wisdom, before = _start(cfg, comm, out, checkpoint, restart, log, backend, wisdom_file)
    prog = Progress(cfg, ens.step, enabled=progress and rank == 0,
                    every=progress_every_default() if progress_every is None else progress_every)
    wall0, start_step = time.monotonic(), ens.step
    wall = lambda: before + time.monotonic() - wall0       # noqa: E731 - the stepping time, resumes included
    final = bool(out and checkpoint)        # the end state kept until the output is written
    with _Signals() as sig:
        _step_loop(cfg, ens, comm, checkpoint, checkpoint_every, wisdom, prog, log, sig, final, wall)
        if ens.step > start_step:           # (a run resumed at its end only writes)
            prog(ens.step, force=True)
        if final:
            final = _final_checkpoint(cfg, ens, comm, checkpoint, wisdom, sig, start_step, log, wall)
        if out and progress and rank == 0:
            log(f"fvk: writing {out}")
        reduced = _reduce(cfg, ens, comm, wall())
        if rank != 0:
            return None
        ds = _write_output(cfg, ens, reduced, out, checkpoint, _run_meta(cfg, ens, size, reduced[-1], wisdom),
                           sig if final else None)
    if out and checkpoint and os.path.exists(checkpoint):
        try:
            os.unlink(checkpoint)
        except OSError as e:             # the output is complete: a checkpoint left behind is no failure
            log(f"fvk: warning: {out} is complete, but its checkpoint {checkpoint} could not be removed "
                f"({e.strerror}); remove it by hand")
    return ds


def _write_output(cfg, ens, reduced, out, checkpoint, meta, sig):
    """Rank 0: the run's dataset, written to ``out`` if given.  With ``sig`` (the checkpoint of the last step kept)
    a signal abandons the write at once: :class:`Interrupted`, no output, no temporary file."""
    from fvk.estimators import run_dataset
    from fvk.io import write_dataset

    before = _identity(out)
    try:
        if sig is not None:
            sig.raise_from_now()
        t, S, counts, extra, _ = reduced
        ds, enc = run_dataset(ens.lat, t, S, counts, cfg, meta, extra=extra)
        if out:
            write_dataset(ds, out, enc)
    except _WriteStopped:
        if _identity(out) == before:      # not renamed into place yet (else it came after: the output stands)
            raise Interrupted(f"interrupted by signal while writing {out}: the checkpoint of the finished run "
                              f"(step {ens.step}/{cfg.n_steps}) is kept in {checkpoint}; run the same command "
                              "again to write the output (no step is repeated)") from None
    finally:
        if sig is not None:
            sig.stop_raising()
    return ds


def _identity(path):
    """(inode, mtime) of ``path``, None when absent: tells whether a write renamed a new file into place."""
    try:
        st = os.stat(path) if path else None
    except OSError:
        return None
    return None if st is None else (st.st_ino, st.st_mtime_ns)


def _final_checkpoint(cfg, ens, comm, checkpoint, wisdom, sig, start_step, log, wall) -> bool:
    """The checkpoint of the finished run (skipped when it holds this step already: a resumed run that only had its
    output to write), so that a signal while the output is formed and written loses no step; then every rank agrees
    on a signal that came meanwhile and stops with it.  False when it could not be saved (a warning: the output is
    then written whatever comes)."""
    soft = (_write_checkpoint(cfg, ens, comm, checkpoint, wisdom, wall(), optional=True) if start_step < cfg.n_steps
            else None)
    if soft and comm.Get_rank() == 0:
        log(f"fvk: warning: the checkpoint of the finished run {soft}; the output is written even if a signal "
            "comes meanwhile")
    (caught,) = _agree(comm, (1 if sig.caught else 0,))
    if caught and not soft:
        raise Interrupted(f"interrupted by signal at the end (step {ens.step}/{cfg.n_steps}); checkpoint written to "
                          f"{checkpoint}: run the same command again to write the output (no step is repeated)")
    return not soft


def _start(cfg, comm, out, checkpoint, restart, log, backend, wisdom_file):
    """The ensemble of this rank's realisations, fresh or resumed from ``checkpoint`` (every rank fails
    together on a bad checkpoint), the FFTW wisdom all ranks plan from, and the stepping wall time the checkpoint
    records (0 for a fresh start; 0 with a warning for a checkpoint that does not record it)."""
    rank, size = comm.Get_rank(), comm.Get_size()
    payload = None
    status = None
    if rank == 0:                       # temporary files of a writer killed mid-write
        from fvk.io import remove_stale_temps

        for p in (out, checkpoint):
            if p:
                for t in remove_stale_temps(p):
                    log(f"fvk: removed {t} (left by an interrupted write)")
    if rank == 0 and checkpoint and os.path.exists(checkpoint):
        if restart:
            os.unlink(checkpoint)
            log(f"fvk: --restart: removed {checkpoint}")
        else:
            try:
                payload = ckpt.load(checkpoint, cfg)
            except ckpt.CheckpointError as e:
                status = str(e)
    status = comm.bcast(status, root=0)
    if status:
        raise ckpt.CheckpointError(status)
    from fvk.numerics.backend import as_backend

    be = as_backend(backend)
    wisdom = shared_wisdom(cfg, comm, payload, be, wisdom_file)
    ens = Ensemble(cfg, split(cfg.realisations, size)[rank], backend=be)
    before = None if payload is None else payload.get("wall_time_s")     # (rank 0; the scatter below drops it)
    if size > 1 and comm.bcast(payload is not None, root=0):
        parts = None
        if rank == 0:
            parts = [{"step": payload["step"], "shared": payload["shared"],
                      "realisations": {int(i): payload["realisations"][int(i)] for i in idx}}
                     for idx in split(cfg.realisations, size)]
        payload = comm.scatter(parts, root=0)
    if payload is not None:
        bad = None
        try:
            ens.set_state(payload)
        except Exception as e:  # noqa: BLE001 - a checkpoint whose arrays do not fit this run
            bad = (f"checkpoint {checkpoint} does not fit this run ({type(e).__name__}: {e}); "
                   "remove it or pass --restart")
        if size > 1:                     # every rank learns of a failure on any rank
            bads = comm.gather(bad, root=0)
            bad = comm.bcast(next((b for b in bads if b), None) if rank == 0 else None, root=0)
        if bad:
            raise ckpt.CheckpointError(bad)
        if rank == 0:
            log(f"fvk: resumed from {checkpoint} at step {ens.step}/{cfg.n_steps}")
    if rank == 0 and payload is not None and before is None:
        log(f"fvk: warning: {checkpoint} does not record the stepping time before it (written before fvk kept "
            "it): the run file's wall_time_s counts from this resume")
    before = float(before or 0.0)
    return ens, wisdom, float(comm.bcast(before, root=0)) if size > 1 else before


def _write_checkpoint(cfg, ens, comm, checkpoint, wisdom, wall, optional=False):
    """Gather every rank's state and save it on rank 0 with the stepping wall time ``wall`` (s) so far; a full
    disk stops every rank (the previous checkpoint is untouched).  ``optional``: any other failure to save (a
    checkpoint that cannot be replaced) is returned as a message on every rank instead of raised (None when
    saved)."""
    rank, size = comm.Get_rank(), comm.Get_size()
    states = comm.gather(ens.get_state(), root=0)
    failed = soft = None
    if rank == 0:
        merged = {"step": ens.step, "shared": states[0]["shared"], "realisations": {}, "fftw_wisdom": wisdom,
                  "wall_time_s": wall}
        for s in states:
            merged["realisations"].update(s["realisations"])
        try:
            ckpt.save(checkpoint, merged, cfg)
        except NoSpace as e:
            failed = e
        except OSError as e:
            if not optional:
                raise
            soft = f"{checkpoint} could not be saved ({e.strerror or e})"
    if size > 1:                      # every rank stops together
        failed, soft = comm.bcast((failed, soft), root=0)
    if failed is not None:
        raise failed
    return soft


def _next_block(n, seconds):
    """The steps of the next block: about BLOCK_SECONDS at the rate of the last (``n`` steps in ``seconds``)."""
    return int(min(BLOCK, max(1, BLOCK_SECONDS * n / max(seconds, 1e-9))))


def _step_loop(cfg, ens, comm, checkpoint, checkpoint_every, wisdom, prog, log, sig, final, wall):
    """Advance to the end in blocks; after each block every rank agrees (one Allreduce) on divergence,
    a signal, a due checkpoint and the next block's steps (rank 0's).  Raises Divergence/_Remote or
    Interrupted (checkpoint written).  A signal in the last block is left to the caller: with ``final`` (the
    checkpoint at the end follows) it stops there, without a checkpoint the finished output is written."""
    rank, size = comm.Get_rank(), comm.Get_size()
    last_ckpt = time.monotonic()
    op = _max(comm)
    block = 1
    while ens.step < cfg.n_steps:
        n = min(block, cfg.n_steps - ens.step)
        diverged = 0
        t0 = time.monotonic()
        try:                    # advance() checks every GUARD_EVERY steps; check() the block's end
            ens.advance(n)
            ens.check()
        except Divergence as e:  # caught here so that every rank still meets the Allreduce
            diverged, div_msg = 1, e
        due = 1 if (checkpoint and rank == 0 and time.monotonic() - last_ckpt >= checkpoint_every) else 0
        flags = (diverged, 1 if sig.caught else 0, due, _next_block(n, time.monotonic() - t0) if rank == 0
                 else 0)
        flags = _agree(comm, flags, op)
        block = flags[3]
        if flags[0]:
            msgs = comm.gather(str(div_msg) if diverged else None, root=0)
            if diverged and size == 1:
                raise div_msg
            raise _Remote(next(m for m in msgs if m) if rank == 0 else "diverged on another rank")
        if (flags[1] or flags[2]) and checkpoint and ens.step < cfg.n_steps:
            _write_checkpoint(cfg, ens, comm, checkpoint, wisdom, wall())
            last_ckpt = time.monotonic()
        if flags[1] and ens.step >= cfg.n_steps:   # the work is done: the caller keeps it
            if rank == 0 and not final:
                log("fvk: signal received in the last block: writing the finished output")
        elif flags[1]:
            if rank == 0:
                prog(ens.step, force=True)
            raise Interrupted(f"interrupted by signal at step {ens.step}"
                              + (f"; checkpoint written to {checkpoint}" if checkpoint else
                                 "; no checkpoint (none requested)"))
        prog(ens.step)


def ensemble_dataset(cfg: RunConfig, ens: Ensemble, wall: float = 0.0):
    """(dataset, encoding) of the run file of a serial ensemble that the caller advanced itself (an investigation
    that wraps the step): the estimates formed from its sums as :func:`run` forms them."""
    from fvk.estimators import run_dataset

    t, S, counts, extra, wall = _reduce(cfg, ens, SerialComm(), wall)
    return run_dataset(ens.lat, t, S, counts, cfg, _run_meta(cfg, ens, 1, wall, None), extra=extra)


def _reduce(cfg, ens, comm, wall):
    """Sum every rank's correlator (and Poisson) sums in realisation order (rank-independent) and form the
    estimates (:func:`fvk.estimators.form_estimates`): on rank 0 (t, S, counts, extra, slowest rank's wall
    time), None elsewhere.  ``S`` is the run's best estimate (compact layout), ``extra`` the estimator fields of
    fvk.estimators.RUN_VARIABLES."""
    lags, sums, counts = ens.result()
    gathered = comm.gather(sums, root=0)
    walls = comm.gather(wall, root=0)
    pgathered = comm.gather(ens.poisson.result()[:2], root=0) if ens.poisson is not None else None
    if comm.Get_rank() != 0:
        return None
    allsums = np.concatenate(gathered, axis=0)              # (R, Q, m) in realisation order
    total = allsums.sum(axis=0)                             # fixed order: rank-independent
    S_sel = total / (cfg.realisations * counts[:, None])
    lat = ens.lat
    t = lags * cfg.dt

    def compact(sel_values):
        S = np.zeros((len(lags),) + lat.shape)
        S[:, ens.sel] = sel_values
        # ny = 0, nx < 0 mirror nx > 0 (S is even in n)
        K = lat.K
        S[:, K + 1:, 0] = S[:, K:0:-1, 0]
        return S

    if not ens.cv:
        return t, compact(S_sel), counts, {}, float(max(walls))
    # the Poisson sums of S(0) in realisation order (rank-independent)
    A = np.concatenate([a for a, _ in pgathered], axis=0).sum(axis=0)
    D = np.concatenate([d for _, d in pgathered], axis=0).sum(axis=0)
    S, extra = form_estimates(S_sel, ens.columns, compact, ens.shadow_exact(t), ens.shadow_rate, t,
                              poisson=(A, D, cfg.realisations * ens.poisson.n))
    return t, S, counts, extra, float(max(walls))


def _run_meta(cfg, ens, size, wall, wisdom):
    """The run facts a run file carries as attributes."""
    meta = {"steps": int(cfg.n_steps), "measured_steps": int(cfg.n_steps - cfg.burn_steps),
            "ranks": int(size), "wall_time_s": wall,
            "sampling_interval": float(cfg.sample_every * cfg.dt), "fft_backend": ens.stepper.N.backend
            if ens.stepper.N is not None else "none"}
    if ens.cv:
        meta["cv_beta"] = 1.0
        meta["poisson_samples"] = int(ens.poisson.n)
    if wisdom:
        import hashlib
        meta["fftw_wisdom_sha256"] = hashlib.sha256(b"".join(wisdom)).hexdigest()
    return meta


class _Remote(Divergence):
    """A divergence reported to rank 0 by another rank (message only)."""

    def __init__(self, msg):
        RuntimeError.__init__(self, msg)
