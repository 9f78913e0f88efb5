"""A plan's time budget on a busy machine: what its deadline cut, and the fixed cost paid early.

:func:`cuts` names what a deadline took from a plan (the finer viewpoint levels of the set-up,
the search, planning on merged cells), for the log line of a plan that is late or cut short:
where the machine is too slow for the budget, the plan that is ready by the deadline is the
plan, and the log says so.

The warm-up that pays the compiled kernels' loading before a budget starts is
:func:`mtusp.warmup.warm_up` (it plans, so it sits above the planner; this module sits below it).
"""

from __future__ import annotations


def cuts(*, complete_setup: bool, candidates: int, iterations: int, merged: int) -> tuple[str, ...]:
    """What a deadline cut: ``complete_setup`` False when the set-up stopped before the lattice's finest
    level (``candidates`` kept); ``iterations`` the search made; ``merged`` the factor by which cells
    were merged to fit the budget (1: none)."""
    out = []
    if merged > 1:
        out.append(f"planned on cells {merged} x {merged} merged")
    if not complete_setup:
        out.append(f"the set-up stopped before the finest viewpoint levels ({candidates} candidates kept)")
    if iterations == 0:
        out.append("no search: the first plan is the plan")
    return tuple(out)
