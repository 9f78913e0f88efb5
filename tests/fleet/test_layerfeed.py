"""The fleet's live layers from a real seen tracker and statuses, into a real MCAP log and a second sink."""

import numpy as np

import mtusp
from fleet.events import VehicleLost
from fleet.layerfeed import DEFAULT_BODY_M, LayerFeed
from fleet.records import VehicleStatus
from fleet.seen import SeenTracker
from mission_io.mcaplog import RunLog, iter_records, layers, topics
from mtusp.grid import reachable_from_points


class Collect:
    """A second sink, as the live server is one."""

    def __init__(self):
        self.got = []

    def layer(self, layer, t_ns=None):
        self.got.append((layer.topic, t_ns))


class Broken:
    def layer(self, layer, t_ns=None):
        raise OSError("viewer gone")


def _area():
    free = np.ones((10, 12), dtype=bool)
    free[3:7, 6] = False
    return mtusp.from_array(free, name="wall")


def test_the_seen_grid_in_the_log_equals_the_trackers_seen_cells(tmp_path):
    area = _area()
    tracker = SeenTracker(area, 3.0, reachable_from_points(area, [(0.5, 0.5)]))
    other, path = Collect(), tmp_path / "run.mcap"
    with RunLog(path) as log:
        feed = LayerFeed(area, [log, other], seen_period_s=3600.0)
        feed.map(t_ns=1)
        tracker.add("a", 0.5, 0.5)
        tracker.update()
        assert feed.seen(tracker.seen & tracker.target, tracker.target, t_ns=2)
        assert not feed.seen(tracker.seen & tracker.target, tracker.target, t_ns=3)   # unchanged
        tracker.add("a", 4.5, 8.5)
        tracker.update()
        assert not feed.seen(tracker.seen & tracker.target, tracker.target, t_ns=4)   # changed, too soon
        assert feed.seen(tracker.seen & tracker.target, tracker.target, t_ns=5, force=True)
        feed.status(VehicleStatus("a", 1, 6, x_m=4.5, y_m=8.5, heading_deg=90.0, mode="AUTO",
                                  battery_remaining_pct=80.0), t_ns=6)
        feed.status(VehicleStatus("b", 2, 7), t_ns=7)   # no position yet: nothing drawn
        feed.event(VehicleLost(vehicle="a", cause="silence", detail="no status", t_s=1.0, time_ns=8))
    grids = [r.decoded() for r in iter_records(path, [topics.SEEN])]
    assert len(grids) == 2
    assert ((layers.grid_cells(grids[-1]) == layers.SEEN) == (tracker.seen & tracker.target)).all()
    assert ((layers.grid_cells(grids[-1]) != layers.NOT_TARGET) == tracker.target).all()
    (occ,) = [r.decoded() for r in iter_records(path, [topics.MAP_OCCUPANCY])]
    assert ((layers.grid_cells(occ) == layers.FREE) == area.free).all()
    (scene,) = [r.decoded() for r in iter_records(path, [topics.SCENE_ROVERS])]
    ent = scene["entities"][0]
    assert ent["texts"][0]["text"] == "a AUTO 80%" and ent["cubes"][0]["size"]["x"] == DEFAULT_BODY_M
    (line,) = [r.decoded() for r in iter_records(path, [topics.LOG])]
    assert line["level"] == 3 and line["name"] == "a" and line["message"].startswith("lost cause=silence")
    assert [t for t, _ in other.got] == [topics.MAP_OCCUPANCY, topics.SEEN, topics.SEEN, topics.SCENE_ROVERS,
                                         topics.pose("a"), topics.TF, topics.LOG]
    latched = {m.topic: t for m, t in feed.latched()}
    assert latched == {topics.MAP_OCCUPANCY: 1, topics.SEEN: 5, topics.SCENE_ROVERS: 6}


def test_a_failing_sink_is_reported_and_the_others_still_get_the_layers(caplog):
    area = _area()
    good = Collect()
    feed = LayerFeed(area, [Broken()])
    feed.add_sink(good)
    feed.map(t_ns=1)
    assert good.got == [(topics.MAP_OCCUPANCY, 1)] and "viewer gone" in caplog.text
