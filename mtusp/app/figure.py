"""The picture of a run: one panel per plan version, with its routes (dashed) and the tracks
driven while it was in force (solid); lost rovers end in a cross; cells never seen are grey."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mtusp.app.plot import COLOURS, draw_map, key_handles


def _segments(result) -> list[tuple[object, dict, dict | None]]:
    """(plan record, track start per vehicle, track stop per vehicle or None) for every plan version."""
    plans = sorted(result.plans, key=lambda p: p.version)
    begins = {1: {}}
    for rp in result.replans:
        begins[rp.version] = dict(rp.track_index)
    out = []
    for i, rec in enumerate(plans):
        start = begins.get(rec.version, {})
        stop = begins.get(plans[i + 1].version) if i + 1 < len(plans) else None
        out.append((rec, start, stop))
    return out


def _label(rec, result) -> str:
    rp = next((r for r in result.replans if r.version == rec.version), None)
    if rp is None:
        return f"plan v{rec.version} ({rec.reason})"
    why = f"lost {', '.join(rp.lost)}" if rp.lost else rec.reason
    return f"plan v{rec.version} ({why})"


def save_run_png(path: str | Path, area, result, title: str = "") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ids = sorted({v.id for p in result.plans for v in p.plan.vehicles} | set(result.tracks))
    colour = {v: COLOURS[i % len(COLOURS)] for i, v in enumerate(ids)}
    lost = {loss.vehicle for loss in result.losses}
    panels = _segments(result)
    cols = min(len(panels), 3)
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.5 * cols + 1.8, 5.8 * rows), squeeze=False)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    for ax, (rec, start, stop) in zip(axes.flat, panels):
        last = stop is None
        shade = None
        if last and result.seen is not None:  # cells never seen, tinted on the last panel
            from matplotlib.colors import to_rgba

            shade = np.zeros(area.shape + (4,))
            shade[area.free & ~result.seen] = to_rgba("#ff8800", 0.35)
        draw_map(ax, area, shade)
        for veh in rec.plan.vehicles:
            w = np.asarray(veh.waypoints, dtype=float).reshape(-1, 2)
            ax.plot(w[:, 0], w[:, 1], "--", color=colour[veh.id], lw=1, alpha=0.85)
            if veh.surveillance:
                s = w[list(veh.surveillance)]
                ax.plot(s[:, 0], s[:, 1], "o", color=colour[veh.id], ms=3)
            ax.plot(w[0, 0], w[0, 1], "s", color=colour[veh.id], ms=7, mec="k")
            ax.plot(w[-1, 0], w[-1, 1], "D", color=colour[veh.id], ms=6, mec="k")
        for v, t in result.tracks.items():
            t = np.asarray(t, dtype=float).reshape(-1, 2)
            a = start.get(v, 0)
            b = stop.get(v, len(t)) if stop is not None else len(t)
            seg = t[max(0, a - 1):b]
            if len(seg):
                ax.plot(seg[:, 0], seg[:, 1], "-", color=colour[v], lw=2.2)
                if v in lost and b >= len(t):  # its track ends in this panel
                    ax.plot(t[-1, 0], t[-1, 1], "x", color=colour[v], ms=12, mew=3)
        ax.set_title(_label(rec, result), fontsize=10)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=colour[v], lw=2.2, label=v) for v in ids]
    handles += key_handles(planned_dashed=True, driven=True, lost=bool(lost))
    if result.seen is not None and bool((area.free & ~result.seen).any()):
        from matplotlib.patches import Patch

        handles.append(Patch(color="#ff8800", alpha=0.35, label="never seen"))
    fig.legend(handles=handles, loc="center right", fontsize=8, frameon=False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0, 1 - 1.6 / (5.5 * cols + 1.8), 0.96 if title else 1))
    path = Path(path)
    fig.savefig(path, dpi=110, format="png", bbox_inches="tight")
    plt.close(fig)
    return path
