"""The ``fvk`` command line: the parser, and one module per group of subcommands.

fvk.cli.simulate  ``fvk simulate`` (flags generated from RunConfig), ``fvk theory``, ``fvk integrators``
fvk.cli.sweep     ``fvk merge``, ``fvk fit``, ``fvk plot``, ``fvk status``, ``fvk publish`` (the workflow's steps)
fvk.cli.study     ``fvk study`` (the numerical studies)
fvk.cli.paper     ``fvk paper`` (the paper's analysis from committed data: tables, budget, K ladder)
fvk.cli.investigate ``fvk investigate`` (the investigations pages' one-off questions)

Every invalid input ends with one line ``fvk <cmd>: error: <option>: <reason>`` on
stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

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


def add_force(p) -> None:
    """The ``--force`` of a command that writes files: without it an existing output is refused, not replaced."""
    p.add_argument("--force", action="store_true", help="replace outputs that exist (without it they are refused)")


#: the release that drops the forms :func:`add_files_option` and :func:`add_out_option` still take
DEPRECATED_UNTIL = "0.6"


def add_files_option(p, option: str, metavar: str, help: str) -> None:
    """An input of several files, named as every input is (``--runs F ...``).  The positional form that fvk 0.4
    took is still read, with a warning (:func:`files_option`, called for every command by :func:`resolve_deprecated`),
    until :data:`DEPRECATED_UNTIL`."""
    dest = option.lstrip("-").replace("-", "_")
    p.add_argument(option, nargs="+", metavar=metavar, dest=dest, help=f"{help} (required)")
    p.add_argument(f"{dest}_positional", nargs="*", metavar=metavar, help=argparse.SUPPRESS)


def files_option(args, command: str, option: str) -> list[str] | None:
    """The files of an :func:`add_files_option` input, from the option or (deprecated) the positional form; None
    after one error line (both forms, or neither)."""
    dest = option.lstrip("-").replace("-", "_")
    named, old = getattr(args, dest), getattr(args, f"{dest}_positional")
    if named and old:
        _fail(command, f"{option}: give the files after {option} only (the positional form is deprecated)")
        return None
    if old:
        _deprecated(command, f"files as positional arguments (fvk {command} F ...)", f"fvk {command} {option} F ...")
        return list(old)
    if not named:
        _fail(command, f"the following arguments are required: {option}")
        return None
    return list(named)


def add_out_option(p, metavar: str, help: str, old: str) -> None:
    """``--out``, the name of every command's output (a file, or the folder of a command that writes several);
    ``old`` is the option fvk 0.4 named it by, still read with a warning until :data:`DEPRECATED_UNTIL`."""
    p.add_argument("--out", metavar=metavar, help=f"{help} (required)")
    p.add_argument(old, dest=f"{old.lstrip('-')}_deprecated", metavar=metavar, help=argparse.SUPPRESS)


def out_option(args, command: str, old: str) -> str | None:
    """The output of an :func:`add_out_option` (None after one error line)."""
    value = getattr(args, f"{old.lstrip('-')}_deprecated")
    if args.out is not None and value is not None:
        _fail(command, f"--out: {old} is its deprecated name: give --out only")
        return None
    if value is not None:
        _deprecated(command, old, "--out")
        return value
    if args.out is None:
        _fail(command, "the following arguments are required: --out")
    return args.out


def resolve_deprecated(args) -> bool:
    """Every :func:`add_files_option` and :func:`add_out_option` of the parsed command turned into its one value
    (``args.runs``, ``args.out`` ...), with a warning for a deprecated form; False after one error line."""
    name = getattr(args, "command_name", args.command)
    for key in list(vars(args)):
        if key.endswith("_positional"):
            dest = key.removesuffix("_positional")
            value = files_option(args, name, "--" + dest.replace("_", "-"))
        elif key.endswith("_deprecated"):
            dest, value = "out", out_option(args, name, "--" + key.removesuffix("_deprecated"))
        else:
            continue
        if value is None:
            return False
        setattr(args, dest, value)
    return True


def _deprecated(command: str, old: str, new: str) -> None:
    print(f"fvk {command}: warning: {old} is deprecated and goes in fvk {DEPRECATED_UNTIL}: use {new}",
          file=sys.stderr, flush=True)


def add_group(sub, name: str, dest: str, metavar: str, commands: dict, help: str, description: str):
    """A command whose subcommands each call ``run(args)`` of a module imported when it runs (``fvk paper``,
    ``fvk investigate``): ``commands`` maps a name to (module, one line of help, the function adding its arguments).
    Bad paths and values end in one line (exit 2), a full disk in one line (exit 5)."""
    import importlib

    def runner(module):
        def run(args):
            from fvk.io import NoSpace, PathError

            prog = args.command_name
            try:
                return importlib.import_module(module).run(args) or 0
            except NoSpace as e:
                return _fail(prog, f"{e.strerror} (ENOSPC)", 5)
            except (PathError, ValueError, OSError, KeyError) as e:
                return _fail(prog, str(e).strip("'\""))
        return run

    p = sub.add_parser(name, help=help, description=description)
    group = p.add_subparsers(dest=dest, required=True, parser_class=type(p), metavar=metavar)
    for cmd, (module, help_, arguments) in commands.items():
        q = group.add_parser(cmd, help=help_, description=help_, formatter_class=argparse.ArgumentDefaultsHelpFormatter)
        arguments(q)
        q.set_defaults(func=runner(module), command_name=f"{name} {cmd}")


def _fail(prog, msg, code=EXIT_USAGE):
    print(f"fvk {prog}: error: {msg}", file=sys.stderr, flush=True)
    return code


def build_parser():
    from fvk import __version__

    p = _Parser(prog="fvk", description="Randomly driven thin elastic sheets: simulation, SCE theory, sweeps.")
    p.add_argument("--version", action="version", version=f"fvk {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    from fvk.cli import investigate, paper, simulate, study, sweep

    for group in (simulate, sweep, study, paper, investigate):
        group.add_commands(sub)
    return p


#: SIGTERM/SIGINT received before a command's own handling starts (fvk.run.driver takes them over)
EARLY_SIGNALS: list[int] = []
#: while True, a signal stops start-up at once (:class:`StartUpInterrupted`); the step loop turns it off
_RAISE_EARLY = [True]


class StartUpInterrupted(KeyboardInterrupt):
    """SIGTERM/SIGINT during ``fvk simulate``'s start-up (imports, checks, the SCE solve, FFT planning):
    no step has been taken, so nothing is lost by stopping at once (a checkpoint being resumed is untouched)."""


def _early(signum, frame):
    EARLY_SIGNALS.append(signum)
    if _RAISE_EARLY[0]:
        _RAISE_EARLY[0] = False
        raise StartUpInterrupted(signum)


def end_start_up() -> list[int]:
    """Called as stepping begins: a signal from now on is a flag the step loop honours at its next block
    (so that a checkpoint is written), no longer an exception; returns the signals received so far."""
    _RAISE_EARLY[0] = False
    return list(EARLY_SIGNALS)


def _install_early_handlers():
    """Catch SIGTERM/SIGINT from the first moment on: a signal during start-up (imports, planning,
    the SCE solve) stops ``fvk simulate`` within a Python instruction with exit code 3 (no step was
    taken: nothing to save), instead of waiting for the first block; once stepping, the driver's own
    handler turns it into a checkpoint at the next block (about a second)."""
    import signal

    for s in (signal.SIGTERM, signal.SIGINT):
        try:
            signal.signal(s, _early)
        except (ValueError, OSError):       # not the main thread
            pass


def _restore_handlers():
    import signal

    for s, h in ((signal.SIGTERM, signal.SIG_DFL), (signal.SIGINT, signal.default_int_handler)):
        try:
            signal.signal(s, h)
        except (ValueError, OSError):
            pass


def _interrupted_early(command, e) -> int:
    rank = _mpi_rank()
    print(f"fvk {command}: interrupted by signal {e.args[0]} during start-up, before any step: nothing to save"
          + (f" (rank {rank})" if rank else ""), file=sys.stderr, flush=True)
    return 3 if command == "simulate" else 130     # 3: fvk.run.driver.EXIT_INTERRUPTED (not imported here)


def main(argv=None) -> int:
    """``fvk argv``: the exit code.  Signal handling is fvk's from the first moment to the return (a caller in
    the same process, a test, gets the default handlers back)."""
    try:
        return _main(argv)
    finally:
        _restore_handlers()


def _main(argv) -> int:
    EARLY_SIGNALS.clear()
    _RAISE_EARLY[0] = True
    _install_early_handlers()
    try:
        args = build_parser().parse_args(argv)
    except StartUpInterrupted as e:         # during the imports the parser needs
        words = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")]
        return _interrupted_early(words[0] if words else "", e)
    if args.command != "simulate":          # only simulate checkpoints; the others stop as usual
        _restore_handlers()
        if EARLY_SIGNALS:
            print(f"fvk {args.command}: interrupted", file=sys.stderr)
            return 130
    if not resolve_deprecated(args):
        return EXIT_USAGE
    try:
        return args.func(args)
    except StartUpInterrupted as e:
        return _interrupted_early(args.command, e)
    except KeyboardInterrupt:
        print(f"fvk {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:                 # `fvk status | head`: the reader left; no traceback
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())   # so that the interpreter's final flush is silent
        except OSError:
            pass
        return 141
