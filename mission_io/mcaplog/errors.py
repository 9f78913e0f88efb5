"""The MCAP log's part of :mod:`mission_io`'s exception tree.

``LogError`` is a :class:`~mission_io.errors.MissionIOError` (so a RuntimeError) and a
ValueError: the CLI reports it as one line. Every error names the file or value that is wrong.
"""

from __future__ import annotations

from mission_io.errors import MissionIOError


class LogError(MissionIOError, ValueError):
    """Base of every error the MCAP logging, reading, recovery and replay code raises."""


class LogClosedError(LogError):
    """A write to a :class:`~mission_io.mcaplog.RunLog` that was already closed."""


class LogArgumentTypeError(LogError, TypeError):
    """An argument of the wrong kind (a planner Area given to ``map`` without a GeoFrame...)."""


class LogReadError(LogError):
    """A log file that cannot be read (not MCAP, no such topic, no summary...)."""


class RecoverError(LogError):
    """A broken log from which nothing can be recovered (not MCAP at all)."""
