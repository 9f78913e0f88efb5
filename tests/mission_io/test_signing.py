"""mission_io.signing: MAVLink 2 signing keys, and a signed link against a signing mock rover."""

from __future__ import annotations

import pytest

from fleet.mock import MockFleet, RoverSpec
from mission_io.errors import MissionTimeoutError
from mission_io.items import Mission, Waypoint
from mission_io.link import MavLink
from mission_io.protocol import upload_mission
from mission_io.signing import load_signing_key

HOME = dict(home_lat_deg=47.0, home_lon_deg=8.0)
FAST = dict(timeout_s=0.3, retries=3)
KEY = bytes(range(32))


def _mission(n: int, flavour: str) -> Mission:
    return Mission.from_waypoints("ugv1", [Waypoint(47.0 + 1e-5 * i, 8.0 + 2e-5 * i) for i in range(n)], flavour)


def test_signing_right_key_works_wrong_key_is_named():
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)], signing_key=KEY) as fleet:
        url = fleet.rovers[0].url
        with MavLink(url, signing_key=KEY) as link:
            assert upload_mission(link, 1, _mission(5, "ardupilot"), heartbeat_timeout_s=5.0, **FAST).verified
        with MavLink(url, signing_key=bytes(32)) as link:
            with pytest.raises(MissionTimeoutError) as info:
                upload_mission(link, 1, _mission(5, "ardupilot"), heartbeat_timeout_s=1.5, **FAST)
            assert "no heartbeat from system 1" in str(info.value)
            assert "signature check" in str(info.value) and "wrong signing key" in str(info.value)
        with MavLink(url) as link:  # no key: we hear the rover, it ignores us
            link.wait_heartbeat(1, 5.0)
            with pytest.raises(MissionTimeoutError) as info:
                upload_mission(link, 1, _mission(5, "ardupilot"), timeout_s=0.1, retries=1)
            assert "MISSION_REQUEST 0" in str(info.value) and "no signing key" in str(info.value)


def test_a_key_for_a_rover_that_does_not_sign_is_named():
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url, signing_key=KEY) as link:
            with pytest.raises(MissionTimeoutError, match="the vehicle does not sign"):
                upload_mission(link, 1, _mission(5, "ardupilot"), heartbeat_timeout_s=1.5, **FAST)


def test_a_key_file_is_32_bytes_64_hex_digits_or_a_passphrase(tmp_path):
    import hashlib

    raw, hexed, phrase = tmp_path / "raw", tmp_path / "hex", tmp_path / "phrase"
    raw.write_bytes(KEY)
    hexed.write_text(KEY.hex() + "\n")
    phrase.write_text("correct horse\n")
    assert load_signing_key(raw) == KEY == load_signing_key(hexed)
    assert load_signing_key(phrase) == hashlib.sha256(b"correct horse").digest()
    (tmp_path / "empty").write_text("  \n")
    with pytest.raises(ValueError, match="empty key"):
        load_signing_key(tmp_path / "empty")
    with pytest.raises(ValueError, match="signing key file .*none"):
        load_signing_key(tmp_path / "none")
