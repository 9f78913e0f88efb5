"""Pictures of plans in the style of the paper's figures: the map, what each vehicle sees,
the paths; starts as squares, ends as diamonds, surveillance points as dots, with a key.
Matplotlib with the Agg backend: no screen needed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mtusp.area import Area
from mtusp.cover import Cover
from mtusp.document import Plan

COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22")
MAX_SHADED_CELLS = 1_500_000  # above this, the per-vehicle view shading is skipped (time)


def known_extent(area: Area, margin_cells: int = 2) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of the free cells with a small margin: a ROS map's unknown
    surroundings (blocked for the planner) are cropped away."""
    rows = np.flatnonzero(area.free.any(axis=1))
    cols = np.flatnonzero(area.free.any(axis=0))
    if not len(rows):
        return area.extent
    h, w = area.shape
    r0, r1 = max(rows[0] - margin_cells, 0), min(rows[-1] + margin_cells, h - 1)
    c0, c1 = max(cols[0] - margin_cells, 0), min(cols[-1] + margin_cells, w - 1)
    res = area.resolution
    x_lo, _ = area.cell_center(r1, c0)
    x_hi, _ = area.cell_center(r0, c1)
    _, y_lo = area.cell_center(r1, c0)
    _, y_hi = area.cell_center(r0, c0)
    return (float(x_lo - res / 2), float(x_hi + res / 2), float(y_lo - res / 2), float(y_hi + res / 2))


def draw_map(ax, area: Area, shade: np.ndarray | None = None) -> None:
    """The occupancy grid (free white, blocked dark); ``shade`` an RGBA image over the free cells."""
    xmin, xmax, ymin, ymax = area.extent
    ax.imshow(np.where(area.free, 1.0, 0.25), cmap="gray", vmin=0, vmax=1, extent=(xmin, xmax, ymin, ymax),
              interpolation="nearest", origin="upper")
    if shade is not None:
        ax.imshow(shade, extent=(xmin, xmax, ymin, ymax), interpolation="nearest", origin="upper")
    x0, x1, y0, y1 = known_extent(area)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")


def view_shading(area: Area, plan: Plan, alpha: float = 0.28) -> np.ndarray | None:
    """An RGBA image: each free cell tinted with the colour of the (first) vehicle whose
    surveillance points see it. Stands in for the cover's many overlapping rectangles."""
    from matplotlib.colors import to_rgba

    from mtusp.visibility import seen_mask

    if area.free.size > MAX_SHADED_CELLS:
        return None
    img = np.zeros(area.shape + (4,))
    done = np.zeros(area.shape, dtype=bool)
    for k, v in enumerate(plan.vehicles):
        pts = v.waypoints[list(v.surveillance)] if v.surveillance else v.waypoints[:1]
        seen = seen_mask(area, pts, plan.sensor_range_m) & ~done
        img[seen] = to_rgba(COLOURS[k % len(COLOURS)], alpha)
        done |= seen
    return img


def key_handles(*, planned_dashed: bool = False, driven: bool = False, lost: bool = False) -> list:
    """Legend entries for the markers and line styles (black: they mean the same for every vehicle)."""
    from matplotlib.lines import Line2D

    out = [Line2D([], [], marker="s", ls="", color="0.4", mec="k", ms=7, label="start"),
           Line2D([], [], marker="D", ls="", color="0.4", mec="k", ms=6, label="end"),
           Line2D([], [], marker="o", ls="", color="0.4", ms=4, label="surveillance point")]
    if planned_dashed:
        out.append(Line2D([], [], ls="--", color="0.3", lw=1, label="planned"))
    if driven:
        out.append(Line2D([], [], ls="-", color="0.3", lw=2.2, label="driven"))
    if lost:
        out.append(Line2D([], [], marker="x", ls="", color="0.2", ms=9, mew=2.5, label="lost"))
    return out


def draw_routes(ax, plan: Plan, colour_of, style: str = "-", lw: float = 1.4, labels: bool = True) -> None:
    for v in plan.vehicles:
        col = colour_of(v.id)
        w = v.waypoints
        ax.plot(w[:, 0], w[:, 1], style, color=col, lw=lw,
                label=f"{v.id} ({v.length_m:.0f} m)" if labels else None)
        if v.surveillance:
            s = w[list(v.surveillance)]
            ax.plot(s[:, 0], s[:, 1], "o", color=col, ms=3.5)
        ax.plot(w[0, 0], w[0, 1], "s", color=col, ms=8, mec="k")
        ax.plot(w[-1, 0], w[-1, 1], "D", color=col, ms=7, mec="k")


