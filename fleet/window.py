"""How much of a long mission goes up before the rover starts: the first window.

A replan must reach the survivors fast, and a mission upload is slow: ArduPilot asks for
one item per GCS loop, about 20 ms an item (ArduPilot Rover SITL at SPEEDUP 1), and the
read-back that verifies it costs about as much again. At that pace a 189-item mission
needs about 4 s of upload alone. So the bridge uploads (and verifies) the first items, starts the rover on them,
and uploads the whole mission again while the rover drives: ArduPilot stores a mission in
place, item by item, so the rover's mission is always a prefix of the new one and grows
under it. The first window is as short as it can be while the rover cannot reach its end
before the rest is in: its driving time is at least ``MARGIN`` times the time the rest
needs, plus ``SLACK_S``.

Only for ArduPilot and skid steering. Every item the rover receives in AUTO restarts the
command it drives to ("Auto mission changed, restarted command"), from its stopping point.
A skid rover drives that as a straight line to the same waypoint. On a car SITL rover,
the same restarts pulled the dense curved path off its track in 8 runs of 19: 6 % of its
positions were inside obstacles (docs/sitl.md). A car (or a rover of
unknown steering) gets its whole mission before it starts. PX4 restarts a changed mission
from its start, so PX4 rovers get the whole mission too.
"""

from __future__ import annotations

import math

__all__ = ["first_items", "ITEM_S", "MIN_ITEMS", "MARGIN", "SLACK_S", "ASSUMED_SPEED_M_S"]

ITEM_S = 0.02            # simulated seconds per item asked for (ArduPilot SITL, SPEEDUP 1)
MIN_ITEMS = 8            # never fewer (a window of one or two legs saves nothing worth the risk)
MARGIN = 3.0             # driving time of the window over the time the rest takes
SLACK_S = 2.0
ASSUMED_SPEED_M_S = 5.0  # ArduPilot Rover's WP_SPEED default: when the plans' speed is not known


def first_items(n_items: int, seq_to_waypoint: dict[int, int], waypoints_xy, *, flavour: str,
                steering: str | None, speed_m_s: float | None) -> int:
    """How many items (from seq 0) to upload before the start; ``n_items`` when all go up first.

    ``seq_to_waypoint`` maps a mission item to the plan waypoint it drives to
    (:func:`fleet.bridge.waypoint_map`); ``waypoints_xy`` are the plan's waypoints in metres.
    """
    if flavour != "ardupilot" or steering != "skid" or n_items < 2 * MIN_ITEMS:
        return n_items
    speed = speed_m_s if speed_m_s and math.isfinite(speed_m_s) and speed_m_s > 0 else ASSUMED_SPEED_M_S
    pts = [tuple(map(float, p)) for p in waypoints_xy]
    along = [0.0]  # distance driven from waypoint 0 to waypoint k
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        along.append(along[-1] + math.hypot(x1 - x0, y1 - y0))
    need_s = MARGIN * 2.0 * ITEM_S * n_items + SLACK_S   # the whole mission again, then its read-back
    last_wp = -1
    for k in range(1, n_items + 1):          # items 0..k-1 go up first
        wp = seq_to_waypoint.get(k - 1)
        if wp is not None:
            last_wp = max(last_wp, wp)
        if k >= MIN_ITEMS and last_wp >= 1 and along[last_wp] / speed >= need_s:
            return k if k < n_items - 1 else n_items
    return n_items
