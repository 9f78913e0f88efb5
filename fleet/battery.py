"""The battery reserve: send a rover home before it cannot get back (cause ``battery``).

Per rover, from its statuses (``battery_remaining_pct``, BATTERY_STATUS / SYS_STATUS) and the
distance it has driven: the energy per metre, measured once it has driven ``measure_after_m``
and used at least 1 %, otherwise the conservative ``default_pct_per_m``; the larger of the two
is used with a ``safety`` factor. The reserve it keeps is the energy to drive back to its start
(the straight line times ``detour``) plus ``reserve_pct``. When what is left reaches that, the
coordinator sends it home (RTL through its bridge, :mod:`fleet.operator`) and it leaves the run
(a loss with cause ``battery``); its unseen work is replanned for the others.

The same model bounds each rover's share of a replan (:meth:`BatteryWatch.shares`,
:func:`plan_within_caps`): a route of ``L`` metres from where it stands ends at most ``L`` from
there, so the way back is at most ``detour * (here-to-start + L)``, and the rover may take
``L <= ((pct - reserve_pct) / per_m - detour * here-to-start) / (1 + detour)`` (its cap). The planner
is given per-rover head starts (:attr:`mtusp.params.PlanParams.head_starts_m`, counted on top of a
route in the objective): a rover whose route came out over its cap gets a head start (its excess more,
at least the others' longest route less its cap, so that balanced it would be within) and the plan is
made again (at most ``passes`` plans), so it takes less and the others more; a rover still over its cap
is sent home (cause ``battery``) rather than given a route beyond its reserve.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from fleet.dropout import Loss
from fleet.variants import Cause

log = logging.getLogger(__name__)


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
    last_pct: float | None = None


@dataclass(frozen=True)
class Share:
    """What a rover's battery allows it of a replan."""

    cap_m: float
    """The longest route it may take and still get back to its start with its reserve."""
    pct: float
    per_m: float
    """The energy per metre used (%/m, with the safety factor)."""

    def why(self, length_m: float) -> str:
        return (f"its share of the replan, {length_m:.1f} m, is beyond what its battery allows ({self.cap_m:.1f} m "
                f"at {self.per_m:.2f} %/m from {self.pct:.0f} %, keeping the way back and the reserve)")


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
            r.last_xy, r.last_pct = xy, float(st.battery_remaining_pct)
            per_m = self._measured(r, float(st.battery_remaining_pct))
            home_m = math.hypot(xy[0] - r.start_xy[0], xy[1] - r.start_xy[1]) * self.config.detour
            need = home_m * per_m + self.config.reserve_pct
            if st.battery_remaining_pct <= need:
                self.sent.add(v)
                out.append((v, f"battery {st.battery_remaining_pct:.0f} % <= reserve {need:.1f} % "
                               f"({home_m:.1f} m home at {per_m:.2f} %/m + {self.config.reserve_pct:.0f} %)"))
        return out

    def shares(self, vehicles) -> dict[str, Share]:
        """Each of ``vehicles`` whose battery is known: its cap on a replan's route (module doc)."""
        cfg, out = self.config, {}
        for v in vehicles:
            r = self._rovers.get(v)
            if not cfg.enabled or v in self.sent or r is None or r.last_pct is None or r.last_xy is None:
                continue
            per_m = self._measured(r, r.last_pct)
            here_m = math.hypot(r.last_xy[0] - r.start_xy[0], r.last_xy[1] - r.start_xy[1])
            cap = ((r.last_pct - cfg.reserve_pct) / per_m - cfg.detour * here_m) / (1.0 + cfg.detour)
            out[v] = Share(max(0.0, cap), r.last_pct, per_m)
        return out

    def find(self, now_ns: int, fleet) -> list[Loss]:
        """The rovers of ``fleet`` (:class:`fleet.detectors.FleetView`) at their reserve now, as losses of
        cause ``battery`` (:class:`fleet.detectors.FailureDetector`): the coordinator sends each home first."""
        statuses = {v: ob.status for v, ob in fleet.observations.items()}
        return [Loss(v, Cause.BATTERY, now_ns, why) for v, why in self.check(statuses)]


def plan_within_caps(plan, vehicles, shares: dict[str, Share], passes: int = 3):
    """Plan (``plan(head_starts) -> PlanOutcome``, head starts a tuple in ``vehicles``' order or None)
    until no rover's route is over its cap, each pass adding a rover's excess to its head start; returns
    the last outcome and the rovers still over their caps (vehicle -> route length)."""
    heads = dict.fromkeys(vehicles, 0.0)
    outcome = plan(None)
    for k in range(passes):
        lengths = {p.id: p.length_m for p in outcome.plan.vehicles}
        over = {v: lengths[v] for v in vehicles if v in shares and lengths.get(v, 0.0) > shares[v].cap_m + 1e-6}
        if not over or k == passes - 1:
            return outcome, over
        rest = max((length for v, length in lengths.items() if v not in over), default=0.0)
        for v, length in over.items():   # its excess more, and at least what balances it with the others' longest
            heads[v] = max(heads[v] + length - shares[v].cap_m, rest - shares[v].cap_m)
        log.info("replan over the battery's caps (%s): again with head starts %s",
                 ", ".join(f"{v} {length:.1f} > {shares[v].cap_m:.1f} m" for v, length in over.items()),
                 {v: round(h, 1) for v, h in heads.items() if h})
        outcome = plan(tuple(heads[v] for v in vehicles))
    return outcome, {}
