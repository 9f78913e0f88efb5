"""Scenario files for the tests of ``mtusp run``: mock rovers by URL on a bundled map."""

from __future__ import annotations


def write_scenario(path, rovers, *, map_name: str = "empty-32-32", run_timeout_s: float = 60.0,
                   extra_planner: str = "", ids=None, sysids=None) -> str:
    """A scenario TOML at ``path`` for ``rovers`` (``fleet.mock.MockRover``; ids ``ids`` or r<sysid>;
    ``sysids`` to name other system ids than the rovers' own)."""
    from fleet.zconfig import free_tcp_port

    ids = ids or [f"r{r.sysid}" for r in rovers]
    sysids = sysids or [r.sysid for r in rovers]
    vehicles = "".join(f'[[vehicles]]\nid = "{vid}"\nurl = "{r.url}"\nsysid = {sid}\n'
                       for vid, r, sid in zip(ids, rovers, sysids))
    path.write_text(f"""map = "{map_name}"
[origin]
lat_deg = 47.397742
lon_deg = 8.545594
alt_m = 488.0
[planner]
sensor_range_m = 10.0
plan_seconds = 1.0
run_timeout_s = {run_timeout_s}
{extra_planner}
[zenoh]
listen = ["tcp/127.0.0.1:{free_tcp_port()}"]
{vehicles}""")
    return str(path)
