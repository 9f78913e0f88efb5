"""MAVLink 2 signing: with a key the rover obeys only correctly signed messages and signs its own."""

from __future__ import annotations

import hashlib

import pytest

from fleet.mock import MockFleet, MockSpecError, RoverSpec, load_signing_key

KEY = hashlib.sha256(b"mtusp mock rover test").digest()
HOME = dict(home_lat_deg=47.3977, home_lon_deg=8.5456)


def test_unsigned_and_wrongly_signed_commands_are_refused(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)], signing_key=KEY) as fleet:
        url = fleet.rovers[0].url
        good = gcs(url, key=KEY, sysid=245)
        unsigned = gcs(url, sysid=246)
        wrong = gcs(url, key=hashlib.sha256(b"not the key").digest(), sysid=247)
        hb = good.recv("HEARTBEAT", 3, sysid=1)
        assert hb is not None and hb._signed          # the rover signs, and the signature checks out
        for g in (unsigned, wrong):
            g.heartbeat()
            assert g.command(1, 400, 1, timeout=0.7) is None          # no ACK: the arm was dropped
            g.mav.mission_request_list_send(1, 1, 0)
            assert g.recv("MISSION_COUNT", 0.4) is None
        assert good.recv("HEARTBEAT", 2, cond=lambda m: not m.base_mode & 128, sysid=1) is not None
        assert good.command(1, 400, 1).result == 0
        assert good.recv("HEARTBEAT", 2, cond=lambda m: m.base_mode & 128, sysid=1) is not None
        # what the others hear of the rover is signed with a key they do not have: they accept none of it
        assert wrong.recv("HEARTBEAT", 1.2, sysid=1) is None
        # a replayed signed command (same signature timestamp) is refused
        frame = good.mav.command_long_encode(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0).pack(good.mav)
        good.conn.write(frame)
        assert good.recv("COMMAND_ACK", 2, cond=lambda m: m.command == 400, sysid=1).result == 0
        good.conn.write(frame)
        assert good.recv("COMMAND_ACK", 0.7, cond=lambda m: m.command == 400, sysid=1) is None


def test_key_file_forms(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    hexed = tmp_path / "hex.key"
    hexed.write_text(KEY.hex() + "\n")
    phrase = tmp_path / "phrase.key"
    phrase.write_text("  correct horse battery staple\n")
    assert load_signing_key(raw) == KEY
    assert load_signing_key(hexed) == KEY
    assert load_signing_key(phrase) == hashlib.sha256(b"correct horse battery staple").digest()
    empty = tmp_path / "empty.key"
    empty.write_text("\n")
    with pytest.raises(MockSpecError, match="empty"):
        load_signing_key(empty)
    with pytest.raises(MockSpecError, match="missing.key"):
        load_signing_key(tmp_path / "missing.key")
    with pytest.raises(MockSpecError, match="32 bytes"):
        MockFleet.spawn([RoverSpec(sysid=1, **HOME)], signing_key=b"short")
