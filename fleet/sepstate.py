"""The records of live separation (:mod:`fleet.livesep`): the :class:`Snapshot` of each vehicle the
coordinator hands the keeper, the keeper's state between its checks, and the run's
:class:`SeparationSummary`."""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass, field

from fleet.records import Assignment, VehicleStatus


@dataclass(frozen=True)
class Snapshot:
    """One vehicle as the loop sees it: its latest status, its assignment, lost or not, its track."""

    vehicle: str
    status: VehicleStatus | None
    assignment: Assignment | None
    lost: bool = False
    track: tuple = ()     # where it drove, oldest first (map frame)


@dataclass(frozen=True, kw_only=True)
class SeparationSummary:
    """What live separation saw and did in a run (for the run's summary)."""

    least_gap_m: float | None = None
    least_pair: tuple[str, ...] = ()
    held_s: float = 0.0       # wall seconds, every hold summed
    holds: int = 0
    deadlocks: int = 0

    def line(self) -> str:
        gap = ("-" if self.least_gap_m is None else
               f"{self.least_gap_m:.2f} m ({'-'.join(self.least_pair)})")
        return (f"live separation: held {self.held_s:.1f} s in total ({self.holds} holds), {self.deadlocks} "
                f"deadlock{'s' if self.deadlocks != 1 else ''} broken; least body gap seen live {gap}")

    def to_json(self) -> dict:
        return {"least_gap_m": self.least_gap_m, "least_pair": list(self.least_pair), "held_s": self.held_s,
                "holds": self.holds, "deadlocks": self.deadlocks}


@dataclass
class Hold:
    """A rover held since ``since_ns`` (monotonic) for ``blocker`` (None: not for a rover)."""

    since_ns: int
    blocker: str | None
    confirmed: bool = False   # the bridge's status said held since
    taken_wall_ns: int = 0    # wall clock (as statuses' time_ns) when the keeper took the hold as done
    version: int | None = None   # held before the start of this plan version (only its statuses confirm it)


@dataclass(frozen=True)
class BackOffStop:
    """A backed-off rover waits at waypoint ``index`` of plan ``version`` until ``other`` has passed:
    its corridor (``corridor_s`` ahead) keeps ``clear_m`` from the way back (``way_back``)."""

    version: int
    index: int
    other: str
    way_back: tuple
    clear_m: float


@dataclass
class KeeperState:
    """What the keeper remembers between its checks (under its lock)."""

    held: dict[str, Hold] = field(default_factory=dict)
    priority: dict[str, tuple] = field(default_factory=dict)
    legs: dict[str, tuple] = field(default_factory=dict)   # vehicle -> its route's leg speeds (timed plans)
    reached: dict[str, tuple[int, int, int]] = field(default_factory=dict)  # vehicle -> (version, waypoint, when)
    demoted: set[str] = field(default_factory=set)
    stop_at: dict[str, "BackOffStop"] = field(default_factory=dict)
    stuck_since: dict[tuple[str, ...], int] = field(default_factory=dict)
    retry_ns: dict[str, int] = field(default_factory=dict)
    starting: dict[str, tuple[int, float, float]] = field(default_factory=dict)   # let go: (when, x, y) until seen moving
    where: dict[str, tuple[float, float]] = field(default_factory=dict)   # where each rover was last seen
    skipped: dict[str, tuple[int, int]] = field(default_factory=dict)   # vehicle -> (version, waypoint it skipped to)
    unsure: set[str] = field(default_factory=set)   # a hold sent whose answer was lost: it may hold the rover

    def let_go(self, v: str, now_ns: int) -> None:
        """``v``'s resume was answered: it starts from where it was last seen, some time from now."""
        self.starting[v] = (now_ns, *self.where.get(v, (math.nan, math.nan)))

    def still_starting(self, v: str, st: VehicleStatus, now_ns: int) -> bool:
        """Whether ``v`` (its status ``st``) was let go and is not yet seen moving (0.2 m from where it
        stood, or at 0.2 m/s; at most 5 wall seconds)."""
        self.where[v] = (float(st.x_m), float(st.y_m))
        since = self.starting.get(v)
        if since is None:
            return False
        moved = math.hypot(st.x_m - since[1], st.y_m - since[2]) > 0.2 or (st.ground_speed_m_s or 0.0) > 0.2
        if moved or now_ns - since[0] > 5e9:
            del self.starting[v]
            return False
        return True


class CommandLag:
    """How long a hold or resume takes to act (from the check that decides it to the bridge's answer),
    wall seconds: the longest measured in the last ``memory_s`` (a loaded machine's bridges answer
    late), at least ``floor_s``."""

    def __init__(self, floor_s: float, memory_s: float) -> None:
        self.floor_s, self.memory_s = float(floor_s), float(memory_s)
        self._seen: deque[tuple[int, float]] = deque()   # (answered, took) per command
        self._lock = threading.Lock()

    def seen(self, decided_ns: int, answered_ns: int) -> None:
        with self._lock:
            self._seen.append((answered_ns, (answered_ns - decided_ns) / 1e9))

    def s(self, now_ns: int) -> float:
        with self._lock:
            while self._seen and now_ns - self._seen[0][0] > self.memory_s * 1e9:
                self._seen.popleft()
            return max([self.floor_s] + [took for _, took in self._seen])
