"""``fvk simulate`` (its run flags generated from RunConfig), ``fvk theory``, ``fvk integrators``."""

from __future__ import annotations

import math
import os
import sys

from fvk.cli import EXIT_USAGE, StartUpInterrupted, _fail, _interrupted_early, add_force
from fvk.run.checkpoint import CHECKPOINT_EVERY
from fvk.run.config import THEORY_OPTIONS, ConfigError, RunConfig


from fvk.run.configfile import load_yaml_options


def add_run_options(p, names=None, required=()):
    """One flag per declared RunConfig field (or the fields ``names``; those in ``required`` must be
    given): --t-total for t_total, its type, choices and help text with the default, all from the
    declaration."""
    d = RunConfig()
    kinds = {"int": int, "float": float, "str": str}
    for name, f in RunConfig.declared().items():
        if names is not None and name not in names:
            continue
        choices = RunConfig.choices(name)
        default = getattr(d, name)
        text = f.metadata["help"].replace("%", "%%")
        if name in required:
            text += " (required)"
        elif default is not None:
            text += f" (default {default:g})" if isinstance(default, float) else f" (default {default})"
        p.add_argument(RunConfig.flag(name), dest=name, type=kinds[str(f.type).split()[0]], required=name in required,
                       metavar=name.upper() if not choices else "|".join(choices), help=text)


def _add_simulate(sub):
    p = sub.add_parser("simulate", help="run an ensemble, write one NetCDF file",
                       description="Simulate the dynamic FvK equation with conserved noise and measure S_n(t). "
                                   "Run under `mpiexec -n P` to spread realisations over P ranks. Every run "
                                   "option below is a field of fvk.RunConfig (also a key of --config).")
    p.add_argument("--config", metavar="FILE.yaml", help="YAML file of run options (keys as below, - or _)")
    add_run_options(p)
    p.add_argument("--fft-wisdom", metavar="FILE.npz",
                   help="with --fft-planning measure: plan from this wisdom file (written by the first run that "
                        "needs it), so that separate runs make the same plans")
    p.add_argument("--out", required=True, metavar="RUN.nc", help="output NetCDF file")
    p.add_argument("--checkpoint", metavar="PATH.h5", help="checkpoint file (default: RUN.nc.ckpt.h5)")
    p.add_argument("--no-checkpoint", action="store_true", help="never write a checkpoint")
    p.add_argument("--checkpoint-every", type=float, default=CHECKPOINT_EVERY, metavar="SECONDS",
                   help=f"wall seconds between checkpoints (default {CHECKPOINT_EVERY:g})")
    p.add_argument("--restart", action="store_true", help="discard an existing checkpoint and start over")
    add_force(p)
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--progress-every", type=float, metavar="SECONDS", help="seconds between progress lines (default: $FVK_PROGRESS_EVERY, else 10)")
    p.set_defaults(func=cmd_simulate)
    return p


def config_from_args(args) -> RunConfig:
    opts = load_yaml_options(args.config) if args.config else {}
    for k in RunConfig.declared():
        v = getattr(args, k)
        if v is not None:
            opts[k] = v
    return RunConfig.from_options(opts)


def _restartable(path: str) -> bool:
    """Whether ``--restart`` may delete ``path``: an fvk checkpoint (HDF5 with a config hash), or a
    damaged file under the default checkpoint name."""
    if path.endswith(".ckpt.h5"):
        return True
    try:
        import h5py

        with h5py.File(path, "r") as f:
            return "config_hash" in f.attrs
    except Exception:  # noqa: BLE001 - not HDF5 / unreadable: not ours
        return False


def cmd_simulate(args) -> int:
    from fvk.run.engine import memory_estimate
    from fvk.io import PathError, check_distinct, check_target, refuse_existing
    from fvk.run.driver import default_checkpoint, world
    from fvk.run.progress import progress_every_default

    try:
        comm = world()
    except Exception as e:  # pragma: no cover - broken MPI installation
        return _fail("simulate", f"MPI: cannot initialise ({e})")
    rank, size = comm.Get_rank(), comm.Get_size()

    def fail(msg, code=EXIT_USAGE):         # every rank returns the code, rank 0 alone prints
        return _fail("simulate", msg, code) if rank == 0 else code

    try:
        cfg = config_from_args(args)
        every = progress_every_default() if args.progress_every is None else args.progress_every
    except ConfigError as e:
        return fail(str(e))
    if not (math.isfinite(args.checkpoint_every) and args.checkpoint_every > 0):
        return fail(f"--checkpoint-every: must be > 0 seconds, got {args.checkpoint_every}")
    if not (math.isfinite(every) and every > 0):
        return fail(f"--progress-every: must be > 0 seconds, got {every}")
    if size > cfg.realisations:
        return fail(f"--realisations: {cfg.realisations} is fewer than the {size} MPI ranks")
    ckpt_path = None if args.no_checkpoint else (args.checkpoint or default_checkpoint(args.out))
    err, lock = None, None
    if rank == 0:                           # checked once, before any work; the verdict goes to every rank
        try:
            check_target(args.out, "--out")
            if ckpt_path:
                check_target(ckpt_path, "--checkpoint" if args.checkpoint else
                             "--checkpoint (default: the --out name + .ckpt.h5)")
                if args.restart and os.path.exists(ckpt_path) and not _restartable(ckpt_path):
                    raise PathError(f"--checkpoint: {ckpt_path} is not an fvk checkpoint; --restart does not "
                                    "delete it (name another --checkpoint)")
            if args.fft_wisdom:
                check_target(args.fft_wisdom, "--fft-wisdom")
            check_distinct({"--out": args.out, "--checkpoint": ckpt_path, "--config": args.config,
                            "--fft-wisdom": args.fft_wisdom})
            refuse_existing(args.out, "--out", args.force)
            need, have = memory_estimate(cfg, size)
            if have is not None and need > 0.8 * have:
                raise PathError(f"--realisations/--K/--grid-M/--lags-per-level: this run needs about {need / 2**30:.3g} "
                                f"GiB of memory per node, {have / 2**30:.3g} GiB are available")
            lock = _locks(args.out, ckpt_path)
        except PathError as e:
            err = str(e)
    if size > 1:
        err = comm.bcast(err, root=0)
    if err:
        return fail(err)
    try:
        return _simulate(args, cfg, comm, ckpt_path, every, fail)
    finally:
        for held in lock or ():
            held.release()


