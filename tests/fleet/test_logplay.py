"""fleet.logplay: a real run's MCAP log (two mock rovers) played into the live state and the page's
server: played to its end it shows the run's end; sought back, every viewer starts again from a
snapshot of that time; the replay bar's status and controls over HTTP."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

from fleet.logplay import LogPlayer, PlayError
from fleet.livestate import UNSEEN
from fleet.web.server import LiveWebServer
from tests.app.test_fleet_loop import area, fleet_run  # noqa: F401  (the fixture)
from tests.fleet.web.test_server import Viewer


@pytest.fixture(scope="module")
def run_log(area, tmp_path_factory):  # noqa: F811
    out = tmp_path_factory.mktemp("logplay")
    with fleet_run(area, out, count=2) as run:
        result = run.survey.run()
        run.survey.close()
    assert result.outcome == "complete", result.message
    return out / "run.mcap", result


def _post(url: str, body: dict) -> tuple[int, dict]:
    req = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST")
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_played_to_the_end_then_sought_back(run_log):
    path, result = run_log
    player = LogPlayer(path, speed=1.0)
    player.playing = False
    player.seek(player.span_s)
    player.live.tick()
    end = player.live.snapshot()
    assert player.finished() and end.outcome == "complete" and end.plan_version == result.plans[-1].version
    assert set(end.vehicles) == {"ugv1", "ugv2"} and set(np.unique(end.seen_by)) - {UNSEEN} == {0, 1}
    seen_end = (end.seen_by != UNSEEN).sum()
    player.seek(player.span_s / 3)
    delta = player.live.tick()
    assert delta.reset
    third = player.live.snapshot()
    assert third.outcome is None and 0 < (third.seen_by != UNSEEN).sum() < seen_end
    assert all(len(r.track) < len(e.track) for r, e in zip(third.rovers, end.rovers))


def test_the_page_server_plays_a_log_with_its_bar(run_log):
    path, _ = run_log
    player = LogPlayer(path, speed=20.0).start()
    with LiveWebServer(player.live, port=0, replay=player) as server:
        viewer = Viewer(server)
        assert viewer.finished.wait(30.0), "the replay never reached the run's end"
        status = json.loads(urllib.request.urlopen(f"{server.url}replay", timeout=10).read())
        assert status["span_s"] == pytest.approx(player.span_s, abs=1e-3) and status["t_s"] == pytest.approx(player.span_s, abs=1e-3)
        assert not status["playing"]   # it stops at the end
        code, back = _post(f"{server.url}replay", {"seek_s": 1.0, "speed": 2, "play": False})
        assert code == 200 and back["t_s"] == 1.0 and back["speed"] == 2.0 and not back["playing"]
        assert _post(f"{server.url}replay", {"speed": -1})[0] == 400
        assert _post(f"{server.url}command", {"action": "pause"})[0] == 503   # no fleet in a replay
        deadline = time.monotonic() + 10.0   # the seek back reaches the viewer as a new snapshot
        while [k for _, k, _ in viewer.events].count("snapshot") < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        viewer.close()
    player.close()
    kinds = [k for _, k, _ in viewer.events]
    assert kinds[0] == "snapshot" and "replay" in kinds and kinds.count("snapshot") == 2   # again after the seek
    last = [m for _, k, m in viewer.events if k == "snapshot"][-1]
    assert last["outcome"] is None


def test_a_log_without_a_map_is_refused(tmp_path):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap")
    with pytest.raises(PlayError, match="x.mcap"):
        LogPlayer(bad)
