"""The objective (eq. 1) and what every search returns.

F = alpha * max_i f_i + (1 - alpha) * sum_i f_i. Solutions compare by the key
(F, sum): with alpha = 1 a move that shortens a route other than the longest
one is still preferred, which the plain objective cannot see.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence


@dataclass(frozen=True)
class SearchResult:
    """The best assignment found: one tuple of set ids per vehicle, in visiting order."""

    routes: tuple[tuple[int, ...], ...]
    costs: tuple[float, ...]
    objective: float
    iterations: int
    evaluations: int
    improvements: int


def weigh(worst: float, total: float, alpha: float) -> float:
    """F (eq. 1) of routes whose longest is ``worst`` and whose lengths sum to ``total`` (metres):
    ``alpha * worst + (1 - alpha) * total``, with alpha 1 and 0 giving ``worst`` and ``total`` alone
    (not plus 0 times the other: 0 * inf is nan). The one statement of the objective: the search's
    compiled kernels call a compiled copy of it (:mod:`mtusp.kernels`).

    Written as two terms each zero at its end rather than three branches: compiled, the branches
    cost the move costing some 8 % (its loops no longer become selects)."""
    return (alpha * worst if alpha != 0.0 else 0.0) + ((1 - alpha) * total if alpha != 1.0 else 0.0)


def objective(costs: Sequence[float], alpha: float) -> tuple[float, float]:
    """The comparison key (F, total length) of routes of lengths ``costs`` (metres)."""
    total = float(sum(costs))
    worst = float(max(costs)) if len(costs) else 0.0
    return weigh(worst, total, alpha), total
