"""How the mock stores mission items: ArduPilot's AP_Mission packing, PX4's verbatim copy (no network)."""

from __future__ import annotations

import math
from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st

from fleet.mock import items as it
from fleet.mock.items import MissionItem

LAT, LON = 473977000, 85456000


def wp(seq: int, frame: int = 6, params=(0.0, 0.0, 0.0, 0.0), z: float = 0.0, command: int = 16,
       x: int = LAT, y: int = LON) -> MissionItem:
    return MissionItem(seq=seq, frame=frame, command=command, param1=params[0], param2=params[1],
                       param3=params[2], param4=params[3], x=x, y=y, z=z)


def test_ardupilot_int_frames_read_back_plain_and_unused_params_dropped():
    result, stored = it.store_ardupilot(wp(1, frame=6, params=(5.7, 3.0, 1.0, 90.0), z=12.345))
    assert result == it.MISSION_ACCEPTED
    assert stored.frame == 3                       # GLOBAL_RELATIVE_ALT_INT reads back as 3
    assert (stored.param1, stored.param2, stored.param3, stored.param4) == (5.0, 0.0, 0.0, 0.0)
    assert math.isclose(stored.z, 12.34, abs_tol=1e-5)   # int32 centimetres, truncated
    assert it.store_ardupilot(wp(1, frame=5))[1].frame == 0
    assert it.store_ardupilot(wp(1, frame=11))[1].frame == 10


def test_ardupilot_refusals_name_the_right_result():
    assert it.store_ardupilot(wp(1, frame=1))[0] == it.MISSION_UNSUPPORTED_FRAME      # LOCAL_NED
    assert it.store_ardupilot(wp(1, command=31337))[0] == it.MISSION_UNSUPPORTED
    assert it.store_ardupilot(wp(1, params=(math.nan, 0, 0, 0)))[0] == it.MISSION_INVALID_PARAM1
    assert it.store_ardupilot(wp(1, params=(0, 0, 0, math.nan)))[0] == it.MISSION_ACCEPTED  # yaw may be NaN
    assert it.store_ardupilot(wp(1, params=(0, math.inf, 0, 0)))[0] == it.MISSION_INVALID_PARAM2
    assert it.store_ardupilot(wp(1, x=91 * 10**7))[0] == it.MISSION_INVALID_PARAM5_X
    assert it.store_ardupilot(wp(1, z=math.nan))[0] == it.MISSION_INVALID_PARAM7
    assert it.store_ardupilot(wp(1, command=0))[0] == it.MISSION_INVALID


def test_ardupilot_non_location_commands_ignore_frame_and_position():
    speed = wp(2, frame=1, command=178, params=(1.0, 3.5, -1.0, 7.0), x=5, y=6, z=7.0)
    result, stored = it.store_ardupilot(speed)
    assert result == it.MISSION_ACCEPTED
    assert (stored.frame, stored.x, stored.y, stored.z) == (0, 0, 0, 0.0)
    assert (stored.param1, stored.param2, stored.param3, stored.param4) == (1.0, 3.5, -1.0, 0.0)


def test_px4_keeps_params_and_reports_int_frames_on_int_download():
    result, stored = it.store_px4(wp(0, frame=6, params=(1.0, 2.0, 3.0, 4.0)))
    assert result == it.MISSION_ACCEPTED
    assert (stored.param1, stored.param2, stored.param3, stored.param4) == (1.0, 2.0, 3.0, 4.0)
    assert stored.frame == 3
    assert it.px4_readback_frame(stored.frame, as_int=True) == 6
    assert it.px4_readback_frame(stored.frame, as_int=False) == 3
    assert it.store_px4(wp(0, frame=1))[0] == it.MISSION_UNSUPPORTED_FRAME


_floats = st.floats(min_value=-1e5, max_value=1e5, allow_nan=False, width=32)


# (commands 94 and 223 are left out: their x100 parameters drift by 0.01 the same way)
@settings(max_examples=300, deadline=None)
@given(command=st.sampled_from(sorted(it.KNOWN_COMMANDS - {94, 223})), frame=st.sampled_from([0, 2, 3, 5, 6, 10, 11]),
       params=st.tuples(_floats, _floats, _floats, _floats),
       x=st.integers(-90 * 10**7, 90 * 10**7), y=st.integers(-180 * 10**7, 180 * 10**7),
       z=st.floats(min_value=-8e4, max_value=8e4, allow_nan=False, width=32))
def test_ardupilot_storage_loses_information_once(command, frame, params, x, y, z):
    """Uploading what was downloaded changes nothing, except that the altitude may drop by 1 cm.

    The centimetre is real ArduPilot arithmetic: the stored int32 centimetres are read back as the
    float32 ``alt / 100.0f``, and ``z * 100.0f`` of that float can fall just below the integer.
    """
    item = MissionItem(seq=1, frame=frame, command=command, param1=params[0], param2=params[1],
                       param3=params[2], param4=params[3], x=x, y=y, z=z)
    result, stored = it.store_ardupilot(item)
    assert result == it.MISSION_ACCEPTED
    again_result, again = it.store_ardupilot(stored)
    assert again_result == it.MISSION_ACCEPTED
    assert replace(again, z=0.0) == replace(stored, z=0.0)
    cm = 0.01 + abs(stored.z) * 2.0 ** -22  # a centimetre, plus float32 spacing at that altitude
    assert 0.0 <= stored.z - again.z <= cm if stored.z >= 0 else 0.0 <= again.z - stored.z <= cm
