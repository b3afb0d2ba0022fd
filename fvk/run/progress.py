"""What a run tells and hears while it runs: its progress lines, and SIGTERM/SIGINT turned into a flag the step
loop honours at its next block (or, while rank 0 writes with the last step's checkpoint kept, into an exception
that abandons the write)."""

from __future__ import annotations

import math
import os
import signal
import sys
import time

from fvk.run.config import RunConfig

__all__ = ["PROGRESS_EVERY", "progress_every_default", "Progress", "Signals", "WriteStopped"]

#: default seconds between progress lines (FVK_PROGRESS_EVERY overrides)
PROGRESS_EVERY = 10.0


def progress_every_default() -> float:
    """Seconds between progress lines: FVK_PROGRESS_EVERY or 10; a bad value is a ConfigError."""
    from fvk.run.config import ConfigError

    v = os.environ.get("FVK_PROGRESS_EVERY")
    if v is None:
        return PROGRESS_EVERY
    try:
        x = float(v)
    except ValueError:
        raise ConfigError("FVK_PROGRESS_EVERY", f"must be a number of seconds, got {v!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ConfigError("FVK_PROGRESS_EVERY", f"must be > 0 seconds, got {v!r}")
    return x


class Progress:
    """Progress lines on stderr: steps, simulated time, steps/s, ETA."""

    def __init__(self, cfg: RunConfig, start_step: int, enabled: bool, every: float = PROGRESS_EVERY,
                 stream=None):
        self.cfg, self.enabled, self.every = cfg, enabled, every
        self.stream = stream or sys.stderr
        self.t0 = time.monotonic()
        self.s0 = start_step
        self.last = self.t0

    def __call__(self, step: int, force: bool = False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self.last < self.every:
            return
        self.last = now
        total = self.cfg.n_steps
        rate = (step - self.s0) / max(now - self.t0, 1e-9)
        eta = (total - step) / rate if rate > 0 else math.inf
        eta_s = "?" if not math.isfinite(eta) else time.strftime("%H:%M:%S", time.gmtime(eta)) if eta < 86400 \
            else f"{eta / 86400:.1f} d"
        print(f"fvk: step {step}/{total} ({100.0 * step / total:5.1f}%)  t = {step * self.cfg.dt:.6g}/"
              f"{self.cfg.t_total:g}  {rate:.4g} steps/s  ETA {eta_s}", file=self.stream, flush=True)


class WriteStopped(BaseException):
    """A signal while rank 0 forms and writes the output, with the final checkpoint kept: the write is abandoned
    (a BaseException, so that no ``except Exception`` on the way swallows it; atomic_write removes its temporary
    file)."""


class Signals:
    """Turns SIGTERM/SIGINT into a flag checked at the next synchronisation point (or, once
    :meth:`raise_from_now` is called, into :class:`WriteStopped` at once)."""

    def __init__(self):
        self.caught = None
        self.raising = False
        self._old = {}

    def __enter__(self):
        for s in (signal.SIGTERM, signal.SIGINT):
            try:
                self._old[s] = signal.signal(s, self._handler)
            except ValueError:          # not the main thread
                pass
        early = sys.modules.get("fvk.cli")          # fvk.cli.main: signals stop raising; one that came already
        if early is not None and hasattr(early, "end_start_up"):
            got = early.end_start_up()
            if got:
                self.caught = got[0]
        return self

    def _handler(self, signum, frame):
        self.caught = signum
        if self.raising:
            self.raising = False            # once: the clean-up that follows is not interrupted again
            raise WriteStopped(signum)

    def raise_from_now(self):
        """From now on a signal raises :class:`WriteStopped` where the code is (a signal that came already: at
        once) instead of waiting for the next synchronisation point: for rank 0's writing, after the final
        checkpoint, where abandoning the work loses nothing."""
        if self.caught:
            raise WriteStopped(self.caught)
        self.raising = True

    def stop_raising(self):
        self.raising = False

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
