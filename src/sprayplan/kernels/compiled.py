"""Where the planner runs its compiled kernels (:mod:`sprayplan.kernels.plan_kernel`, numba).

The contract (the same on any IEEE-754 machine):

* the same input on the same installation gives the same bytes (serial, pool or Dask);
* across machines, BLAS kernels and kernel/NumPy choices the results agree within 1e-9 rad,
  1e-9 s and 1e-6 relative on figures, and every verify decision is the same;
* the kernels agree with the NumPy stages bit for bit where the project defines the
  arithmetic (the arc length's Gauss sums, summed left to right in both paths,
  :func:`sprayplan.kinematics.path.gauss_sum`; the stages' element-wise NumPy) and within
  :data:`~sprayplan.kernels.plan_kernel.AGREEMENT_RTOL` where they repeat SciPy's or NumPy's
  compiled loops (spline evaluation, norms), which another build may round otherwise. No stage
  calls BLAS, so no result depends on which BLAS kernel NumPy picks.

No compile inside a user's run: the kernels are compiled at install time by
``python -m sprayplan.warmup`` (every ``make`` target that installs runs it), which fills
numba's cache and writes
a stamp beside it (numba's version and a hash of the kernel sources, :func:`ready`). AUTO uses
the kernels only where that stamp matches; a process without it runs NumPy and never blocks
on a compile (the warm-up takes 61-74 s from an empty cache on a 2-core machine, 3 s with it
filled). ``sprayplan --version`` says whether they are in use and why.

The IK's backend setting (:class:`sprayplan.kinematics.ik.IKBackend`, ``settings.ik.backend``)
chooses them for a whole plan, as it chooses the compiled IK kernel:

* ``PINOCCHIO``: never (numba is not imported);
* ``COMPILED``: always (loaded on first use; compiled in this process if the warm-up has not
  run);
* ``AUTO``: where the warm-up's stamp matches (:func:`ready`), once loaded in this process, or
  once this process has planned :data:`AMORTISED_SAMPLES` path samples while numba runs
  already (the compiled IK), :data:`AMORTISED_SAMPLES_COLD` otherwise: loading them from the
  cache costs about 0.1 s once numba runs (0.3 s more to start it) and saves about 4 us per
  sample. A single plan in a fresh process never loads them.

Outside a plan (a path sampled or a pass run on its own) they are used once loaded. The choice
is held in a context variable for the duration of :func:`use`, so threads planning side by side
each keep their own. A plan reads it once, where it starts
(:func:`sprayplan.planning.stages.use`), and passes the chosen stages (NumPy or these kernels)
down as an argument; :func:`kernel` is read only where stages are chosen for a function called
without them (:func:`sprayplan.planning.stages.current`,
:func:`sprayplan.kinematics.path.path_stages`).
"""

from __future__ import annotations

import contextvars
import hashlib
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from types import ModuleType

__all__ = [
    "AMORTISED_SAMPLES",
    "AMORTISED_SAMPLES_COLD",
    "kernel",
    "loaded",
    "load",
    "choose",
    "ready",
    "stamp_path",
    "status",
    "use",
    "write_stamp",
]

#: The kernel sources whose compiled form the warm-up caches (their hash is in the stamp).
SOURCES = (
    "plan_kernel.py",
    "plan_kernel_generated.py",
    "spline_base.py",
    "spline_kernel.py",
    "ik_kernel.py",
    "film_kernel.py",
)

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
    """:mod:`sprayplan.kernels.plan_kernel` if this process has loaded it (and it agrees here)."""
    module = _MODULE[0]
    return module if isinstance(module, ModuleType) else None


def load() -> ModuleType | None:
    """Load the kernels (numba with them) once; ``None`` where they cannot repeat the bits.

    They are unusable where numba does not import, or where this process's NumPy or SciPy
    disagree with them beyond tolerance (:func:`sprayplan.kernels.plan_kernel.agrees`).
    """
    if _MODULE[0] is None:
        try:
            from . import plan_kernel
        except ImportError:
            _MODULE[0] = False
        else:
            _MODULE[0] = plan_kernel if plan_kernel.agrees() else False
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
    return load() if ready() else None


def stamp_path() -> Path:
    """The warm-up's stamp: in ``NUMBA_CACHE_DIR`` if set, else beside the kernels' cache."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    base = Path(folder) if folder else Path(__file__).resolve().parent / "__pycache__"
    return base / "sprayplan-kernels.stamp"


def _stamp_text() -> str | None:
    """What the stamp must hold here: numba's version and the sources' hash (``None``: no numba)."""
    try:
        version = metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None
    digest = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in SOURCES:
        digest.update((here / name).read_bytes())
    return f"numba {version}\nsources {digest.hexdigest()}\n"


def status() -> tuple[bool, str]:
    """``(ready, why)``: whether AUTO may load the compiled kernels, in words."""
    want = _stamp_text()
    if want is None:
        return False, "numba is not installed: NumPy stages and pinocchio's IK"
    path = stamp_path()
    try:
        have = path.read_text()
    except OSError:
        return False, (f"not built (no {path}): run `python -m sprayplan.warmup`; NumPy until then")
    if have != want:
        return False, ("built for other sources or another numba: run `python -m sprayplan.warmup`")
    return True, f"built ({path.parent}): AUTO uses them where they pay"


_READY: list[bool | None] = [None]


def ready() -> bool:
    """Whether the warm-up filled numba's cache for these sources (checked once a process)."""
    if _READY[0] is None:
        _READY[0] = status()[0]
    return bool(_READY[0])


def write_stamp() -> Path:
    """Write the stamp (the warm-up, once it has compiled every kernel)."""
    path = stamp_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(_stamp_text() or "")
    _READY[0] = None
    return path


def kernel() -> ModuleType | None:
    """The kernels of the computation in progress (``None``: NumPy).

    Read where the stages are chosen (:func:`sprayplan.planning.stages.current`), never by a
    stage itself.
    """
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
