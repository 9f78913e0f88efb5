"""mtusp.warmup: one call compiles every kernel a plan needs; the warm-up that loads them before a budget starts."""

from __future__ import annotations

import subprocess
import sys

import mtusp
from mtusp import jit
from mtusp.vehicle import VehicleModel
from mtusp.warmup import warm

_AFTER_WARM_UP = r"""
import time
import mtusp
from mtusp.warmup import warm_up
from mtusp.vehicle import rover_model
area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
warm = warm_up()
t = time.process_time()
mtusp.plan(area, [(0.5, 0.5), (5.5, 0.5)], 8.0, time_limit_s=None, iterations=1, seed=1, vehicle=rover_model())
print(warm, time.process_time() - t)
"""

_COLD = r"""
import time
import mtusp
from mtusp.vehicle import rover_model
area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
t = time.process_time()
mtusp.plan(area, [(0.5, 0.5), (5.5, 0.5)], 8.0, time_limit_s=None, iterations=1, seed=1, vehicle=rover_model())
print(time.process_time() - t)
"""


def test_after_the_warm_up_a_fresh_process_plans_without_loading_the_kernels():
    """CPU seconds (not wall: the machine may be busy) of the same one-iteration plan in a fresh
    process, cold and after the warm-up: the kernels' loading moves into the warm-up."""
    def run(code):
        return [float(x) for x in subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                                 check=True, timeout=120).stdout.split()]
    (cold,) = run(_COLD)
    warm_s, after = run(_AFTER_WARM_UP)
    assert warm_s > 0
    assert after < 0.6 * cold, (cold, after)


def test_a_plan_after_warm_compiles_nothing_more():
    """``warm()`` (run at install) covers every argument type the planner passes: a plan afterwards,
    a skid's or a car's (forward only, or with cusps), with its search, polylines, driven paths and
    check, adds no compiled signature (a new one would be compiled inside the plan's time budget)."""
    warm()
    dispatchers = jit.dispatchers()
    before = {name: len(d.signatures) for name, d in dispatchers.items()}
    # those called from Python (helpers called only by kernels compile inside them)
    assert all(before[n] for n in ("mtusp.kernels.scan_points", "mtusp.repairkernels.insert_best",
                                   "mtusp.visibility._segments_free", "mtusp.swept._chord_nearest",
                                   "mtusp.car._dp_kernel", "mtusp.dubins._sample_kernel")), before
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    cars = [VehicleModel(steering="car", turn_radius_m=1.0, clearance_m=0.0, can_reverse=rev) for rev in (True, False)]
    for finish, vehicle in (("free", None), ("start", None), ("start", cars[0]), ("free", cars[1])):
        res = mtusp.plan(area, [(1.5, 0.5), (2.5, 0.5)], 8.0, time_limit_s=None, iterations=20, seed=2,
                         finish=finish, vehicle=vehicle)
        assert res.report.ok and res.plan.vehicle.steering == ("skid" if vehicle is None else "car")
    assert {name: len(d.signatures) for name, d in dispatchers.items()} == before


_IMPORT_ALL = r"""
import importlib, pkgutil
import mtusp, mtusp.warmup
from mtusp import jit
def with_kernels():
    return sorted({name.rpartition(".")[0] for name in jit.dispatchers()})
before = with_kernels()
for m in pkgutil.iter_modules(mtusp.__path__):
    if m.name not in ("app", "__main__"):
        importlib.import_module("mtusp." + m.name)
print(before == with_kernels(), "car" in " ".join(before), ",".join(jit.unwarmed()) or "-")
"""


def test_the_warm_up_reaches_every_module_with_kernels():
    """What :func:`warm` warms is drawn from the kernels registered, not a list: importing the
    planner (as mtusp.warmup does) imports every planner module with kernels, and each has a warm-up."""
    out = subprocess.run([sys.executable, "-c", _IMPORT_ALL], capture_output=True, text=True, check=True,
                         timeout=120).stdout.split()
    assert out == ["True", "True", "-"], out
