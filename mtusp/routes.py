"""The route graph (eq. 2): for a given order of sets, the exact shortest path
from a vehicle's start through at least one node of each set, in order, to
its finish.

The graph is layered (start, the nodes of each set, finish), so the shortest
path is a dynamic programme over the layers. A route keeps its forward
vectors ``F[k]`` (least cost from the start to each node of layer k) and
backward vectors ``B[k]`` (least cost from each node of layer k to the end),
so the cost of a route with layers ``a..b-1`` replaced by other sets (a
removal, insertion, exchange or reversal) is exact and costs only the
replaced part.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mtusp.distances import DistanceOracle


@dataclass
class RouteState:
    """One vehicle's ordered sets with its DP vectors (mutable working state of the search)."""

    vehicle: int
    seq: list[int]
    F: list[np.ndarray] = field(default_factory=list)
    B: list[np.ndarray] = field(default_factory=list)
    cost: float = 0.0


class RouteGraph:
    """Evaluates routes through sets for each vehicle over a :class:`DistanceOracle`."""

    def __init__(self, oracle: DistanceOracle, set_nodes: tuple[np.ndarray, ...], starts: list[int],
                 finishes: list[int] | None) -> None:
        self.oracle = oracle
        self.set_nodes = set_nodes
        self.starts = [np.array([s], dtype=np.int64) for s in starts]
        self.finishes = None if finishes is None else [np.array([f], dtype=np.int64) for f in finishes]
        self.evaluations = 0

    def _nodes(self, vehicle: int, seq: list[int], k: int) -> np.ndarray:
        return self.starts[vehicle] if k == 0 else self.set_nodes[seq[k - 1]]

    def _step(self, dp: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return (dp[:, None] + self.oracle.block(p, q)).min(axis=0)

    def _tail(self, vehicle: int, p: np.ndarray) -> np.ndarray:
        if self.finishes is None:
            return np.zeros(len(p))
        return self.oracle.block(p, self.finishes[vehicle])[:, 0].astype(float)

    def build(self, vehicle: int, seq: list[int]) -> RouteState:
        """A route with its forward and backward vectors."""
        L = len(seq)
        F = [np.zeros(1)]
        for k in range(1, L + 1):
            F.append(self._step(F[-1], self._nodes(vehicle, seq, k - 1), self._nodes(vehicle, seq, k)))
        B = [np.zeros(0)] * (L + 1)
        B[L] = self._tail(vehicle, self._nodes(vehicle, seq, L))
        for k in range(L - 1, -1, -1):
            p, q = self._nodes(vehicle, seq, k), self._nodes(vehicle, seq, k + 1)
            B[k] = (self.oracle.block(p, q) + B[k + 1][None, :]).min(axis=1)
        self.evaluations += 1
        return RouteState(vehicle, list(seq), F, B, float(B[0][0]))

    def cost(self, vehicle: int, seq: list[int]) -> float:
        """The exact cost of a route, without keeping its vectors."""
        dp = np.zeros(1)
        p = self.starts[vehicle]
        for x in seq:
            q = self.set_nodes[x]
            dp = self._step(dp, p, q)
            p = q
        self.evaluations += 1
        return float((dp + self._tail(vehicle, p)).min())

    def splice(self, route: RouteState, a: int, b: int, chain: list[int]) -> float:
        """Cost of ``route`` with layers a..b-1 (1-based set positions) replaced by ``chain``.

        ``a == b`` inserts ``chain`` before position a; ``b`` may be ``len + 1``
        (replace up to the end).
        """
        L = len(route.seq)
        dp = route.F[a - 1]
        p = self._nodes(route.vehicle, route.seq, a - 1)
        for x in chain:
            q = self.set_nodes[x]
            dp = self._step(dp, p, q)
            p = q
        self.evaluations += 1
        if b <= L:
            q = self._nodes(route.vehicle, route.seq, b)
            dp = self._step(dp, p, q)
            return float((dp + route.B[b]).min())
        return float((dp + self._tail(route.vehicle, p)).min())

    def choose(self, vehicle: int, seq: list[int]) -> list[int]:
        """The nodes the shortest path uses: one per set, in order (back-tracked DP)."""
        if not seq:
            return []
        layers = [self._nodes(vehicle, seq, k) for k in range(len(seq) + 1)]
        F = [np.zeros(1)]
        arg = [np.zeros(1, dtype=np.int64)]
        for k in range(1, len(layers)):
            tot = F[-1][:, None] + self.oracle.block(layers[k - 1], layers[k])
            arg.append(tot.argmin(axis=0))
            F.append(tot.min(axis=0))
        last = int((F[-1] + self._tail(vehicle, layers[-1])).argmin())
        picks = [last]
        for k in range(len(layers) - 1, 1, -1):
            picks.append(int(arg[k][picks[-1]]))
        picks.reverse()
        return [int(layers[k + 1][i]) for k, i in enumerate(picks)]