def _locks(out, checkpoint):
    """The output's lock and the checkpoint's: a second run on either is refused (PathError naming the holder); on a
    refusal the lock already taken is released."""
    from fvk.io import OutputLock

    held = [OutputLock(out, "--out")]
    if checkpoint:
        try:
            held.append(OutputLock(checkpoint, "--checkpoint"))
        except Exception:
            held[0].release()
            raise
    return held


def _simulate(args, cfg, comm, checkpoint, every, fail) -> int:
    """The run itself, after every check passed (the output's lock held by rank 0)."""
    from fvk.run import checkpoint as ckpt
    from fvk.run.engine import Divergence, dt_warning
    from fvk.io import NoSpace
    from fvk.run.driver import EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_NOSPACE, Interrupted, run

    rank, size = comm.Get_rank(), comm.Get_size()
    if rank == 0:
        if not args.quiet:
            print(f"fvk: start-up: the lattice SCE theory at K = {cfg.K} (for the predicted stability limit)",
                  file=sys.stderr, flush=True)
        try:
            warning = dt_warning(cfg)
        except Exception:                   # an estimate that fails never stops a run
            warning = None
        if warning:
            print(f"fvk simulate: warning: {warning}", file=sys.stderr, flush=True)
    try:
        run(cfg, out=args.out, comm=comm, checkpoint=checkpoint, checkpoint_every=args.checkpoint_every,
            restart=args.restart, progress=not args.quiet,
            progress_every=every, wisdom_file=args.fft_wisdom)
    except Divergence as e:
        if rank == 0:
            return _fail("simulate", str(e), EXIT_DIVERGED)
        return EXIT_DIVERGED
    except Interrupted as e:
        if rank == 0:
            print(f"fvk simulate: {e}", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    except ckpt.CheckpointError as e:
        return fail(f"--checkpoint: {e}")
    except NoSpace as e:
        kept = (f"the last good checkpoint {checkpoint} is kept: free space and run the same command again to "
                "resume") if checkpoint and os.path.exists(checkpoint) else \
            "no checkpoint had been written: free space and run the same command again"
        return fail(f"{e.strerror} (ENOSPC); {kept}", EXIT_NOSPACE)
    except StartUpInterrupted as e:
        if size > 1:                  # a rank may wait in a collective the others left: stop them all, now
            comm.Abort(_interrupted_early("simulate", e))
        raise
    except BaseException:
        if size > 1:                  # never leave the other ranks waiting in a collective
            import traceback
            traceback.print_exc()
            comm.Abort(1)
        raise
    if rank == 0 and not args.quiet:
        print(f"fvk simulate: wrote {args.out}", file=sys.stderr, flush=True)
    return 0


def _add_theory(sub):
    p = sub.add_parser("theory", help="lattice SCE solution and the asymptotic formula",
                       description="Solve the SCE equation for Gamma_n on the lattice and fit the paper's "
                                   "asymptotic form.")
    add_run_options(p, THEORY_OPTIONS, required=("K", "g"))
    p.add_argument("--out", required=True, metavar="THEORY.nc", help="NetCDF file to write: Γ_n per mode and shell, A(g), B(g)")
    add_force(p)
    p.set_defaults(func=cmd_theory)


def cmd_theory(args) -> int:
    from fvk.io import NoSpace, PathError, check_target, refuse_existing, theory_dataset, write_dataset
    from fvk.run.engine import lattice_of
    from fvk.theory.tables import solution

    try:                                # the run options' own checks (RunConfig validates itself)
        cfg = RunConfig.from_options({k: getattr(args, k) for k in THEORY_OPTIONS})
    except ConfigError as e:
        return _fail("theory", str(e))
    try:
        check_target(args.out, "--out")
        refuse_existing(args.out, "--out", args.force)
        ds, enc = theory_dataset(solution(lattice_of(cfg), cfg.g))
        write_dataset(ds, args.out, enc)
    except NoSpace as e:                # exit 5, as every other command on a full disk
        return _fail("theory", f"{e.strerror} (ENOSPC)", 5)
    except PathError as e:
        return _fail("theory", str(e))
    print(f"fvk theory: wrote {args.out}")
    return 0


def _add_integrators(sub):
    p = sub.add_parser("integrators", help="list the registered integrators",
                       description="The time integrators fvk simulate --integrator takes: name, cubic-term evaluations per "
                                   "step, stability constant c (dt_max = c / max rate) and what each is.")
    p.set_defaults(func=cmd_integrators)


def cmd_integrators(args) -> int:
    from fvk.numerics.integrators import REGISTRY

    for s in REGISTRY.values():
        print(f"{s.name:10s} evals/step={s.evals}  c={s.stability:g}  {s.doc}")
    return 0


def add_commands(sub):
    _add_simulate(sub)
    _add_theory(sub)
    _add_integrators(sub)
