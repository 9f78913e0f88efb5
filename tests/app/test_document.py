"""The file ``mtusp plan`` writes is a plan document: it validates against the shipped schema and
reads back as itself. The document alone: tests/mtusp/test_document.py."""

from __future__ import annotations

import json

import jsonschema
import pytest

from mtusp.app import main
from mtusp.document import Plan
from mtusp.vehicle import VehicleModel
from tests.mtusp.test_document import SCHEMA_FILE


@pytest.mark.parametrize("extra_args", [[], ["--range", "inf"]])
def test_the_file_mtusp_plan_writes_validates_and_reads_back(tmp_path, extra_args):
    out = tmp_path / "plan.json"
    args = ["plan", "empty-32-32", "--range", "8", "--start", "1.5,1.5", "--start", "30.5,30.5",
            "--iterations", "10", "--seed", "2", "--out", str(out), "--quiet"] + extra_args
    assert main(args) == 0
    data = json.loads(out.read_text())
    jsonschema.Draft7Validator(json.loads(SCHEMA_FILE.read_text())).validate(data)
    assert data["verification"]["ok"] and data["vehicle"] == {**VehicleModel().to_json(), "view_margin_m": 0.25}
    assert Plan.from_json(data).to_json() == data
