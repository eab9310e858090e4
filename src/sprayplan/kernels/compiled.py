"""Where the planner runs its compiled kernels (:mod:`sprayplan.kernels.plan_kernel`, numba).

The kernels repeat the NumPy and SciPy arithmetic of the code they replace, so a plan has the
same bits with or without them; they differ in speed and in what they cost to start. The IK's
backend setting (:class:`sprayplan.kinematics.ik.IKBackend`, ``settings.ik.backend``) chooses them for a
whole plan, as it chooses the compiled IK kernel:

* ``PINOCCHIO``: never (numba is not imported);
* ``COMPILED``: always (loaded on first use: about 20 ms from numba's cache once numba runs,
  0.3 s more to start numba in a fresh process, about 10 s to compile them the first time on
  an installation);
* ``AUTO``: once loaded in this process, or once this process has planned
  :data:`AMORTISED_SAMPLES` path samples while numba runs already (the compiled IK, which AUTO
  loads once it pays), :data:`AMORTISED_SAMPLES_COLD` otherwise: loading them costs about
  0.1 s from numba's cache once numba runs (0.3 s more to start it) and saves about 4 us per
  sample (about 9 ms a plan of the paper's 2292 samples). Never where numba cannot cache
  them (it would compile them, about 15 s, in the process). A single plan in a fresh process
  never loads them.

Outside a plan (a path sampled or a pass run on its own) they are used once loaded. The choice
is held in a context variable for the duration of :func:`use`, so threads planning side by side
each keep their own.
"""

from __future__ import annotations

import contextvars
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

__all__ = [
    "AMORTISED_SAMPLES",
    "AMORTISED_SAMPLES_COLD",
    "kernel",
    "loaded",
    "load",
    "choose",
    "use",
]

#: Path samples planned in a process where numba runs after which AUTO loads the kernels.
AMORTISED_SAMPLES = 25_000
#: The same where numba does not run yet.
AMORTISED_SAMPLES_COLD = 100_000

#: The kernels for the computation in progress: a module, False (none), or None (no plan in
#: progress: :func:`loaded`).
_ACTIVE: contextvars.ContextVar[ModuleType | bool | None] = contextvars.ContextVar(
    "sprayplan_plan_kernel", default=None
)
_MODULE: list[ModuleType | bool | None] = [None]  # None: not tried; False: unusable here
_planned = [0]  # path samples planned in this process without the kernels (AUTO's count)


def loaded() -> ModuleType | None:
    """:mod:`sprayplan.kernels.plan_kernel` if this process has loaded it (and it is exact here)."""
    module = _MODULE[0]
    return module if isinstance(module, ModuleType) else None


def load() -> ModuleType | None:
    """Load the kernels (numba with them) once; ``None`` where they cannot repeat the bits.

    They are unusable where numba does not import, or where this process's NumPy, BLAS or
    SciPy round differently from the ones the kernels repeat
    (:func:`sprayplan.kernels.plan_kernel.exact`).
    """
    if _MODULE[0] is None:
        try:
            from . import plan_kernel
        except ImportError:
            _MODULE[0] = False
        else:
            _MODULE[0] = plan_kernel if plan_kernel.exact() else False
    return loaded()


def choose(backend: object, samples: int = 0) -> ModuleType | None:
    """The kernels a plan of ``samples`` path samples with IK backend ``backend`` uses.

    ``backend``: an ``IKBackend`` or its value. The samples count towards AUTO's amortisation.
    """
    value = getattr(backend, "value", backend)
    if value == "pinocchio":
        return None
    if value == "compiled":
        return load()
    if loaded() is not None:
        return loaded()
    _planned[0] += samples
    warm = "numba" in sys.modules
    if _planned[0] < (AMORTISED_SAMPLES if warm else AMORTISED_SAMPLES_COLD):
        return None
    try:
        from . import plan_kernel
    except ImportError:
        return None
    return load() if plan_kernel.CACHED else None


def kernel() -> ModuleType | None:
    """The kernels of the computation in progress (``None``: NumPy)."""
    active = _ACTIVE.get()
    if active is None:
        return loaded()
    return active if isinstance(active, ModuleType) else None


@contextmanager
def use(backend: object, samples: int = 0) -> Iterator[ModuleType | None]:
    """Run the block with the kernels :func:`choose` gives; yields them (or ``None``).

    ``backend`` and ``samples`` as for :func:`choose`.
    """
    module = choose(backend, samples)
    token = _ACTIVE.set(module if module is not None else False)
    try:
        yield module
    finally:
        _ACTIVE.reset(token)
