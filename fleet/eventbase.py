"""The base of the coordinator's events (fleet.events): a frozen, keyword-only record with its JSON tag
``kind``, the time it happened, and the variant fields it turns into their members."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar


@dataclass(frozen=True, kw_only=True)
class FleetEvent:
    """The base of every event: its ``kind`` (the JSON tag) and when it happened."""

    kind: ClassVar[str] = ""
    variants: ClassVar[dict[str, type]] = {}
    """Fields that hold a variant of :mod:`fleet.variants`: a string becomes its member, an unknown one
    is a RecordError."""
    time_ns: int = field(default_factory=time.time_ns)

    def __post_init__(self) -> None:
        for name, variant in self.variants.items():
            object.__setattr__(self, name, variant(getattr(self, name)))

    def payload(self) -> dict[str, Any]:
        """The event's own fields (no ``kind``, no ``time_ns``), lists for tuples: the JSON body."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self) if f.name != "time_ns"}

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "time_ns": self.time_ns, **self.payload()}

    def to_json(self) -> bytes:
        return json.dumps(self.to_dict(), separators=(",", ":"), default=str).encode()


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value
