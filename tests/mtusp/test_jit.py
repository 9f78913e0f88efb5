"""mtusp.jit: kernels stay plain Python until the first call of one, which compiles them all in place."""

import subprocess
import sys
from pathlib import Path

from mtusp import jit

ROOT = Path(__file__).resolve().parents[2]


def test_numba_loads_at_the_first_kernel_call_only():
    code = ("import sys\nimport numpy as np\nfrom mtusp import grid\n"
            "before = 'numba' in sys.modules\n"
            "stub = grid._label4\n"
            "labels, count = grid.components(np.array([[True, False, True]]))\n"
            "print(before, 'numba' in sys.modules, hasattr(stub, 'py_func') and not hasattr(stub, 'signatures'),"
            " len(grid._label4.signatures), count)\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "True", "1", "2"]


def _double_plus(x, y):
    return 2.0 * x + y


def test_a_compiled_copy_leaves_the_plain_function_in_place():
    space: dict = {}
    stub = jit.compiled_as(_double_plus, space, "_twice")
    assert space == {} and stub.__name__ == "_twice" and stub.py_func is _double_plus
    space["_twice"] = stub
    assert stub(3.0, 1.0) == 7.0  # the first call compiles, then calls the dispatcher
    assert hasattr(space["_twice"], "signatures") and len(space["_twice"].signatures) == 1
    assert _double_plus is globals()["_double_plus"] and not hasattr(_double_plus, "signatures")


def test_dispatchers_are_keyed_by_module_and_name():
    """Two modules' kernels of one name are two entries (by the bare name, one hid the other)."""
    space_a, space_b = {"__name__": "pkg.a"}, {"__name__": "pkg.b"}
    jit.compiled_as(_double_plus, space_a, "_same")
    jit.compiled_as(_double_plus, space_b, "_same")
    names = jit.dispatchers()
    assert names["pkg.a._same"] is space_a["_same"] and names["pkg.b._same"] is space_b["_same"]
    assert space_a["_same"] is not space_b["_same"] and "_same" not in names


def test_warm_runs_the_warmers_and_every_kernel_has_a_dispatcher():
    calls = []
    jit.warmer(lambda: calls.append(1))
    try:
        jit.warm()
    finally:
        jit._WARMERS.pop()
    assert calls == [1]
    import numba

    from mtusp import kernels  # noqa: F401  (its kernels register)

    names = jit.dispatchers()
    assert "mtusp.kernels.point_best" in names and "mtusp.grid._label4" in names
    assert all(isinstance(d, numba.core.registry.CPUDispatcher) for d in names.values())
