"""RunLog writes a log that the plain mcap library reads: topics, schemas, counts, bytes."""

from __future__ import annotations

import base64
import json
import threading

import pytest
from mcap.reader import make_reader

from mission_io.mcaplog import LogClosedError, LogError, RunLog, iter_records, mavlink_header
from mtusp.document import Plan
from mtusp.vehicle import VehicleModel

PLAN = {"vehicles": [{"id": "ugv1", "waypoints": [[0.5, 0.5], [3.5, 0.5]], "surveillance": [1]},
                     {"id": "ugv2", "waypoints": [[0.5, 2.5], [0.5, 4.5]], "surveillance": [1]}],
        "sensor_range": 3.0, "alpha": 1.0, "objective": {"makespan": 3.0, "total": 5.0},
        "stats": {"sets": 2, "seconds": 0.01, "iterations": 10, "seed": 1}}


def _frame_v2(seq: int, sysid: int, msgid: int, payload: bytes) -> bytes:
    """A MAVLink 2 frame (checksum bytes arbitrary: the log must keep them as they are)."""
    head = bytes([0xFD, len(payload), 0, 0, seq & 0xFF, sysid, 1, msgid & 0xFF, (msgid >> 8) & 0xFF, msgid >> 16])
    return head + payload + bytes([seq & 0xFF, 0xAB])


def _write_run(path, n: int = 50) -> dict[str, int]:
    t = 1_700_000_000_000_000_000
    with RunLog(path, chunk_size=2048) as log:
        log.map({"type": "FeatureCollection", "features": []},
                cover={"type": "Feature", "geometry": {"type": "Point", "coordinates": [18.0, 59.0]},
                       "properties": {}}, t_ns=t)
        log.plan(PLAN, 0, "initial", t_ns=t)
        for i in range(n):
            ti = t + (i + 1) * 200_000_000
            for v in ("ugv1", "ugv2"):
                log.status(v, {"vehicle": v, "time_ns": ti, "x_m": float(i), "mode": "AUTO", "armed": True,
                               "battery_remaining_pct": None}, t_ns=ti)
                log.fix(v, 59.0 + i * 1e-6, 18.0, 12.5, t_ns=ti)
                log.mavlink(v, "rx", _frame_v2(i, 1, 33, bytes(range(i % 20))), t_ns=ti)
                log.mavlink(v, "tx", _frame_v2(i, 255, 0, b"\x01\x02"), t_ns=ti + 1)
        log.event("dropout", t_ns=t + 5_000_000_000, vehicle="ugv2", reason="heartbeat lost")
        log.plan(PLAN, 1, "replan after ugv2 lost", t_ns=t + 5_100_000_000)
        log.event("coverage", t_ns=t + 9_000_000_000, fraction=1.0)
    return {"/map": 1, "/cover": 1, "/plan": 2, "/events": 2,
            "/fleet/ugv1/status": n, "/fleet/ugv2/status": n, "/fleet/ugv1/fix": n, "/fleet/ugv2/fix": n,
            "/mavlink/ugv1": 2 * n, "/mavlink/ugv2": 2 * n}


def test_plain_mcap_reader_sees_every_topic_with_its_schema_and_count(tmp_path):
    path = tmp_path / "run.mcap"
    expected = _write_run(path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts: dict[str, int] = {}
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json"
            assert schema.encoding == "jsonschema"
            doc = json.loads(schema.data)
            msg = json.loads(message.data)
            assert doc["type"] == "object"
            for key in doc.get("required", []):
                assert key in msg, (channel.topic, key)
            for key, value in msg.items():  # every field the schema names has the declared type
                prop = doc["properties"].get(key)
                if prop and "type" in prop:
                    types = prop["type"] if isinstance(prop["type"], list) else [prop["type"]]
                    pytype = {"string": str, "number": (int, float), "integer": int, "boolean": bool,
                              "object": dict, "array": list, "null": type(None)}
                    assert isinstance(value, tuple(pytype[t] for t in types)), (channel.topic, key, value)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert counts == expected
    assert summary.statistics.message_count == sum(expected.values())
    assert summary.statistics.chunk_count > 5  # small chunks, flushed as the run went
    schema_names = {s.name for s in summary.schemas.values()}
    assert {"foxglove.LocationFix", "foxglove.GeoJSON", "mtusp.Plan", "mtusp.Event",
            "mtusp.MavlinkFrame", "mtusp.FleetStatus"} <= schema_names


def test_foxglove_messages_have_foxglove_field_names(tmp_path):
    path = tmp_path / "run.mcap"
    _write_run(path, n=3)
    fixes = [r.decoded() for r in iter_records(path, ["/fleet/ugv1/fix"])]
    assert fixes[0]["latitude"] == pytest.approx(59.0) and fixes[0]["longitude"] == 18.0
    assert fixes[0]["altitude"] == 12.5 and fixes[0]["timestamp"] == {"sec": 1_700_000_000, "nsec": 200_000_000}
    assert len(fixes[0]["position_covariance"]) == 9 and fixes[0]["position_covariance_type"] == 0
    (cover,) = [r.decoded() for r in iter_records(path, ["/cover"])]
    assert json.loads(cover["geojson"])["geometry"]["coordinates"] == [18.0, 59.0]


def test_mavlink_frames_come_back_byte_for_byte_in_both_directions(tmp_path):
    path = tmp_path / "run.mcap"
    _write_run(path, n=30)
    recs = list(iter_records(path, ["/mavlink/ugv1"]))
    rx = [r.mavlink_bytes() for r in recs if r.decoded()["direction"] == "rx"]
    tx = [r.mavlink_bytes() for r in recs if r.decoded()["direction"] == "tx"]
    assert rx == [_frame_v2(i, 1, 33, bytes(range(i % 20))) for i in range(30)]
    assert tx == [_frame_v2(i, 255, 0, b"\x01\x02") for i in range(30)]
    first = recs[0].decoded()
    assert (first["version"], first["sysid"], first["msgid"], first["length"]) == (2, 1, 33, 12)
    assert base64.b64decode(first["data"]) == rx[0]


def test_plans_keep_version_reason_and_the_plan_json(tmp_path):
    path = tmp_path / "run.mcap"
    _write_run(path, n=2)
    plans = [r.decoded() for r in iter_records(path, ["/plan"])]
    assert [(p["version"], p["reason"]) for p in plans] == [(0, "initial"), (1, "replan after ugv2 lost")]
    # the plan as the document writes it: PLAN's keys unchanged, the default vehicle block added
    assert plans[1]["plan"] == {**PLAN, "vehicle": VehicleModel().to_json()}
    assert Plan.from_json(plans[1]["plan"]) == Plan.from_json(PLAN)


def test_threads_writing_at_once_lose_nothing(tmp_path):
    path = tmp_path / "threads.mcap"
    n, vehicles = 300, [f"ugv{i}" for i in range(4)]
    with RunLog(path, chunk_size=4096, flush_interval_s=0.01) as log:
        def run(v):
            for i in range(n):
                log.status(v, {"i": i})
                log.mavlink(v, "rx", bytes([0xFE, 0, i % 256, 1, 1, 0, 0, 0]))
        threads = [threading.Thread(target=run, args=(v,)) for v in vehicles]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=30)
    for v in vehicles:
        seq = [r.decoded()["i"] for r in iter_records(path, [f"/fleet/{v}/status"])]
        assert seq == list(range(n))
        assert len(list(iter_records(path, [f"/mavlink/{v}"]))) == n