FAULT = "#ff0000"   # pure red: no vehicle's colour


def draw_faults(ax, faults) -> list:
    """Where the plan fails its check (:class:`mtusp.faults.PlanFaults`), in red; the key's entries."""
    from matplotlib.colors import to_rgba
    from matplotlib.lines import Line2D

    keys = []
    if faults.unseen is not None and faults.unseen.any():
        img = np.zeros(faults.unseen.shape + (4,))
        img[faults.unseen] = to_rgba(FAULT, 0.55)
        ax.imshow(img, extent=faults.unseen_extent, interpolation="nearest", origin="upper", zorder=3)
        keys.append(Line2D([], [], marker="s", ls="", color=FAULT, alpha=0.55, ms=7,
                           label=f"unseen: {int(faults.unseen.sum())} cells no waypoint sees"))
    for (a, b) in faults.undrivable:
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color=FAULT, lw=3.5, zorder=5)
    if faults.undrivable:
        keys.append(Line2D([], [], ls="-", color=FAULT, lw=3.5,
                           label=f"not drivable by this car: {len(faults.undrivable)} legs"))
    for (a, b) in faults.blocked:
        ax.plot([a[0], b[0]], [a[1], b[1]], ":", color=FAULT, lw=2.5, zorder=5)
    if faults.blocked:
        keys.append(Line2D([], [], ls=":", color=FAULT, lw=2.5,
                           label=f"through an obstacle: {len(faults.blocked)} legs"))
    if faults.sharp_turns:
        pts = np.asarray(faults.sharp_turns, dtype=float)
        ax.plot(pts[:, 0], pts[:, 1], "x", color=FAULT, ms=9, mew=2.5, zorder=6)
        keys.append(Line2D([], [], marker="x", ls="", color=FAULT, ms=9, mew=2.5,
                           label=f"turn too sharp: {len(pts)} (tightest radius {faults.tightest_radius_m:.2f} m)"))
    return keys


def draw(ax, area: Area, plan: Plan | None = None, cover: Cover | None = None, title: str | None = None,
         tracks: dict[str, np.ndarray] | None = None, lost: set[str] | frozenset = frozenset(),
         faults=None) -> None:
    """Draw one plan on a matplotlib Axes, with its key outside the map (right); ``faults``
    (:class:`mtusp.faults.PlanFaults`) in red, each with its reason in the key."""
    ids = [v.id for v in plan.vehicles] if plan is not None else []
    colour = {vid: COLOURS[k % len(COLOURS)] for k, vid in enumerate(ids)}
    draw_map(ax, area, view_shading(area, plan) if plan is not None else None)
    if plan is not None:
        draw_routes(ax, plan, colour.__getitem__)
    if tracks:
        for vid, tr in sorted(tracks.items()):
            tr = np.asarray(tr, dtype=float).reshape(-1, 2)
            if len(tr):
                ax.plot(tr[:, 0], tr[:, 1], "-", color="k", lw=0.8, alpha=0.6)
    fault_keys = draw_faults(ax, faults) if faults is not None else []
    if title:
        ax.set_title(title, fontsize=10)
    if plan is not None:
        handles, _ = ax.get_legend_handles_labels()
        handles = handles[:12] + key_handles() + fault_keys
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False,
                  title="tinted: cells each vehicle sees", title_fontsize=7)


def save_plan_png(path: str | Path, area: Area, plan: Plan | None = None, cover: Cover | None = None,
                  title: str | None = None, tracks: dict[str, np.ndarray] | None = None, fmt: str = "png",
                  faults=None) -> Path:
    """Write one figure of the plan to a picture file (``fmt``: png, pdf or svg); ``faults`` in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x0, x1, y0, y1 = known_extent(area)
    aspect = (y1 - y0) / max(x1 - x0, 1e-9)
    fig, ax = plt.subplots(figsize=(9.5, max(3.5, 7 * aspect)), dpi=110)
    draw(ax, area, plan, cover, title, tracks, faults=faults)
    path = Path(path)
    fig.savefig(path, format=fmt, bbox_inches="tight")
    plt.close(fig)
    return path
