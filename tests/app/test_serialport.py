"""``mtusp upload`` over a serial line: the mock rover on one end of a socat pty pair, the
command on the other. The mock rover on serial lines: tests/fleet/mock/test_serialport.py."""

from __future__ import annotations

import shutil
import subprocess
import time

import pytest

from tests.fleet.mock.test_serialport import _mock_on


@pytest.mark.skipif(shutil.which("socat") is None, reason="socat is not installed (apt-get install socat)")
def test_the_mock_on_one_end_of_a_socat_pair_mtusp_upload_on_the_other(tmp_path, capsys):
    from mtusp.app import main

    a, b = tmp_path / "rover", tmp_path / "gcs"
    socat = subprocess.Popen(["socat", f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"],
                             stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 10
        while not (a.exists() and b.exists()):
            assert time.monotonic() < deadline, "socat made no pty pair"
            time.sleep(0.05)
        with _mock_on(str(a), sysid=1):
            rc = main(["upload", "tests/data/mission_plan_small.json", "--origin", "47.397742,8.545594,488",
                       "--vehicle", f"ugv1=serial:{b}:115200", "--heartbeat-timeout", "5",
                       "--only", "ugv1", "--params-dir", str(tmp_path)])
            out = capsys.readouterr()
            assert rc in (0, 1) and "ugv1 (system 1): 5 items uploaded, verified" in out.out, out.err
    finally:
        socat.terminate()
        socat.wait(timeout=10)
