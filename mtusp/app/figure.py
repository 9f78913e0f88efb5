"""The demo's picture: planned routes and driven tracks before and after the first replan."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _draw_area(ax, area, seen=None) -> None:
    x0, x1, y0, y1 = area.extent
    img = np.where(area.free, 1.0, 0.15)
    if seen is not None:
        img = np.where(area.free & ~seen, 0.75, img)
    ax.imshow(img, cmap="gray", vmin=0, vmax=1, extent=(x0, x1, y0, y1), origin="upper",
              interpolation="nearest")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")


def save_run_png(path: str | Path, area, result, title: str = "") -> Path:
    """Two panels: initial plan with the tracks driven up to the replan, then the replanned
    routes with the tracks after it (one panel if there was no replan)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ids = sorted({v.id for p in result.plans for v in p.plan.vehicles} | set(result.tracks))
    colour = {v: colours[i % len(colours)] for i, v in enumerate(ids)}
    replan = result.replans[0] if result.replans else None
    panels = [(result.plans[0], 0, replan.track_index if replan else None, "before the dropout" if replan else "run")]
    if replan:
        after_plan = next(p for p in result.plans if p.version == replan.version)
        panels.append((after_plan, replan.track_index, None, f"after: replan v{replan.version} "
                       f"(lost {', '.join(replan.lost) or '-'})"))
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 6.5), squeeze=False)
    for ax, (rec, start, stop, label) in zip(axes[0], panels):
        _draw_area(ax, area, result.seen if stop is None else None)
        for veh in rec.plan.vehicles:
            w = np.asarray(veh.waypoints, dtype=float).reshape(-1, 2)
            ax.plot(w[:, 0], w[:, 1], "--", color=colour[veh.id], lw=1, alpha=0.8)
            ax.plot(w[0, 0], w[0, 1], "o", color=colour[veh.id], ms=6)
        for v, t in result.tracks.items():
            a = start.get(v, 0) if isinstance(start, dict) else 0
            b = stop.get(v, len(t)) if isinstance(stop, dict) else len(t)
            seg = t[max(0, a - 1):b]
            if len(seg):
                ax.plot(seg[:, 0], seg[:, 1], "-", color=colour[v], lw=2.2, label=v)
                lost = any(l.vehicle == v for l in result.losses)
                if lost and stop is None:
                    ax.plot(t[-1, 0], t[-1, 1], "x", color=colour[v], ms=12, mew=3)
        ax.set_title(f"plan v{rec.version}, {label}")
        ax.legend(loc="upper right", fontsize=8)
    axes[0][0].set_ylabel("y (m, north)")
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0, 1, 0.97) if title else None)
    path = Path(path)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
    return path
