"""The environment of a child process (a bridge, a mock rover, a Zenoh router) of this checkout."""

from __future__ import annotations

import os
from pathlib import Path

_REPO_ROOT = Path(__file__).resolve().parents[1]


def child_env() -> dict[str, str]:
    """The environment for a child process that must import this checkout (and speak MAVLink 2)."""
    env = dict(os.environ)
    path = env.get("PYTHONPATH", "")
    if str(_REPO_ROOT) not in path.split(os.pathsep):
        env["PYTHONPATH"] = str(_REPO_ROOT) + (os.pathsep + path if path else "")
    env.setdefault("MAVLINK20", "1")
    return env
