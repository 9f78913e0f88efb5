"""Every channel's JSON Schema, in one place, and the same bytes on the wire as logs written before."""

from __future__ import annotations

import ast
import json
from pathlib import Path

from mcap.reader import make_reader

from mission_io.mcaplog import RunLog, iter_records, schemas
from mission_io.mcaplog.writer import _dumps

ROOT = Path(__file__).resolve().parents[3]
V1_LOG = ROOT / "tests" / "data" / "runlog-v1.mcap"  # written by tests/data/make_runlog_v1.py, before a change
BY_TITLE = {s["title"]: s for s in (schemas.LOCATION_FIX, schemas.GEOJSON, schemas.PLAN, schemas.EVENT,
                                    schemas.MAVLINK_FRAME, schemas.GRID, schemas.PLAN_REQUEST,
                                    schemas.PARAM_CHANGE)}


def _logged_schemas(path):
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    by_id = summary.schemas
    return {ch.topic: by_id[ch.schema_id] for ch in summary.channels.values()}


def test_the_schemas_of_an_earlier_log_are_the_bytes_written_today():
    logged = _logged_schemas(V1_LOG)
    assert {"/plan", "/plan/request", "/map/grid", "/params", "/map", "/cover", "/events"} <= set(logged)
    first_status = next(iter_records(V1_LOG, ["/fleet/ugv1/status"])).decoded()
    for topic, schema in logged.items():
        assert schema.encoding == schemas.SCHEMA_ENCODING
        if schema.name == "mtusp.FleetStatus":
            assert schema.data == _dumps(schemas.status_schema(first_status)), topic
        elif schema.name == "mtusp.Plan":  # its "plan" is the plan file's schema, which may grow: the envelope holds
            old, new = json.loads(schema.data), schemas.PLAN
            assert {k: v for k, v in old["properties"].items() if k != "plan"} == \
                {k: v for k, v in new["properties"].items() if k != "plan"}
            assert old["required"] == new["required"] and old["title"] == new["title"]
        else:
            assert schema.data == _dumps(BY_TITLE[schema.name]), topic


def test_records_written_today_are_the_bytes_an_earlier_log_holds(tmp_path):
    old = {r.topic: r for r in iter_records(V1_LOG, ["/map/grid", "/plan/request", "/params"])}
    path = tmp_path / "again.mcap"
    with RunLog(path) as log:
        log.grid(old["/map/grid"].decoded(), t_ns=1)
        log.plan_request(old["/plan/request"].decoded(), t_ns=2)
        log.param_change(**old["/params"].decoded(), t_ns=3)
    new = {r.topic: r for r in iter_records(path)}
    for topic, rec in old.items():
        assert new[topic].data == rec.data, topic
        assert new[topic].schema_name == rec.schema_name
    assert _logged_schemas(path)["/map/grid"].data == _logged_schemas(V1_LOG)["/map/grid"].data


def test_every_channel_schema_is_declared_in_the_schemas_module():
    """No other library module spells a schema (a dict literal with an mtusp./foxglove. title)."""
    found = []
    for package in ("mtusp", "mission_io", "fleet"):
        for path in (ROOT / package).rglob("*.py"):
            if path == ROOT / "mission_io" / "mcaplog" / "schemas.py":
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Dict):
                    for k, v in zip(node.keys, node.values):
                        if (isinstance(k, ast.Constant) and k.value == "title" and isinstance(v, ast.Constant)
                                and str(v.value).startswith(("mtusp.", "foxglove."))):
                            found.append(f"{path.relative_to(ROOT)}:{node.lineno} {v.value}")
    assert found == []


def test_a_status_schema_is_typed_from_its_first_message():
    s = schemas.status_schema({"x_m": 1, "mode": "AUTO", "armed": True, "extra": None})
    assert s["properties"]["x_m"] == {"type": ["number", "null"]}
    assert s["properties"]["mode"] == {"type": ["string", "null"]}
    assert s["properties"]["armed"] == {"type": ["boolean", "null"]}
    assert s["properties"]["extra"] == {}
    assert s["additionalProperties"] is True
