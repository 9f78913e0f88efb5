"""Reading a JSON file the user names: one :class:`MissionFileError` line naming the file otherwise."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mission_io.errors import MissionFileError

__all__ = ["read_json"]


def read_json(path: str | Path, what: str = "") -> Any:
    """The JSON document at ``path``; ``what`` ("keep-out file") names the file in the error."""
    name = f"{what} {path}" if what else str(path)
    try:
        return json.loads(Path(path).read_text())
    except OSError as exc:
        raise MissionFileError(f"cannot read {name}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{name} is not JSON ({exc.msg} at line {exc.lineno})") from None
