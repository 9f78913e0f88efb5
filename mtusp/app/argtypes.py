"""Argparse types shared by the commands: numbers checked where they enter, named in the user's words."""

from __future__ import annotations

import argparse
import math
from typing import Callable


def _number(text: str, unit: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of {unit}") from None


def positive(unit: str, *, at_most: float | None = None, note: str = "") -> Callable[[str], float]:
    """A type for a positive, finite number of ``unit`` (``at_most`` caps it; ``note`` says why)."""

    def parse(text: str) -> float:
        value = _number(text, unit)
        if at_most is not None and not (0 < value <= at_most):
            raise argparse.ArgumentTypeError(f"{text!r} must be a number of {unit} in (0, {at_most:g}]"
                                             + (f" ({note})" if note else ""))
        if not (value > 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"{text!r} must be a positive number of {unit}")
        return value

    return parse


def non_negative(unit: str) -> Callable[[str], float]:
    """A type for a finite number of ``unit`` that may be 0."""

    def parse(text: str) -> float:
        value = _number(text, unit)
        if not (value >= 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"{text!r} must be a finite number of {unit} >= 0")
        return value

    return parse
