"""The fvk command line run in the test's own process: (exit code, stdout, stderr), arguments as strings."""

import contextlib
import io
import os

from fvk.cli import main


def run_fvk(*argv, cwd=None):
    """``fvk argv`` in this process (from ``cwd`` if given): messages are tested without a subprocess each."""
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main([str(a) for a in argv])
            except SystemExit as e:                 # argparse: a usage error (2), --help (0)
                rc = e.code if isinstance(e.code, int) else 1
    finally:
        os.chdir(here)
    return rc, out.getvalue(), err.getvalue()


def fvk_done(*argv, cwd=None):
    """:func:`run_fvk` as a ``subprocess.CompletedProcess`` (returncode, stdout, stderr as text): a drop-in for
    ``subprocess.run(FVK + argv, capture_output=True, text=True)`` where the behaviour is not the process's own
    (signals, exit of other MPI ranks, a fresh interpreter's start-up)."""
    import subprocess

    rc, out, err = run_fvk(*argv, cwd=cwd)
    return subprocess.CompletedProcess(["fvk", *map(str, argv)], rc, out, err)
