"""The mock rover's exception tree.

Every error derives from :class:`MockRoverError` (a ``RuntimeError``), so the
CLI reports it as one line; errors about a bad setting also derive from
``ValueError`` and name the setting.
"""

from __future__ import annotations


class MockRoverError(RuntimeError):
    """Base of every error the mock rover package raises."""


class MockSpecError(MockRoverError, ValueError):
    """A rover specification (or key file) that cannot be simulated; names the field."""


class MockSpawnError(MockRoverError):
    """A rover process that did not come up (exited early, or no ready line in time)."""
