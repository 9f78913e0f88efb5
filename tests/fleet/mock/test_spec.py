"""A rover's spec and signing key checked where they enter: one clear error naming the field."""

from __future__ import annotations

import hashlib

import pytest

from fleet.mock import MockFleet, MockSpecError, RoverSpec
from fleet.mock import MockFleet, MockSpecError, RoverSpec, load_signing_key


LAT, LON = 47.3977, 8.5456
KEY = hashlib.sha256(b"mtusp mock rover test").digest()
HOME = dict(home_lat_deg=47.3977, home_lon_deg=8.5456)


def test_spec_is_validated_where_it_enters():
    with pytest.raises(MockSpecError, match="sysid"):
        RoverSpec(sysid=0, home_lat_deg=LAT, home_lon_deg=LON)
    with pytest.raises(MockSpecError, match="home_lat_deg"):
        RoverSpec(sysid=1, home_lat_deg=95.0, home_lon_deg=LON)
    with pytest.raises(MockSpecError, match="time_scale"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=0)
    with pytest.raises(MockSpecError, match="flavour"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, flavour="inav")
    with pytest.raises(MockSpecError, match="loss"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, loss=1.0)
    with pytest.raises(MockSpecError, match="in_place"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, flavour="px4", upload_commit="in_place")
    with pytest.raises(MockSpecError, match="sysids must differ"):
        MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON)] * 2)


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
