"""Compiled kernels (numba) and the one policy that says when they are used.

:mod:`.compiled` decides, per computation, whether the compiled kernels run (the planner
turns that choice into one stages object per plan, :mod:`sprayplan.planning.stages`, and
passes it down);
:mod:`.plan_kernel` holds the planner's compiled stages, :mod:`.ik_kernel` the compiled
path IK and :mod:`.film_kernel` the film's deposition over a grid of cells. The kernels are
plain array arithmetic: they import nothing of sprayplan, and
importing this package does not import numba.

The contract, in three lines:

1. Same input, same installation: the same bytes (serial, pool or Dask).
2. Kernels vs NumPy, any machine or BLAS: within 1e-9 rad, 1e-9 s, 1e-6 relative; same verdicts.
3. No compile in a user's run: ``python -m sprayplan.warmup`` builds them (61-74 s cold, 3 s warm).

Bit for bit only where the project fixes the order (the arc length's Gauss sums); without the
warm-up's stamp AUTO runs NumPy and pinocchio.
A kernel stays only where its NumPy form is more than 2x slower on the paper's or the panel's
plan (``bench/kernels.py``): the arc length, speed limits, the fused passes and their bounds,
the space filter, the time law, the output, the trajectory check, and the IK.

May import: nothing of sprayplan but :mod:`sprayplan.errors` (it is the floor under
:mod:`sprayplan.kinematics` and :mod:`sprayplan.planning`, which both use it).
"""
