"""mtusp.app.logplay: ``mtusp log play RUN.mcap --web [HOST:]PORT``: its options, the user's bad input
(a missing or unreadable log, a bad address, a speed that is not positive) as one line and exit 2
before anything is served, and a real log served paused at the speed asked until Ctrl-C.
(fleet.logplay, the player itself, is tests/fleet/test_logplay.py.)"""

from __future__ import annotations

import json
import signal
import urllib.request
from pathlib import Path

import pytest

from mtusp.app import main
from mtusp.app.logplay import run_play
from tests.app.test_liveweb import Demo

RUNLOG = Path(__file__).resolve().parents[1] / "data" / "runlog-v1.mcap"   # a small real run log (13 messages)


def test_the_options_and_their_defaults():
    import argparse

    p = argparse.ArgumentParser()
    from mtusp.app.logplay import register_play

    register_play(p.add_subparsers())
    args = p.parse_args(["play", "run.mcap"])
    assert (args.log, args.web, args.speed, args.paused, args.func) == ("run.mcap", "", 1.0, False, run_play)
    args = p.parse_args(["play", "run.mcap", "--web", "--speed", "4", "--paused"])
    assert (args.web, args.speed, args.paused) == ("", 4.0, True)   # --web alone: the default address
    assert p.parse_args(["play", "run.mcap", "--web", "0.0.0.0:9000"]).web == "0.0.0.0:9000"


def _one_error(capsys, argv) -> str:
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2 and out == "", (rc, out, err)   # nothing served, nothing printed on stdout
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mtusp log: error: "), err
    return lines[0]


def test_a_missing_log_is_one_line_naming_it(tmp_path, capsys):
    missing = tmp_path / "nope.mcap"
    line = _one_error(capsys, ["log", "play", str(missing), "--web", "0"])
    assert str(missing) in line and "cannot open" in line


def test_a_file_that_is_no_mcap_points_to_recover(tmp_path, capsys):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap")
    line = _one_error(capsys, ["log", "play", str(bad), "--web", "0"])
    assert str(bad) in line and "mtusp log recover" in line


@pytest.mark.parametrize("web", ["notaport", "host:port:x", "127.0.0.1:99999"])
def test_a_bad_address_is_refused(capsys, web):
    line = _one_error(capsys, ["log", "play", str(RUNLOG), "--web", web])
    assert line.startswith(f"mtusp log: error: --web {web!r}: ")


@pytest.mark.parametrize("speed", ["0", "-1", "inf", "nan"])
def test_a_speed_that_is_not_positive_and_finite_is_refused(capsys, speed):
    line = _one_error(capsys, ["log", "play", str(RUNLOG), "--web", "0", "--speed", speed])
    assert "speed" in line and "positive" in line


def test_a_real_log_is_served_paused_at_the_speed_asked_until_ctrl_c(tmp_path):
    play = Demo(tmp_path, command=("log", "play", str(RUNLOG), "--web", "0", "--speed", "4", "--paused"))
    try:
        assert play.has_url.wait(30), "\n".join(play.lines)
        assert play.lines[0].startswith(f"log play: {RUNLOG}, ") and play.lines[0].endswith("13 messages, speed 4x")
        status = json.loads(urllib.request.urlopen(f"{play.url}replay", timeout=10).read())
        assert status["log"] == str(RUNLOG) and status["speed"] == 4.0 and not status["playing"]
        assert status["t_s"] == 0.0 and status["span_s"] > 0
        play.proc.send_signal(signal.SIGINT)
        assert play.proc.wait(timeout=20) == 0, "\n".join(play.lines)
    finally:
        play.close()
