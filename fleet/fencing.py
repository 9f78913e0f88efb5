"""The bridge's side of the run's fence: an assignment with keep-out zones puts them on the autopilot
as its fence and the rover's start as its rally point (:func:`mission_io.fence.apply_fence`), once
per run and again only when the zones or the action change; before the mission starts."""

from __future__ import annotations

import logging

log = logging.getLogger(__name__)


class FenceKeeper:
    """What this bridge has put up: (zones, action) and the rally point (the first start it was given)."""

    def __init__(self) -> None:
        self._key: tuple | None = None
        self.rally_m: tuple[float, float] | None = None
        self.summary = ""
        self._changes: list = []

    def take_changes(self) -> list:
        """The parameters its fences changed since last asked (``mission_io.paramchange.ParamChange``: for
        the coordinator's parameter record, as the navigation settings')."""
        out, self._changes = self._changes, []
        return out

    def ensure(self, link, sysid: int, assignment, frame, *, vehicle: str, timeout_s: float) -> str:
        """Up to date with ``assignment`` (``keep_out``, ``fence``); what was done ('' when nothing)."""
        from mission_io.fence import FenceAction, apply_fence
        from mtusp.zones import KeepOut

        if not assignment.keep_out or assignment.fence == "off":
            return ""
        if self.rally_m is None:
            self.rally_m = tuple(assignment.waypoints_xy[0])
        key = (repr(assignment.keep_out), assignment.fence)
        if key == self._key:
            return ""
        result = apply_fence(link, sysid, KeepOut.from_json(list(assignment.keep_out)), [self.rally_m], frame,
                             FenceAction(assignment.fence), vehicle=vehicle, timeout_s=timeout_s, retries=3)
        self._key = key
        self._changes += list(result.changes)
        self.summary = result.summary()
        log.info("%s", self.summary)
        return self.summary
