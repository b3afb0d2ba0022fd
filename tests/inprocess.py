"""The fvk command line run in the test's own process: (exit code, stdout, stderr), arguments as strings."""

import contextlib
import io
import os
import subprocess
import sys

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


#: the command line as a process of its own runs it
FVK = [sys.executable, "-m", "fvk.cli"]


def fvk(*argv, proc=False, **kw):
    """``fvk argv``: in this process (:func:`fvk_done`: the behaviour is in the messages and files), or with ``proc``
    or any option of ``subprocess.run`` (an environment, a cwd) in a process of its own (what a fresh interpreter
    shows, a FIFO that must not block it) — text, 120 s at most unless told otherwise."""
    if proc or kw:
        kw.setdefault("timeout", 120)
        kw.setdefault("text", True)
        return subprocess.run(FVK + [str(a) for a in argv], capture_output=True, **kw)
    return fvk_done(*argv)
