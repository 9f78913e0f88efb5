"""Stopping criteria for the search: small callables, combined with ``any_of``."""

from __future__ import annotations

import time
from dataclasses import dataclass, field


@dataclass
class Deadline:
    """Stop once ``time.monotonic()`` passes ``at``."""

    at: float

    def __call__(self, iteration: int) -> bool:
        return time.monotonic() >= self.at


@dataclass
class MaxIterations:
    """Stop after ``limit`` iterations."""

    limit: int

    def __call__(self, iteration: int) -> bool:
        return iteration >= self.limit


@dataclass
class AnyOf:
    criteria: list = field(default_factory=list)

    def __call__(self, iteration: int) -> bool:
        return any(c(iteration) for c in self.criteria)
