"""Pictures of plans in the style of the paper's figures: the map, the cover,
the paths; starts as squares, ends as diamonds, surveillance points as dots.
Matplotlib with the Agg backend: no screen needed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mtusp.area import Area
from mtusp.cover import Cover
from mtusp.result import Plan

_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
            "#7f7f7f", "#bcbd22")


def draw(ax, area: Area, plan: Plan | None = None, cover: Cover | None = None, title: str | None = None,
         tracks: dict[str, np.ndarray] | None = None, lost: set[str] | frozenset = frozenset()) -> None:
    """Draw on a matplotlib Axes."""
    import matplotlib.patches as patches

    xmin, xmax, ymin, ymax = area.extent
    ax.imshow(np.where(area.free, 1.0, 0.25), cmap="gray", vmin=0, vmax=1, extent=(xmin, xmax, ymin, ymax),
              interpolation="nearest", origin="upper")
    res = area.resolution
    if cover is not None and len(cover.rects) <= 4000:
        for q in cover.rects:
            x0, y0 = area.cell_center(q.r1, q.c0)
            ax.add_patch(patches.Rectangle((x0 - res / 2, y0 - res / 2), (q.c1 - q.c0 + 1) * res,
                                           (q.r1 - q.r0 + 1) * res, fill=False, lw=0.4, ec="#e0a000",
                                           alpha=0.5))
    if plan is not None:
        for k, v in enumerate(plan.vehicles):
            col = _COLOURS[k % len(_COLOURS)]
            w = v.waypoints
            style = ":" if v.id in lost else "-"
            ax.plot(w[:, 0], w[:, 1], style, color=col, lw=1.4, label=f"{v.id} ({v.length_m:.0f} m)")
            if v.surveillance:
                s = w[list(v.surveillance)]
                ax.plot(s[:, 0], s[:, 1], "o", color=col, ms=3.5)
            ax.plot(w[0, 0], w[0, 1], "s", color=col, ms=8, mec="k")
            ax.plot(w[-1, 0], w[-1, 1], "D", color=col, ms=7, mec="k")
    if tracks:
        for k, (vid, tr) in enumerate(sorted(tracks.items())):
            tr = np.asarray(tr, dtype=float).reshape(-1, 2)
            if len(tr):
                ax.plot(tr[:, 0], tr[:, 1], "-", color="k", lw=0.8, alpha=0.6)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    if title:
        ax.set_title(title, fontsize=10)
    if plan is not None and len(plan.vehicles) <= 12:
        ax.legend(loc="upper right", fontsize=7, framealpha=0.8)


def save_plan_png(path: str | Path, area: Area, plan: Plan | None = None, cover: Cover | None = None,
                  title: str | None = None, tracks: dict[str, np.ndarray] | None = None) -> Path:
    """Write one figure of the plan to a PNG file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, w = area.shape
    aspect = h / w
    fig, ax = plt.subplots(figsize=(8, max(3.0, 8 * aspect)), dpi=110)
    draw(ax, area, plan, cover, title, tracks)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, format="png")
    plt.close(fig)
    return path
