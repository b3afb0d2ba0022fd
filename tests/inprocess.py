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
            rc = main([str(a) for a in argv])
    finally:
        os.chdir(here)
    return rc, out.getvalue(), err.getvalue()
