"""mission_io.paramvalue: what a parameter value is and when two are the same."""

import math

from mission_io.paramvalue import INTEGER_TYPES, ParamValue, f32, same_value

INT16, REAL32 = 4, 9


def test_integers_compare_whole_and_floats_as_float32():
    assert same_value(29.6, 30, INT16) and not same_value(29.4, 30, INT16)
    assert same_value(0.1, f32(0.1), REAL32) and not same_value(0.1, 0.1001, REAL32)
    assert same_value(math.nan, math.nan, REAL32) and not same_value(math.nan, 0.0, REAL32)
    assert same_value(1e6, 1e6 + 0.5, REAL32)  # printing noise, within 1e-6 relative


def test_a_value_names_its_type():
    v = ParamValue("WP_PIVOT_ANGLE", 30.0, INT16, 65535, 900)
    assert v.type_name == "INT16" and v.is_integer and INT16 in INTEGER_TYPES
    assert ParamValue("X", 0.0, 42, -1, 0).type_name == "type 42"
