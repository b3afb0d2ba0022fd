"""Real processes in tests: wait for a state the process reports, never for a time."""

import time


def wait_for_line(proc, text, timeout=120.0):
    """Read ``proc``'s stderr (a text pipe) until a line holding ``text``; returns what was read.  Fails if the
    process ends first, or nothing matching came within ``timeout`` seconds (a hang, not a slow machine)."""
    t0 = time.monotonic()
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if text in line:
            return "".join(seen)
        assert time.monotonic() - t0 < timeout, f"no line with {text!r} in {timeout} s: " + "".join(seen)
    raise AssertionError(f"the process ended before a line with {text!r}: " + "".join(seen))
