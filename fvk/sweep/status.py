"""How far a sweep has got (``fvk status``): every run done, running, stopped or not started, and the sweep's ETA.

A run is *done* when its run file (or, with ``keep_runs``, its kept slim file) exists; *running* while a process
holds the lock on its output (fvk.io.OutputLock, fvk.io.lock_holder);
*stopped* when it left a checkpoint or progress lines but nobody holds its lock (it resumes from its checkpoint
when the sweep is run again); else *not started*.  Steps done and the rate come from the job's last progress
line (``fvk: step S/N ... R steps/s``) in its log, the step from the checkpoint where no line was written yet.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from fvk.io import lock_holder
from fvk.sweep.layout import kept_path, readable_run, run_paths

__all__ = ["RunState", "run_state", "sweep_eta", "unreadable_runs", "repair_runs", "hms"]

_PROGRESS = re.compile(r"step (\d+)/(\d+).*?([0-9.]+) steps/s")


@dataclass
class RunState:
    """One run of the sweep: its name (``g0.1/seed3``), state, and what its job has said of itself."""

    name: str
    state: str                       # "done", "running", "stopped", "not started"
    step: int | None = None          # steps done (progress line, else checkpoint)
    total: int | None = None         # the run's steps (progress line)
    rate: float | None = None        # steps per second (progress line)
    pid: str | None = None           # the lock holder (running)
    checkpoint: str = ""             # "checkpoint at step N" / "checkpoint unreadable" / ""

    def line(self) -> str:
        words = [f"{self.state} (pid {self.pid})" if self.pid else self.state]
        if self.step is not None and self.total:
            words.append(f"step {self.step}/{self.total} ({100 * self.step / self.total:.1f}%)")
        if self.rate:
            words.append(f"{self.rate:.0f} steps/s")
            if self.state == "running" and self.total:
                words.append(f"ETA {hms((self.total - self.step) / self.rate)}")
        if self.checkpoint:
            words.append(self.checkpoint)
        elif self.state == "stopped":
            words.append("no checkpoint: starts again")
        return f"{self.name}: " + ", ".join(words)


def hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600:02d}:{s // 60 % 60:02d}:{s % 60:02d}"


def _last_progress(log: str):
    if not os.path.exists(log):
        return None
    with open(log, errors="replace") as fh:
        lines = [ln for ln in fh if ln.startswith("fvk: step")]
    return _PROGRESS.search(lines[-1]) if lines else None


def _checkpoint_step(path: str):
    if not os.path.exists(path):
        return None, ""
    try:
        import h5py

        with h5py.File(path, "r") as f:
            step = int(f.attrs["step"])
        return step, f"checkpoint at step {step}"
    except Exception:  # noqa: BLE001 - being written, or damaged
        return None, "checkpoint unreadable"


def run_state(results: str, keep: str | None, g: str, seed) -> RunState:
    """The state of run (g, seed) of the sweep under ``results`` (kept runs under ``keep``, or None)."""
    name = f"g{g}/seed{seed}"
    paths = run_paths(results, g, seed)
    if os.path.exists(paths["run"]) or (keep and os.path.exists(kept_path(keep, g, seed))):
        return RunState(name, "done")
    pid = lock_holder(paths["run"])
    ck_step, ck = _checkpoint_step(paths["checkpoint"])
    m = _last_progress(paths["log"])
    if pid is None and m is None and not ck:
        return RunState(name, "not started")
    st = RunState(name, "running" if pid else "stopped", pid=pid, checkpoint=ck)
    if m is not None:
        st.step, st.total, st.rate = int(m.group(1)), int(m.group(2)), float(m.group(3))
    elif ck_step is not None:
        st.step = ck_step
    return st


def sweep_eta(states: list[RunState]) -> float | None:
    """Seconds until every run is done, at the rate the running jobs make steps together (runs not yet started
    counted at the steps the others report); None while no running job has reported its rate."""
    rates = [s.rate for s in states if s.state == "running" and s.rate]
    totals = [s.total for s in states if s.total]
    if not rates or not totals:
        return None
    per_run = max(totals)
    left = sum((s.total or per_run) - (s.step or 0) for s in states if s.state in ("running", "stopped"))
    left += per_run * sum(s.state == "not started" for s in states)
    return left / sum(rates)


def unreadable_runs(results: str, keep: str | None, gs, seeds) -> list[str]:
    """The sweep's run files (and kept slim runs) that exist but cannot be read."""
    out = []
    for g in gs:
        for s in seeds:
            for p in ((kept_path(keep, g, s),) if keep else ()) + (run_paths(results, g, s)["run"],):
                if os.path.exists(p) and not readable_run(p):
                    out.append(p)
    return out


def repair_runs(paths: list[str]) -> list[str]:
    """Move each unreadable run aside to ``<path>.corrupt`` (never over an existing one: ``.corrupt.1``, ...), so
    the sweep re-makes it; the names they were moved to."""
    moved = []
    for p in paths:
        dest, i = f"{p}.corrupt", 0
        while os.path.lexists(dest):
            i += 1
            dest = f"{p}.corrupt.{i}"
        os.rename(p, dest)
        moved.append(dest)
    return moved
