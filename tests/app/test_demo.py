"""`run_demo`: a real demo run (mock rovers, bridges, coordinator, a dropout), its log read with the plain mcap library."""

from __future__ import annotations

import json
import os

import pytest
from mcap.reader import make_reader

jsonschema = pytest.importorskip("jsonschema")

os.environ.setdefault("MAVLINK20", "1")


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    """One demo run, told to listen on a port that another program holds (as when a second demo
    takes it between the check and the bind): it listens elsewhere and says so."""
    import logging
    import socket

    from mtusp.app.demo import DemoSettings, run_demo

    out = tmp_path_factory.mktemp("demo")
    events = []
    warnings: list[str] = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = lambda record: warnings.append(record.getMessage())
    logger = logging.getLogger("mtusp.app.demo")
    logger.addHandler(handler)
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = f"tcp/127.0.0.1:{taken.getsockname()[1]}"
        try:
            # contact off: at 15x simulated time the 5 Hz statuses are 6 m of driving apart, and the killed
            # rover stops up to that far past its last status: on a loaded machine a survivor ran into it
            # (twice in two tries; 5 runs of these settings beside a lighter load had no contact, least
            # body gap 0.98 m). Live separation is judged at the demo's own 5x (tools/demo_separation_runs.py,
            # tests/app/test_livesep.py); this module checks the log, and a collision would change its losses
            result, outputs = run_demo(DemoSettings(count=3, plan_seconds=1.0, replan_seconds=0.3, time_scale=15.0,
                                                    zenoh_listen=busy, contact=False), out, on_event=events.append)
        finally:
            logger.removeHandler(handler)
    return result, outputs, events, busy, warnings


def test_a_taken_coordinator_port_is_replaced_and_said(demo_run):
    result, outputs, events, busy, warnings = demo_run
    assert result.outcome == "complete", result.outcome
    assert any(w.startswith(f"{busy} was taken since it was chosen: the coordinator listens on tcp/127.0.0.1:")
               for w in warnings), warnings


def test_every_topic_present_every_message_valid_against_its_schema(demo_run):
    result, outputs, events, _, _ = demo_run
    counts: dict[str, int] = {}
    validators = {}
    with open(outputs.mcap, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            v = validators.get(schema.id)
            if v is None:
                doc = json.loads(schema.data)
                jsonschema.Draft7Validator.check_schema(doc)
                v = validators[schema.id] = jsonschema.Draft7Validator(doc)
            v.validate(json.loads(message.data))
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    for vid in ("ugv1", "ugv2", "ugv3"):
        for topic in (f"/fleet/{vid}/status", f"/fleet/{vid}/fix", f"/mavlink/{vid}"):
            assert counts.get(topic, 0) > 0, topic
    assert counts["/plan"] == len(result.plans) >= 2
    logged_kinds = [e for e in events if not e.kind.startswith("demo_")]  # the demo's own kill is not logged
    assert counts["/events"] == len(logged_kinds)


def test_plans_and_events_match_what_the_coordinator_made(demo_run):
    from mission_io.mcaplog import iter_records

    result, outputs, events, _, _ = demo_run
    plans = [r.decoded() for r in iter_records(outputs.mcap, ["/plan"])]
    assert [(p["version"], p["reason"]) for p in plans] == [(p.version, p.reason) for p in result.plans]
    assert plans[0]["reason"] == "initial" and len(plans[1]["plan"]["vehicles"]) == 2
    saved = json.loads(outputs.plans_json.read_text())
    assert [p["plan"]["vehicles"] for p in plans] == [json.loads(json.dumps(p["plan"]["vehicles"])) for p in saved]
    logged = [r.decoded() for r in iter_records(outputs.mcap, ["/events"])]
    expected = [e for e in events if not e.kind.startswith("demo_")]
    assert [e["kind"] for e in logged] == [e.kind for e in expected]
    lost = [e for e in logged if e["kind"] == "lost"]
    assert [e["vehicle"] for e in lost] == ["ugv2"]


def test_raw_mavlink_frames_parse_with_valid_checksums(demo_run):
    from pymavlink.dialects.v20 import ardupilotmega as mav2

    from mission_io.mcaplog import iter_records

    _, outputs, _, _, _ = demo_run
    parser = mav2.MAVLink(None)
    parser.robust_parsing = False
    names: dict[str, set[str]] = {"rx": set(), "tx": set()}
    n = 0
    for rec in iter_records(outputs.mcap, ["/mavlink/ugv1"]):
        raw = rec.mavlink_bytes()
        msgs = parser.parse_buffer(raw)
        assert msgs is not None and len(msgs) == 1, raw.hex()  # exactly one whole frame, CRC checked
        names[rec.decoded()["direction"]].add(msgs[0].get_type())
        n += 1
    assert n > 50
    assert {"HEARTBEAT", "GLOBAL_POSITION_INT"} <= names["rx"]
    assert names["tx"], "no frame sent to the autopilot was logged (mission upload, heartbeat)"


def test_every_plan_of_the_run_is_planned_again_identically_from_the_log(demo_run):
    from fleet.reproduce import reproduce

    result, outputs, _, _, _ = demo_run
    again = reproduce(outputs.mcap)
    assert [r.version for r in again] == [p.version for p in result.plans]
    assert again[1].reason == "dropout"
    for r in again:
        assert r.identical, f"v{r.version}: {r.difference}"
        assert r.replanned_makespan == r.logged_makespan


def test_log_replan_cli_says_so(demo_run):
    import subprocess
    import sys

    _, outputs, _, _, _ = demo_run
    proc = subprocess.run([sys.executable, "-m", "mtusp", "log", "replan", str(outputs.mcap), "--version", "2"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "plan v2 (dropout): planned again from the log: identical" in proc.stdout
    assert "1 of 1 plans reproduced" in proc.stdout
