"""Command line: ``fvk simulate``, ``fvk theory`` (and the workflow's helpers).

Every invalid input ends with one line ``fvk <cmd>: error: <option>: <reason>`` on
stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import re
import sys

from fvk.run.config import ConfigError, RunConfig, load_yaml_options

EXIT_USAGE = 2


def _mpi_rank() -> int:
    """This process's MPI rank from the launcher's environment (0 when not launched by MPI)."""
    for k in ("PMI_RANK", "PMIX_RANK", "OMPI_COMM_WORLD_RANK", "MPI_LOCALRANKID"):
        v = os.environ.get(k)
        if v is not None and v.isdigit():
            return int(v)
    return 0


class _Parser(argparse.ArgumentParser):
    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        # '-1e-4' is a (negative) value, not an option: let the option's own check refuse it
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def error(self, message):  # one line, exit 2, printed by MPI rank 0 only
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n" if _mpi_rank() == 0 else None)


def _fail(prog, msg, code=EXIT_USAGE):
    print(f"fvk {prog}: error: {msg}", file=sys.stderr, flush=True)
    return code


def _add_simulate(sub):
    p = sub.add_parser("simulate", help="run an ensemble, write one NetCDF file",
                       description="Simulate the dynamic FvK equation with conserved noise and measure S_n(t). "
                                   "Run under `mpiexec -n P` to spread realisations over P ranks.")
    d = RunConfig()
    p.add_argument("--config", metavar="FILE.yaml", help="YAML file of options (keys as below, - or _)")
    p.add_argument("--K", type=int, help=f"lattice half-width (default {d.K})")
    p.add_argument("--g", type=float, help=f"bending parameter g >= 0 (default {d.g})")
    p.add_argument("--dt", type=float, help=f"time step (default {d.dt})")
    p.add_argument("--t-total", type=float, help=f"simulated time incl. burn-in (default {d.t_total})")
    p.add_argument("--t-burn", type=float, help=f"burn-in time (default {d.t_burn})")
    p.add_argument("--realisations", type=int, help=f"independent realisations (default {d.realisations})")
    p.add_argument("--seed", type=int, help=f"run seed (default {d.seed})")
    p.add_argument("--integrator", help=f"scheme name (default {d.integrator}; see `fvk integrators`)")
    p.add_argument("--scene", help="full | linear (cubic term off)")
    p.add_argument("--observables", help="dynamic (S_n(t)) | static (S_n(0) only)")
    p.add_argument("--cutoff", help="square | disk")
    p.add_argument("--n-max", type=float, help="disk radius (default K)")
    p.add_argument("--M", type=int, help="real-space grid per axis (default: fastest size >= 4K+1)")
    p.add_argument("--sample-every", type=int, help="correlator sampling interval in steps (default 1)")
    p.add_argument("--lags-per-level", type=int, help="multi-tau lags per level (default 16)")
    p.add_argument("--init-amplitude", type=float, help="random initial amplitude (default 0: flat)")
    p.add_argument("--init", help="flat (default; random with --init-amplitude) | sce | bare: start in the "
                                  "stationary law of the OU process at the lattice SCE rate or at g|n|^4")
    p.add_argument("--control-variate", help="auto (default: sce in the full scene, none in the linear) | none | "
                                             "sce | bare: shadow OU process at that rate on the same noise; S "
                                             "becomes the control-variate estimate")
    p.add_argument("--fft-planning", help="estimate (default) | measure: FFTW_MEASURE plans, ~10 %% faster at K = 20 with one "
                                          "realisation per rank (none with several), "
                                          "made once from wisdom shared by every rank and kept in the checkpoint, "
                                          "so results stay bit-identical across ranks and resumes")
    p.add_argument("--fft-wisdom", metavar="FILE.npz",
                   help="with --fft-planning measure: plan from this wisdom file (written by the first run that "
                        "needs it), so that separate runs make the same plans")
    p.add_argument("--precision", help="double (default) | single: float32 state and FFTs, ~1.4x faster "
                                       "(statistics agree with double, README)")
    p.add_argument("--out", required=True, metavar="RUN.nc", help="output NetCDF file")
    p.add_argument("--checkpoint", metavar="PATH.h5", help="checkpoint file (default: RUN.nc.ckpt.h5)")
    p.add_argument("--no-checkpoint", action="store_true", help="never write a checkpoint")
    p.add_argument("--checkpoint-every", type=float, default=300.0, metavar="SECONDS",
                   help="wall seconds between checkpoints (default 300)")
    p.add_argument("--restart", action="store_true", help="discard an existing checkpoint and start over")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--progress-every", type=float, metavar="SECONDS", help="seconds between progress lines")
    p.set_defaults(func=cmd_simulate)
    return p


SIM_KEYS = tuple(f.name for f in dataclasses.fields(RunConfig))


def config_from_args(args) -> RunConfig:
    opts = load_yaml_options(args.config) if args.config else {}
    for k in SIM_KEYS:
        v = getattr(args, k)
        if v is not None:
            opts[k] = v
    return RunConfig.from_options(opts)


#: long runs above this fraction of the predicted limit get a warning (a 10^4-step run at K = 10,
#: g = 0.1 diverged at 1.0 x the limit although 3000-step runs there were stable up to 1.0 x)
SAFE_FRACTION = 0.7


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
    from fvk.run import checkpoint as ckpt
    from fvk.run.engine import Divergence, memory_estimate, predicted_dt_max
    from fvk.io import NoSpace, PathError, check_distinct, check_target
    from fvk.run.driver import (EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_NOSPACE, Interrupted, default_checkpoint,
                      progress_every_default, run, world)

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
    err = None
    if rank == 0:                           # checked once, before any work; the verdict goes to every rank
        try:
            check_target(args.out, "--out")
            if ckpt_path:
                check_target(ckpt_path, "--checkpoint")
                if args.restart and os.path.exists(ckpt_path) and not _restartable(ckpt_path):
                    raise PathError(f"--checkpoint: {ckpt_path} is not an fvk checkpoint; --restart does not "
                                    "delete it (name another --checkpoint)")
            if args.fft_wisdom:
                check_target(args.fft_wisdom, "--fft-wisdom")
            check_distinct({"--out": args.out, "--checkpoint": ckpt_path, "--config": args.config,
                            "--fft-wisdom": args.fft_wisdom})
            need, have = memory_estimate(cfg, size)
            if have is not None and need > 0.8 * have:
                raise PathError(f"--realisations/--K/--M/--lags-per-level: this run needs about {need / 2**30:.3g} "
                                f"GiB of memory per node, {have / 2**30:.3g} GiB are available")
        except PathError as e:
            err = str(e)
    if size > 1:
        err = comm.bcast(err, root=0)
    if err:
        return fail(err)
    checkpoint = ckpt_path
    if rank == 0:
        try:
            limit = predicted_dt_max(cfg)
            if cfg.dt > limit:
                print(f"fvk simulate: warning: dt = {cfg.dt:g} exceeds the predicted stability limit "
                      f"{limit:.3g} of integrator {cfg.integrator!r} (K = {cfg.K}, g = {cfg.g:g}); "
                      "the run may diverge", file=sys.stderr, flush=True)
            elif cfg.dt > SAFE_FRACTION * limit and cfg.n_steps > 10**4:
                print(f"fvk simulate: warning: dt = {cfg.dt:g} is above {SAFE_FRACTION:g} x the predicted "
                      f"stability limit {limit:.3g}; long runs this close to it can diverge on a rare "
                      "excursion (README, stability map)", file=sys.stderr, flush=True)
        except Exception:
            pass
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
        return fail(f"{e.strerror} (ENOSPC); the last good checkpoint is kept: free space and run the same "
                    "command again to resume", EXIT_NOSPACE)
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
    p.add_argument("--K", type=int, required=True)
    p.add_argument("--g", type=float, required=True)
    p.add_argument("--cutoff", default="square", help="square | disk")
    p.add_argument("--n-max", type=float, help="disk radius (default K)")
    p.add_argument("--out", required=True, metavar="THEORY.nc")
    p.set_defaults(func=cmd_theory)


def cmd_theory(args) -> int:
    from fvk.io import NoSpace, PathError, check_target, write_dataset
    from fvk.theory.tables import theory_dataset

    if args.K is None or args.K < 1:
        return _fail("theory", f"--K: must be an integer >= 1, got {args.K}")
    if args.K > 512:
        return _fail("theory", f"--K: {args.K} is beyond what the solver is built for (<= 512)")
    if not (math.isfinite(args.g) and args.g >= 0):
        return _fail("theory", f"--g: must be a finite number >= 0, got {args.g}")
    if args.cutoff not in ("square", "disk"):
        return _fail("theory", f"--cutoff: must be 'square' or 'disk', got {args.cutoff!r}")
    if args.n_max is not None:
        if args.cutoff != "disk":
            return _fail("theory", "--n-max: only applies to --cutoff disk")
        if not (math.isfinite(args.n_max) and 1 <= args.n_max <= args.K * math.sqrt(2)):
            return _fail("theory", f"--n-max: must lie in [1, K*sqrt(2)], got {args.n_max}")
    try:
        check_target(args.out, "--out")
        ds, enc = theory_dataset(args.K, args.g, args.cutoff, args.n_max)
        write_dataset(ds, args.out, enc)
    except (PathError, NoSpace) as e:
        return _fail("theory", str(e) if isinstance(e, PathError) else f"{e.strerror} (ENOSPC)")
    return 0


def _add_integrators(sub):
    p = sub.add_parser("integrators", help="list the registered integrators")
    p.set_defaults(func=cmd_integrators)


def cmd_integrators(args) -> int:
    from fvk.numerics.integrators import REGISTRY

    for s in REGISTRY.values():
        print(f"{s.name:10s} evals/step={s.evals}  c={s.stability:g}  {s.doc}")
    return 0


def build_parser():
    from fvk import __version__

    p = _Parser(prog="fvk", description="Randomly driven thin elastic sheets: simulation, SCE theory, sweeps.")
    p.add_argument("--version", action="version", version=f"fvk {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_simulate(sub)
    _add_theory(sub)
    _add_integrators(sub)
    try:
        from fvk.cli import sweep as workflow_cli
        workflow_cli.add_commands(sub)
    except ImportError:  # pragma: no cover
        pass
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"fvk {args.command}: interrupted", file=sys.stderr)
        return 130
