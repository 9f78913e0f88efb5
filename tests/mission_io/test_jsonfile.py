"""mission_io.jsonfile: a JSON file the user names, or one line naming it."""

import pytest

from mission_io.errors import MissionFileError
from mission_io.jsonfile import read_json


def test_a_json_file_is_read_and_a_bad_one_named(tmp_path):
    good = tmp_path / "a.json"
    good.write_text('{"zones": [1, 2]}')
    assert read_json(good) == {"zones": [1, 2]}
    bad = tmp_path / "b.json"
    bad.write_text("{\n oops")
    with pytest.raises(MissionFileError, match=r"^keep-out file .*b.json is not JSON \(.* at line 2\)$"):
        read_json(bad, "keep-out file")
    with pytest.raises(MissionFileError, match=r"^cannot read .*none.json: No such file"):
        read_json(tmp_path / "none.json")
