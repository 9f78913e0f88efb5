"""The log's errors: every one a LogError, which the CLI reports in one line (a ValueError, a MissionIOError)."""

from __future__ import annotations

import pytest

from mission_io.errors import MissionIOError
from mission_io.mcaplog import LogClosedError, LogError, LogReadError, RecoverError, RunLog
from mission_io.mcaplog.errors import LogArgumentTypeError


@pytest.mark.parametrize("cls", [LogClosedError, LogReadError, RecoverError, LogArgumentTypeError])
def test_every_log_error_is_a_log_error_a_value_error_and_a_mission_io_error(cls):
    assert issubclass(cls, LogError) and issubclass(cls, ValueError) and issubclass(cls, MissionIOError)


def test_an_argument_of_the_wrong_kind_is_also_a_type_error(tmp_path):
    assert issubclass(LogArgumentTypeError, TypeError)
    with RunLog(tmp_path / "x.mcap") as log, pytest.raises(LogArgumentTypeError, match="area of type int"):
        log.map(3)


def test_writing_to_a_closed_log_is_a_closed_error_naming_the_file(tmp_path):
    path = tmp_path / "closed.mcap"
    log = RunLog(path)
    log.close()
    with pytest.raises(LogClosedError, match="closed.mcap is closed"):
        log.event("late")
