"""Stopping criteria for the searches: small callables behind one protocol, combined with :class:`AnyOf`."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol


class StoppingCriterion(Protocol):
    """Called with the number of iterations done; True stops the search."""

    def __call__(self, iteration: int) -> bool: ...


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
    """Stop as soon as any of ``criteria`` does (never, when there is none)."""

    criteria: list[StoppingCriterion] = field(default_factory=list)

    def __call__(self, iteration: int) -> bool:
        return any(c(iteration) for c in self.criteria)
