"""The plan picture shows where a plan fails its check: red where the faults are, the reason in the key."""

from __future__ import annotations

import dataclasses

import numpy as np

from mtusp.area import Area
from mtusp.vehicle import VehicleModel

RED = np.array([255, 0, 0])


def _failing_plan():
    """A forward-only car sent to the end of a one-cell corridor and back: undrivable legs, too-sharp turns."""
    import mtusp

    free = np.zeros((5, 14), dtype=bool)
    free[2, 1:13] = True
    area = Area(free, 1.0)
    car = VehicleModel(steering="car", turn_radius_m=0.9, clearance_m=0.2, can_reverse=False)
    result = mtusp.plan(area, [(1.5, 2.5)], 3.0, iterations=5, time_limit_s=None, seed=1, finish="start",
                        vehicle=car)
    assert not result.report.ok and result.report.driven.undrivable
    return result


def _render(result, faults):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mtusp.app.plot import draw

    fig, ax = plt.subplots(figsize=(9, 4), dpi=100)
    draw(ax, result.area, result.plan, faults=faults)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
    return fig, ax, img


def _red_near(img, ax, xy, radius_px: int = 6) -> int:
    px, py = ax.transData.transform(xy)
    row, col = int(round(img.shape[0] - py)), int(round(px))
    patch = img[max(row - radius_px, 0):row + radius_px + 1, max(col - radius_px, 0):col + radius_px + 1]
    return int((np.abs(patch - RED).sum(axis=2) < 40).sum())


def test_a_failing_plan_is_drawn_red_at_its_undrivable_legs_with_the_reason_in_the_key():
    import matplotlib.pyplot as plt

    from mtusp.faults import plan_faults

    result = _failing_plan()
    faults = plan_faults(result.area, result.plan, result.report)
    assert faults.any and faults.undrivable
    vid, a, b = result.report.driven.undrivable[0]
    w = next(v for v in result.plan.vehicles if v.id == vid).waypoints
    middle = tuple((w[a] + w[b]) / 2)
    fig, ax, with_faults = _render(result, faults)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    plt.close(fig)
    fig, ax2, plain = _render(result, None)
    plt.close(fig)
    assert _red_near(with_faults, ax, middle) > 10          # red on the faulty leg ...
    assert _red_near(plain, ax2, middle) == 0                # ... where the plain picture has none
    assert any(label.startswith("not drivable by this car") for label in labels), labels


def test_unseen_cells_and_sharp_turns_are_faults_too():
    from mtusp.document import VehiclePlan
    from mtusp.faults import plan_faults

    result = _failing_plan()
    car = dataclasses.replace(result.plan.vehicle, can_reverse=True)
    zigzag = VehiclePlan(id="ugv1", waypoints=np.array([[1.5, 2.5], [3.5, 2.5], [2.5, 2.5]]))   # turns back
    plan = dataclasses.replace(result.plan, vehicles=(zigzag,), vehicle=car)
    faults = plan_faults(result.area, plan)
    assert faults.sharp_turns == ((3.5, 2.5),)
    assert faults.unseen is not None and faults.unseen.any()            # the corridor's far end
    assert not faults.unseen[2, 1:4].any() and faults.unseen[2, 12]


def test_the_cells_a_car_cannot_see_are_named_with_the_reason():
    from mtusp.faults import car_blind_spots

    result = _failing_plan()
    spots = car_blind_spots(result.area, result.plan, result.report)
    assert spots and all(s.cells > 0 for s in spots)
    text = spots[0].describe(result.plan.vehicle)
    assert "cannot be seen by this car" in text and "turning radius 0.9 m" in text and "--no-reverse" in text
    x0, x1, _, _ = spots[0].box
    assert x1 > 10.0            # the corridor's far end


def test_mtusp_plan_draws_the_faults_of_a_plan_that_fails(tmp_path, capsys):
    from PIL import Image

    from mtusp.app import main

    free = np.zeros((5, 14), dtype=bool)
    free[2, 1:13] = True
    np.save(tmp_path / "corridor.npy", free)
    args = ["plan", str(tmp_path / "corridor.npy"), "--range", "3", "--start", "1.5,2.5", "--steering", "car",
            "--turn-radius", "0.9", "--finish", "start", "--iterations", "5", "--seed", "1", "--quiet"]
    assert main(args + ["--no-reverse", "--out", str(tmp_path / "bad.json"), "--plot", str(tmp_path / "bad.png")]) == 1
    out = capsys.readouterr().out
    assert "cannot be seen by this car" in out
    # and the cells no place the car can reach and leave sees, from its sites (mtusp.faults.car_unseeable)
    assert "are seen from no place a car with turning radius 0.9 m can reach and leave driving forward" in out
    assert main(args + ["--out", str(tmp_path / "good.json"), "--plot", str(tmp_path / "good.png")]) == 0
    red = {name: int((np.abs(np.asarray(Image.open(tmp_path / f"{name}.png").convert("RGB"), dtype=int) - RED)
                      .sum(axis=2) < 40).sum()) for name in ("bad", "good")}
    assert red["bad"] > 50 and red["good"] == 0, red
