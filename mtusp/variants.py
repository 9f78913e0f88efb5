"""The plan document's variants as types: how a vehicle steers, which method planned, where routes end,
which cover the sets method plans on.

Each is an :class:`enum.StrEnum`, so a member equals its old string (``Steering.CAR == "car"``) and
writes itself as that string in JSON; :func:`parse` turns a value that enters from outside (a plan
file, a keyword argument, a scenario) into a member, and an unknown value into one
:class:`~mtusp.errors.PlanInputError` line naming the choices. This module is of the document layer:
it imports nothing of the planner.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TypeVar

from mtusp.errors import PlanInputError


class Steering(StrEnum):
    """skid: straight legs, turns in place; car: curvature at most ``1 / turn_radius_m``."""

    SKID = "skid"
    CAR = "car"


class Method(StrEnum):
    """views: lattice viewpoints, coverage-aware search (the default); tabu: relocate/exchange/2-opt
    Tabu search on a pruned maximal cover; paper: the paper's pairwise-interchange Tabu search on the
    full maximal cover."""

    VIEWS = "views"
    TABU = "tabu"
    PAPER = "paper"


class Finish(StrEnum):
    """Where the routes end: anywhere, or back at their starts."""

    FREE = "free"
    START = "start"

    @classmethod
    def refusal(cls, value: object, what: str) -> str:
        """The line :func:`parse` gives for an unknown ``value`` (the words this check has always had)."""
        return f"{what} {value!r} must be {' or '.join(repr(m.value) for m in cls)}"


class CoverKind(StrEnum):
    """The cover the sets methods (tabu, paper) plan on: maximal convex sets, or a disjoint partition
    (the paper's Figure 5)."""

    MAXIMAL = "maximal"
    DISJOINT = "disjoint"


E = TypeVar("E", bound=StrEnum)


def parse(kind: type[E], value: object, what: str) -> E:
    """``value`` as a member of ``kind``; raises :class:`PlanInputError` naming ``what`` and the choices
    (in the words of the kind's own ``refusal(value, what)`` where it has one)."""
    try:
        return kind(value)
    except ValueError:
        refusal = getattr(kind, "refusal", None)
        message = refusal(value, what) if refusal else f"unknown {what} {value!r}; choose from {', '.join(kind)}"
        raise PlanInputError(message) from None


def choices(kind: type[StrEnum]) -> tuple[str, ...]:
    """The members' strings, for a command line's ``choices``."""
    return tuple(m.value for m in kind)
