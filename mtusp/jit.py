"""Compiled kernels, loaded lazily: the :func:`kernel` decorator every compiled loop of the planner wears.

A kernel is a plain Python function numba can compile (``njit(cache=True)``). Until the first call of
any kernel it stays the Python function behind a stub; that call imports numba and puts each kernel's
numba dispatcher in the place of the stub, under the kernel's own name in its own module (a kernel
calls the kernels it uses by their global names, so numba finds their dispatchers there when it
compiles). Processes that never plan (bridges, plan-file readers) never import numba.

Compiled code is cached on disk: the first run on a machine compiles (a few seconds), later runs
load it. This module imports nothing of the planner; the modules with kernels import it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable


@dataclass
class _Kernel:
    """One kernel: its Python body, the namespace and name its dispatcher goes to, its numba options."""

    fn: Callable
    namespace: dict
    name: str
    options: dict = field(default_factory=dict)
    done: bool = False

    @property
    def qualified_name(self) -> str:
        """``module.name``: the module whose namespace the dispatcher goes to (two modules may each have
        a kernel of one name)."""
        return f"{self.namespace.get('__name__', self.fn.__module__)}.{self.name}"


_KERNELS: list[_Kernel] = []  # in definition order (a kernel calls only those before it)
_WARMERS: list[Callable[[], None]] = []  # each module's warm-up (see :func:`warmer`)


def kernel(fn: Callable | None = None, *, nogil: bool = False):
    """A kernel, compiled by numba at the first call of any kernel; its module's global of its name
    becomes its numba dispatcher then. ``@kernel(nogil=True)`` releases the GIL while it runs (for one
    that threads run side by side)."""
    if fn is None:
        return lambda f: kernel(f, nogil=nogil)
    return compiled_as(fn, fn.__globals__, fn.__name__, nogil=nogil)


def compiled_as(fn: Callable, namespace: dict, name: str, *, nogil: bool = False) -> Callable:
    """A compiled copy of the plain function ``fn`` under ``name`` in ``namespace`` (a module's
    ``globals()``), for kernels of that module to call; ``fn`` itself stays plain Python where it is
    defined. Returns the stub that stands in ``namespace`` until the first call compiles."""
    entry = _Kernel(fn, namespace, name, {"nogil": True} if nogil else {})
    _KERNELS.append(entry)

    def first_call(*args):
        compile_all()
        return namespace[name](*args)
    first_call.__name__, first_call.__doc__, first_call.py_func = name, fn.__doc__, fn
    return first_call


def compile_all() -> None:
    """Put each kernel's numba dispatcher in its place (it compiles, or loads from the cache, on its first call)."""
    import numba

    for entry in _KERNELS:
        if not entry.done:
            entry.namespace[entry.name] = numba.njit(cache=True, **entry.options)(entry.fn)
            entry.done = True


def dispatchers() -> dict[str, Any]:
    """Each kernel's numba dispatcher by its qualified name, ``module.name`` (compiling none: they compile
    on their first call)."""
    compile_all()
    return {entry.qualified_name: entry.namespace[entry.name] for entry in _KERNELS}


def warmer(fn: Callable[[], None]) -> Callable[[], None]:
    """Register a module's warm-up: a function calling its kernels with every argument type the planner
    passes them, so that :func:`warm` compiles (or loads) them all before a plan needs them."""
    _WARMERS.append(fn)
    return fn


def unwarmed() -> list[str]:
    """The modules imported so far that have kernels but registered no warm-up (:func:`warm` misses them)."""
    warmed = {fn.__module__ for fn in _WARMERS}
    return sorted({entry.qualified_name.rpartition(".")[0] for entry in _KERNELS} - warmed)


def warm() -> None:
    """Compile (or load) the kernels of every module imported so far through their warm-ups."""
    compile_all()
    for fn in list(_WARMERS):
        fn()
