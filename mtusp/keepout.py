"""Keep-out zones burnt into the planning grid.

A cell is blocked when its centre lies in an exclusion zone, outside an inclusion zone, or
closer than ``margin_m`` plus half a cell to a zone's boundary (the cell's square reaches half a
cell closer, as :func:`mtusp.maps.inflate` counts it). The margin is the robot's radius plus the
clearance its paths keep, so a rover on a free cell keeps its body off the fence.
"""

from __future__ import annotations

import logging

import numpy as np

from mtusp.area import Area
from mtusp.zones import KeepOut, KeepOutError

__all__ = ["burn_keep_out", "blocked_by_keep_out"]

log = logging.getLogger(__name__)


def blocked_by_keep_out(area: Area, keep_out: KeepOut, margin_m: float = 0.0) -> np.ndarray:
    """The cells (H x W, True = blocked) the zones take away, free or not."""
    if margin_m < 0:
        raise KeepOutError(f"keep-out margin {margin_m:g} m must not be negative")
    rows, cols = np.indices(area.shape)
    x, y = area.cell_center(rows, cols)
    return ~keep_out.allowed(x, y, margin_m + 0.5 * area.resolution)


def burn_keep_out(area: Area, keep_out: KeepOut | None, margin_m: float = 0.0) -> Area:
    """``area`` with the keep-out zones (and ``margin_m`` around them) made obstacles."""
    if not keep_out:
        return area
    blocked = blocked_by_keep_out(area, keep_out, margin_m)
    free = area.free & ~blocked
    if not free.any():
        raise KeepOutError("the keep-out zones leave no free cell on the map")
    log.info("keep-out: %d zone(s) block %d of %d free cells (margin %.2f m)", len(keep_out.zones),
             int((area.free & blocked).sum()), int(area.free.sum()), margin_m)
    return area.with_free(free)
