"""``mtusp fleet pause|resume|home|abort|close|open`` as a user types them (a real subprocess): bad
input is one line and exit 2, no run is one line and exit 1. The commands against a running fleet:
tests/fleet/test_operator.py."""

import subprocess
import sys

import pytest
from fleet.zconfig import loopback_endpoint


def _mtusp(*args):
    return subprocess.run([sys.executable, "-m", "mtusp", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("args, message", [
    (["close", "1,2,x"], "mtusp fleet close: '1,2,x' is not X0,Y0,X1,Y1 (map metres)"),
    (["close"], "mtusp fleet close: give X0,Y0,X1,Y1 or --polygon FILE (one of them)"),
    (["pause", "bad id!"], "vehicle id 'bad id!' must be letters, digits, '_' or '-'"),
    (["home", "command"], "vehicle id 'command' is reserved: mtusp/fleet/command is the operator's fleet-command key"),
    (["pause", "--timeout", "0"], "--timeout 0 must be a positive number of seconds"),
])
def test_bad_input_is_one_line_and_exit_2(args, message):
    proc = _mtusp("fleet", *args)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


def test_no_run_is_one_line_and_exit_1():
    proc = _mtusp("fleet", "abort", "--timeout", "0.5", "--zenoh-connect", loopback_endpoint())
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.strip() == ("mtusp fleet abort: no run: no coordinator answered on mtusp/fleet/command "
                                   "within 0.5 s")
