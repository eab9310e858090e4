"""Compiled kernels (numba) and the one policy that says when they are used.

:mod:`.compiled` decides, per computation, whether the compiled kernels run;
:mod:`.plan_kernel` holds the planner's compiled stages and :mod:`.ik_kernel` the compiled
path IK. The kernels are plain array arithmetic: they import nothing of sprayplan, and
importing this package does not import numba.

May import: nothing of sprayplan but :mod:`sprayplan.errors` (it is the floor under
:mod:`sprayplan.kinematics` and :mod:`sprayplan.planning`, which both use it).
"""
