"""``--fence`` of ``mtusp upload``: the plan's keep-out zones as each autopilot's fence, its
start as its rally point (:func:`mission_io.fence.apply_fence`)."""

from __future__ import annotations

from mtusp.app.errors import CliError

FENCE_CHOICES = ("hold", "rtl", "report", "off")


def add_fence_option(p) -> None:
    p.add_argument("--fence", choices=FENCE_CHOICES, default=None,
                   help="the plan's keep-out zones go up as each autopilot's fence and its start as its rally "
                        "point, read back, FENCE_ENABLE 1 and FENCE_ACTION: what the autopilot does on a breach "
                        "(default hold when the plan has keep-out zones; off: leave fence and rally alone)")


def fence_step(args, plan, frame, timeout_s: float, retries: int, heartbeat_timeout_s: float):
    """The upload's fence step for ``args.fence`` (None: nothing to do)."""
    from mission_io.fence import FenceAction, apply_fence

    choice = args.fence or ("hold" if plan.keep_out else "off")
    if choice == "off":
        return None
    if not plan.keep_out:
        raise CliError(f"--fence {choice}: the plan has no keep-out zones (plan it with --keep-out FILE)")
    action = FenceAction(choice)
    starts = {v.id: tuple(v.waypoints[0]) for v in plan.vehicles}

    def apply(vehicle: str, link, sysid: int):
        return apply_fence(link, sysid, plan.keep_out, [starts[vehicle]], frame, action, vehicle=vehicle,
                           timeout_s=timeout_s, retries=retries, heartbeat_timeout_s=heartbeat_timeout_s)
    return FenceStep(apply)


class FenceStep:
    """The upload's fence step for one vehicle at a time (``step(vehicle, link, sysid) -> its line``); the
    parameters each vehicle's fence changed are kept in :attr:`changes` for its parameter record."""

    def __init__(self, apply) -> None:
        self._apply = apply
        self.changes: dict[str, tuple] = {}

    def __call__(self, vehicle: str, link, sysid: int) -> str:
        result = self._apply(vehicle, link, sysid)
        self.changes[vehicle] = result.changes
        return result.summary()
