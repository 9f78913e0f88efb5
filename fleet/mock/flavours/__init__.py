"""The mock's flavours, one module each; :func:`personality_of` finds a flavour's :class:`Personality`.

Adding a flavour: a :class:`~fleet.mock.personality.Flavour` member, a module here that fills in
its ``PERSONALITY`` (as :mod:`.ardupilot` and :mod:`.px4` do) and its line in ``PERSONALITIES``;
nothing else in the mock changes.
"""

from __future__ import annotations

from fleet.mock.flavours import ardupilot, px4
from fleet.mock.personality import Flavour, Personality, parse_flavour

PERSONALITIES: dict[Flavour, Personality] = {p.flavour: p for p in (ardupilot.PERSONALITY, px4.PERSONALITY)}


def personality_of(flavour: str) -> Personality:
    """The personality of ``flavour`` (a :class:`Flavour` or its string); unknown: MockSpecError."""
    return PERSONALITIES[parse_flavour(flavour)]