def test_bad_values_are_refused_naming_them(tmp_path):
    with RunLog(tmp_path / "bad.mcap") as log:
        with pytest.raises(LogError, match="direction"):
            log.mavlink("ugv1", "up", b"\xfd")
        with pytest.raises(LogError, match="vehicle id 'a/b'"):
            log.status("a/b", {})
        with pytest.raises(LogError, match="latitude_deg=91"):
            log.fix("ugv1", 91, 0, 0)
        with pytest.raises(LogError, match="t_ns=-1"):
            log.event("x", t_ns=-1)
        with pytest.raises(LogError, match="version"):
            log.plan(PLAN, -1, "r")
        with pytest.raises(LogError, match=r"vehicles\[1\]\.surveillance\[0\]"):
            log.plan({**PLAN, "vehicles": [PLAN["vehicles"][0], {**PLAN["vehicles"][1], "surveillance": [7]}]}, 1, "r")
        log.status("ugv1", {"nan": float("nan")})  # logged as null, not lost
    assert [r.decoded() for r in iter_records(tmp_path / "bad.mcap")] == [{"nan": None}]
    with pytest.raises(LogClosedError):
        log.event("late")


def test_mavlink_header_reads_v1_and_v2_and_unknown():
    assert mavlink_header(_frame_v2(7, 3, 0x012345, b"")) == {"version": 2, "seq": 7, "sysid": 3, "compid": 1,
                                                               "msgid": 0x012345}
    assert mavlink_header(bytes([0xFE, 9, 5, 2, 1, 0])) == {"version": 1, "seq": 5, "sysid": 2, "compid": 1,
                                                             "msgid": 0}
    assert mavlink_header(b"\x00garbage") == {"version": 0}


def test_iter_records_orders_like_the_mcap_reader_even_when_chunks_overlap(tmp_path):
    import random

    rng = random.Random(7)
    path = tmp_path / "shuffled.mcap"
    with RunLog(path, chunk_size=300, flush_interval_s=60.0) as log:
        for i in range(400):  # times jump back and forth, with ties, across many small chunks
            log.event("e", t_ns=1_000 + rng.randrange(0, 50) * 10 + (i // 40) * 100, i=i)
            if i % 3 == 0:
                log.status("ugv1", {"i": i}, t_ns=1_000 + rng.randrange(0, 900))
    with open(path, "rb") as f:
        plain = [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages(log_time_order=True)]
    ours = [(r.topic, r.log_time_ns, r.data) for r in iter_records(path)]
    assert ours == plain
    assert [r.log_time_ns for r in iter_records(path, ["/fleet/ugv1/status"])] == sorted(
        t for topic, t, _ in plain if topic == "/fleet/ugv1/status")


def test_every_message_validates_against_its_json_schema(tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    path = tmp_path / "run.mcap"
    _write_run(path, n=5)
    with RunLog(tmp_path / "synced.mcap", fsync=True) as log:
        log.event("x", t_ns=1)
    with open(path, "rb") as f:
        checked = 0
        for schema, _, message in make_reader(f).iter_messages():
            doc = json.loads(schema.data)
            jsonschema.Draft7Validator.check_schema(doc)
            jsonschema.validate(json.loads(message.data), doc)
            checked += 1
    assert checked == sum(_write_run(tmp_path / "again.mcap", n=5).values())
    assert [r.decoded()["kind"] for r in iter_records(tmp_path / "synced.mcap")] == ["x"]
