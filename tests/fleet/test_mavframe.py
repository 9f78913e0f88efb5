"""fleet.mavframe: raw MAVLink frames on mtusp/fleet/<v>/mavlink, packed and unpacked."""

import pytest

from fleet.errors import RecordError
from fleet.mavframe import MAVLINK_HEADER, pack_mavlink, unpack_mavlink


def test_mavlink_framing_round_trip():
    raw = bytes(range(40))
    assert unpack_mavlink(pack_mavlink("tx", raw, 123456789)) == ("tx", 123456789, raw)
    assert unpack_mavlink(pack_mavlink("rx", raw, 5))[0] == "rx"
    with pytest.raises(RecordError):
        unpack_mavlink(b"\x00")


def test_the_bridge_names_its_direction_and_the_log_reads_it_back():
    packed = pack_mavlink("out", b"\xfd\x01", 7)
    assert len(packed) == MAVLINK_HEADER.size + 2 and packed[:1] == b"O"
    assert unpack_mavlink(packed) == ("tx", 7, b"\xfd\x01")
    assert unpack_mavlink(pack_mavlink("in", b"", 0)) == ("rx", 0, b"")  # anything but out/tx/send is "in"
