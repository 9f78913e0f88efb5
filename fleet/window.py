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

For ArduPilot rovers, skid-steered and car-like. Every item the rover receives in AUTO restarts
the command it drives to ("Auto mission changed, restarted command"), from its stopping point.
A skid rover drives that as a straight line to the same waypoint. A car under way does too on
its dense curved path, but a car that has only just started, slow and still turning onto its
first legs, loops off its track: on the SITL car, uploads on top of a 6-item window put 6 % of
its positions inside obstacles in 8 runs of 19 (docs/sitl.md), and the rest sent at once after
the start made it loop round its first waypoints. So a car's rest goes up once it has reached
:data:`CAR_UNDER_WAY` waypoints (:func:`rest_after`), and its window is longer by the time that
takes; then the SITL car, restarted 48 times, kept its track (1.05 x the planned length, no
position in an obstacle: tests/sitl/test_drive_sitl.py). A rover of unknown steering gets its
whole mission before it starts. PX4 restarts a changed mission from its start, so PX4 rovers get
the whole mission too.
"""

from __future__ import annotations

import math

from mtusp.variants import Steering

__all__ = ["first_items", "rest_after", "ITEM_S", "MIN_ITEMS", "MARGIN", "SLACK_S", "ASSUMED_SPEED_M_S",
           "CAR_UNDER_WAY"]

ITEM_S = 0.02            # simulated seconds per item asked for (ArduPilot SITL, SPEEDUP 1)
MIN_ITEMS = 8            # never fewer (a window of one or two legs saves nothing worth the risk)
MARGIN = 3.0             # driving time of the window over the time the rest takes
SLACK_S = 2.0
ASSUMED_SPEED_M_S = 5.0  # ArduPilot Rover's WP_SPEED default: when the plans' speed is not known
CAR_UNDER_WAY = 4        # a car's rest goes up once it has reached this waypoint of its mission


def rest_after(steering: str | None) -> int:
    """The plan waypoint the rover must have reached before the rest of its mission goes up (-1: at once)."""
    return CAR_UNDER_WAY if steering == Steering.CAR else -1


def first_items(n_items: int, seq_to_waypoint: dict[int, int], waypoints_xy, *, flavour: str,
                steering: str | None, speed_m_s: float | None) -> int:
    """How many items (from seq 0) to upload before the start; ``n_items`` when all go up first.

    ``seq_to_waypoint`` maps a mission item to the plan waypoint it drives to
    (:func:`fleet.bridgemissions.waypoint_map`); ``waypoints_xy`` are the plan's waypoints in metres.
    """
    from mission_io.autopilot import autopilot_for

    if (not autopilot_for(flavour).writes_in_place or steering not in (Steering.SKID, Steering.CAR)
            or n_items < 2 * MIN_ITEMS):
        return n_items
    speed = speed_m_s if speed_m_s and math.isfinite(speed_m_s) and speed_m_s > 0 else ASSUMED_SPEED_M_S
    pts = [tuple(map(float, p)) for p in waypoints_xy]
    along = [0.0]  # distance driven from waypoint 0 to waypoint k
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        along.append(along[-1] + math.hypot(x1 - x0, y1 - y0))
    need_s = MARGIN * 2.0 * ITEM_S * n_items + SLACK_S   # the whole mission again, then its read-back
    wait = rest_after(steering)
    if wait > 0:     # a car drives to its waypoint CAR_UNDER_WAY before the rest begins
        need_s += along[min(wait, len(along) - 1)] / speed
    last_wp = -1
    for k in range(1, n_items + 1):          # items 0..k-1 go up first
        wp = seq_to_waypoint.get(k - 1)
        if wp is not None:
            last_wp = max(last_wp, wp)
        if k >= MIN_ITEMS and last_wp >= 1 and along[last_wp] / speed >= need_s:
            return k if k < n_items - 1 else n_items
    return n_items
