"""The argparse types of mtusp.app.argtypes: numbers checked where they enter, refused in one line
naming the value and its unit (argparse's exit 2)."""

from __future__ import annotations

import argparse
import math

import pytest

from mtusp.app.argtypes import non_negative, positive


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="t")
    p.add_argument("--range", type=positive("metres"))
    p.add_argument("--share", type=positive("shares", at_most=1.0, note="the rest goes to the views"))
    p.add_argument("--gap", type=non_negative("metres"))
    return p


@pytest.mark.parametrize("argv, expected", [
    (["--range", "2.5"], ("range", 2.5)),
    (["--range", "1e-3"], ("range", 1e-3)),
    (["--share", "1"], ("share", 1.0)),
    (["--share", "0.25"], ("share", 0.25)),
    (["--gap", "0"], ("gap", 0.0)),
    (["--gap", "3"], ("gap", 3.0)),
])
def test_good_numbers_come_through_as_floats(argv, expected):
    name, value = expected
    got = getattr(_parser().parse_args(argv), name)
    assert isinstance(got, float) and got == value


@pytest.mark.parametrize("argv, message", [
    (["--range", "two"], "argument --range: 'two' is not a number of metres"),
    (["--range", "0"], "argument --range: '0' must be a positive number of metres"),
    (["--range", "-1"], "argument --range: '-1' must be a positive number of metres"),
    (["--range", "inf"], "argument --range: 'inf' must be a positive number of metres"),
    (["--range", "nan"], "argument --range: 'nan' must be a positive number of metres"),
    (["--share", "1.5"], "argument --share: '1.5' must be a number of shares in (0, 1] (the rest goes to the views)"),
    (["--share", "0"], "argument --share: '0' must be a number of shares in (0, 1] (the rest goes to the views)"),
    (["--share", "nan"], "argument --share: 'nan' must be a number of shares in (0, 1] (the rest goes to the views)"),
    (["--gap", "-0.1"], "argument --gap: '-0.1' must be a finite number of metres >= 0"),
    (["--gap", "inf"], "argument --gap: 'inf' must be a finite number of metres >= 0"),
    (["--gap", "x"], "argument --gap: 'x' is not a number of metres"),
])
def test_a_bad_number_is_one_line_naming_it_and_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        _parser().parse_args(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.strip().splitlines()[-1] == f"t: error: {message}", err


def test_each_call_makes_its_own_type():
    metres, seconds = positive("metres"), positive("seconds")
    with pytest.raises(argparse.ArgumentTypeError, match="seconds"):
        seconds("-1")
    assert metres("4") == 4.0 and math.isfinite(non_negative("s")("0"))
