"""The MCAP log's exception tree: every error names the file or value that is wrong."""

from __future__ import annotations


class LogError(ValueError):
    """Base of every error the MCAP logging, reading and recovery code raises."""


class LogClosedError(LogError):
    """A write to a :class:`~mission_io.mcaplog.RunLog` that was already closed."""


class LogReadError(LogError):
    """A log file that cannot be read (missing, not MCAP, no summary...)."""


class RecoverError(LogError):
    """A broken log from which nothing can be recovered (not MCAP at all)."""
