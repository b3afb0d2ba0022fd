"""The ``fvk`` command line: the parser, and one module per group of subcommands.

fvk.cli.simulate  ``fvk simulate`` (flags generated from RunConfig), ``fvk theory``, ``fvk integrators``
fvk.cli.sweep     ``fvk merge``, ``fvk fit``, ``fvk plot``, ``fvk status``, ``fvk publish`` (the workflow's steps)
fvk.cli.study     ``fvk study`` (the numerical studies)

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


def _fail(prog, msg, code=EXIT_USAGE):
    print(f"fvk {prog}: error: {msg}", file=sys.stderr, flush=True)
    return code


def build_parser():
    from fvk import __version__

    p = _Parser(prog="fvk", description="Randomly driven thin elastic sheets: simulation, SCE theory, sweeps.")
    p.add_argument("--version", action="version", version=f"fvk {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    from fvk.cli import simulate, study, sweep

    for group in (simulate, sweep, study):
        group.add_commands(sub)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"fvk {args.command}: interrupted", file=sys.stderr)
        return 130
