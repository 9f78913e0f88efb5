"""When this process started, on the ``time.monotonic()`` clock: where a command's budget begins.

``mtusp plan --seconds T`` bounds the whole command, the interpreter's start, the imports and
reading the map included, so its budget starts with the process, not with the plan call.
"""

from __future__ import annotations

import os
import time


def process_started() -> float:
    """``time.monotonic()`` at this process's start (Linux: from ``/proc/self/stat``, to a clock
    tick); now where that cannot be read."""
    now = time.monotonic()
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()  # after the command name, which may hold spaces
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - int(fields[19]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return now
    return now - age if 0.0 <= age < 3600.0 else now  # beyond: not this command's start
