"""mtusp.app.linkopts: the MAVLink options of upload, download and params restore."""

from __future__ import annotations

import pytest

from mtusp.app import main

ORIGIN = "47.397742,8.545594,488"


@pytest.mark.parametrize("flag", ["--heartbeat-timeout", "--timeout"])
def test_negative_timeouts_are_refused(flag, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--vehicle",
              "ugv1=udpout:127.0.0.1:9", flag, "-1"])
    assert exc.value.code == 2 and flag in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["download", "--vehicle", "ugv1=udpout:127.0.0.1:9", "--out", "x.plan"],
                                  ["params", "restore", "x.json"]])
def test_every_command_that_talks_to_a_vehicle_has_them(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--retries", "-1"])
    assert exc.value.code == 2 and "--retries" in capsys.readouterr().err


def test_a_signing_key_is_read_from_its_file(tmp_path):
    import argparse

    from mtusp.app.linkopts import signing_key

    (tmp_path / "k").write_bytes(bytes(range(32)))
    assert signing_key(argparse.Namespace(signing_key=str(tmp_path / "k"))) == bytes(range(32))
    assert signing_key(argparse.Namespace(signing_key=None)) is None
