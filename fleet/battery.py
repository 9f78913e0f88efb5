"""The battery reserve: send a rover home before it cannot get back (cause ``battery``).

Per rover, from its statuses (``battery_remaining_pct``, BATTERY_STATUS / SYS_STATUS) and the
distance it has driven: the energy per metre, measured once it has driven ``measure_after_m``
and used at least 1 %, otherwise the conservative ``default_pct_per_m``; the larger of the two
is used with a ``safety`` factor. The reserve it keeps is the energy to drive back to its start
(the straight line times ``detour``) plus ``reserve_pct``. When what is left reaches that, the
coordinator sends it home (RTL through its bridge, :mod:`fleet.operator`) and it leaves the run
(a loss with cause ``battery``); its unseen work is replanned for the others.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from fleet.dropout import Loss
from fleet.variants import Cause


@dataclass(frozen=True, kw_only=True)
class BatteryConfig:
    enabled: bool = True
    reserve_pct: float = 10.0
    default_pct_per_m: float = 0.2
    measure_after_m: float = 10.0
    safety: float = 1.3
    detour: float = 1.5


@dataclass
class _Rover:
    start_xy: tuple[float, float]
    first_pct: float
    driven_m: float = 0.0
    last_xy: tuple[float, float] | None = None


@dataclass
class BatteryWatch:
    config: BatteryConfig = field(default_factory=BatteryConfig)
    _rovers: dict = field(default_factory=dict)
    sent: set = field(default_factory=set)

    def _measured(self, r: _Rover, pct: float) -> float:
        """%/m with the safety factor: measured once it can be, the default before."""
        cfg = self.config
        used = r.first_pct - pct
        known = r.driven_m >= cfg.measure_after_m and used >= 1.0
        return cfg.safety * (used / r.driven_m if known else cfg.default_pct_per_m)

    def check(self, statuses: dict) -> list[tuple[str, str]]:
        """``statuses`` vehicle -> its latest VehicleStatus (alive ones); (vehicle, why) to send home now."""
        out = []
        for v, st in statuses.items():
            if (not self.config.enabled or v in self.sent or st is None or not st.has_position
                    or st.battery_remaining_pct is None):
                continue
            xy = (float(st.x_m), float(st.y_m))
            r = self._rovers.setdefault(v, _Rover(start_xy=xy, first_pct=float(st.battery_remaining_pct)))
            if r.last_xy is not None:
                r.driven_m += math.hypot(xy[0] - r.last_xy[0], xy[1] - r.last_xy[1])
            r.last_xy = xy
            per_m = self._measured(r, float(st.battery_remaining_pct))
            home_m = math.hypot(xy[0] - r.start_xy[0], xy[1] - r.start_xy[1]) * self.config.detour
            need = home_m * per_m + self.config.reserve_pct
            if st.battery_remaining_pct <= need:
                self.sent.add(v)
                out.append((v, f"battery {st.battery_remaining_pct:.0f} % <= reserve {need:.1f} % "
                               f"({home_m:.1f} m home at {per_m:.2f} %/m + {self.config.reserve_pct:.0f} %)"))
        return out

    def find(self, now_ns: int, fleet) -> list[Loss]:
        """The rovers of ``fleet`` (:class:`fleet.detectors.FleetView`) at their reserve now, as losses of
        cause ``battery`` (:class:`fleet.detectors.FailureDetector`): the coordinator sends each home first."""
        statuses = {v: ob.status for v, ob in fleet.observations.items()}
        return [Loss(v, Cause.BATTERY, now_ns, why) for v, why in self.check(statuses)]
