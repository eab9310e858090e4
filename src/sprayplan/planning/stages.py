"""The planner's stages behind one seam: NumPy, or the compiled kernels, chosen once per plan.

:class:`NumpyStages` holds the reference arithmetic of every stage that has a compiled kernel
(the finite differences, the speed limits, the look-ahead passes and their bounds, the space
filter, the time law, the output spline, the verify-and-tighten factors, the trajectory check)
and, through :class:`~sprayplan.kinematics.path.PathStages`, the path's arc length and
position spline. :class:`CompiledStages` repeats each with the kernels of
:mod:`sprayplan.kernels.plan_kernel`, within their contract (:mod:`sprayplan.kernels.compiled`:
the same bits on this installation), and hands the shapes its kernels do not take to NumPy.

:func:`use` chooses one of the two for a plan (the IK backend setting and the plan's size,
:func:`sprayplan.kernels.compiled.choose`), and the planner passes it down to every stage and
to the path; :func:`current` is the choice for a function called on its own (outside a plan:
the kernels once loaded). Nowhere else is the choice read.

May import: :mod:`sprayplan.kernels`, :mod:`sprayplan.kinematics.path`, :mod:`.filters`,
:mod:`.limits`, :mod:`.lookahead`, :mod:`.timing`.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
from scipy.interpolate import BSpline

from ..kernels import compiled
from ..kinematics.path import CompiledPathStages, PathStages
from . import filters, lookahead, timing
from .limits import LimitCheck, Limits, SpeedLimits, position_ratio

__all__ = ["CompiledStages", "NumpyStages", "current", "for_kernel", "use"]

Derivatives = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class NumpyStages(PathStages):
    """Every compiled stage's NumPy form (the reference arithmetic), and the path's."""

    def finite_differences(self, q: np.ndarray, dt: float) -> Derivatives:
        """:func:`sprayplan.planning.trajectory.finite_differences` of float samples ``q``."""
        m = len(q)
        qd = np.gradient(q, dt, axis=0) if m > 1 else np.zeros_like(q)
        qdd = np.zeros_like(q)
        qddd = np.zeros_like(q)
        if m >= 3:
            qdd[1:-1] = (q[2:] - 2 * q[1:-1] + q[:-2]) / dt**2
            qdd[0], qdd[-1] = qdd[1], qdd[-2]
        if m >= 4:
            qddd[2:-1] = (q[3:] - 3 * q[2:-1] + 3 * q[1:-2] - q[:-3]) / dt**3
            qddd[:2], qddd[-1] = qddd[2], qddd[-2]
        return qd, qdd, qddd

    def check(
        self, traj: Any, limits: Limits, robot=None, tcp_positions: np.ndarray | None = None
    ) -> LimitCheck:
        """:meth:`sprayplan.planning.trajectory.Trajectory.check` of trajectory ``traj``."""
        fwd = np.abs(np.diff(traj.q, axis=0)) / traj.dt if len(traj.q) > 1 else np.abs(traj.qd)
        vel = np.vstack([fwd, np.abs(traj.qd)]) if len(fwd) else np.abs(traj.qd)
        times = {}

        def worst(values: np.ndarray, limit: np.ndarray, name: str, t: np.ndarray) -> np.ndarray:
            ratio = values / limit
            if ratio.size:
                j = np.unravel_index(np.argmax(ratio), ratio.shape)
                times[name] = float(t[j[0]])
            return ratio.max(axis=0) if ratio.size else np.zeros(len(limit))

        tv = np.concatenate([traj.t[:-1], traj.t]) if len(fwd) else traj.t
        r_vel = worst(vel, limits.joint_velocity, "joint_velocity", tv)
        r_acc = worst(np.abs(traj.qdd), limits.joint_acceleration, "joint_acceleration", traj.t)
        r_jerk = None
        if limits.joint_jerk is not None:
            r_jerk = worst(np.abs(traj.qddd), limits.joint_jerk, "joint_jerk", traj.t)
        r_pos = None
        if limits.joint_lower is not None and limits.joint_upper is not None:
            ratio = position_ratio(traj.q, limits.joint_lower, limits.joint_upper)
            r_pos = worst(ratio, np.ones(traj.q.shape[1]), "joint_position", traj.t)
        sp = traj.tcp_speed(robot, tcp_positions)
        times["speed"] = float(traj.t[int(np.argmax(sp))])
        return LimitCheck(r_vel, r_acc, r_jerk, float(sp.max() / limits.speed), times, r_pos)

    def required_scale(
        self, q: np.ndarray, v: np.ndarray, dt: float, limits: Limits, jerk_boost: float
    ) -> tuple[np.ndarray, float, Derivatives | None]:
        """:func:`sprayplan.planning.refinement._required_scale` (its arguments and result)."""
        qd, qdd, qddd = self.finite_differences(np.asarray(q, dtype=float), dt)
        r_acc = np.max(np.abs(qdd) / limits.joint_acceleration, axis=1)
        fwd = np.abs(np.diff(q, axis=0)) / dt
        r_vel = np.max(
            np.maximum(np.abs(qd), np.vstack([fwd, fwd[-1:]])) / limits.joint_velocity, axis=1
        )
        f = np.ones(len(q))
        jerk_ratio = 0.0
        bad = r_acc > 1.0
        f[bad] = np.minimum(f[bad], 1.0 / r_acc[bad])
        bad = r_vel > 1.0
        f[bad] = np.minimum(f[bad], 1.0 / r_vel[bad] ** 2)
        if limits.joint_jerk is not None:
            r_j = np.max(np.abs(qddd) / limits.joint_jerk, axis=1)
            # the jerk finite difference at sample j spans j-2..j+1
            r_j = np.maximum(r_j, np.concatenate([r_j[1:], [0.0]]))
            bad = r_j > 1.0
            jerk_ratio = float(r_j.max()) if len(r_j) else 0.0
            f[bad] = np.minimum(f[bad], r_j[bad] ** (-2.0 / 3.0 * jerk_boost))
        sp = v / limits.speed
        bad = sp > 1.0
        f[bad] = np.minimum(f[bad], 1.0 / sp[bad] ** 2)
        return f, jerk_ratio, (qd, qdd, qddd)

    def tcp_speed_scale(self, fk: np.ndarray, dt: float, speed: float) -> np.ndarray:
        """:func:`sprayplan.planning.refinement._tcp_speed_scale`: (M,) factors on ``x``."""
        sp = np.linalg.norm(np.diff(fk, axis=0), axis=1) / (dt * speed)
        sp = np.maximum(np.append(sp, 0.0), np.insert(sp, 0, 0.0))  # both samples of a step
        return np.where(sp > 1.0, 1.0 / np.maximum(sp, 1.0) ** 2, 1.0)

    def tighten(
        self,
        v_cap: np.ndarray,
        accel_scale: np.ndarray,
        v_space: np.ndarray,
        s_samples: np.ndarray,
        s_out: np.ndarray,
        factor: np.ndarray,
        reach_back: float,
        reach_ahead: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:func:`sprayplan.planning.refinement._tighten`: the new cap and acceleration scale."""
        need = np.ones(len(s_samples))
        bad = np.flatnonzero(factor < 1.0)
        lo = np.searchsorted(s_samples, s_out[bad] - reach_back, side="left")
        hi = np.searchsorted(s_samples, s_out[bad] + reach_ahead, side="right")
        for j, a, b in zip(bad, lo, hi, strict=True):
            need[a:b] = np.minimum(need[a:b], factor[j])
        hit = need < 1.0
        x_cap = v_cap**2
        x_cap[hit] = np.minimum(x_cap[hit], v_space[hit] ** 2 * need[hit] * 0.99)
        scale = accel_scale.copy()
        scale[hit] *= need[hit] * 0.99
        return np.sqrt(x_cap), scale

    def speed_limits(
        self,
        s: np.ndarray,
        q: np.ndarray,
        spline: BSpline,
        a: np.ndarray,
        limits: Limits,
        sample_time: float,
        margin: float,
        jerk_level: np.ndarray | None,
    ) -> SpeedLimits:
        """:func:`sprayplan.planning.planner.speed_limits` at samples ``s`` (m,), ``q`` (m, n).

        ``a``: (n,) the acceleration aimed for [rad/s^2]; ``jerk_level`` as resolved there.
        """
        qdd_c = lookahead.constant_speed_accelerations(s, q, limits.speed)
        t_min = lookahead.minimum_times(qdd_c, a, sample_time)
        v_eq4 = lookahead.tangential_speed_limit(t_min, sample_time, limits.speed)
        dq, ddq = spline(s, 1), spline(s, 2)
        v_accel = np.minimum(v_eq4, lookahead.curvature_speed_limit(ddq, a))
        caps = [
            v_accel,
            lookahead.joint_velocity_speed_limit(dq, limits.joint_velocity * margin),
            # a hair below the desired speed: the TCP speed measured by FK of the output
            # joints then stays below it too
            np.full(len(s), limits.speed * (1.0 - 1e-6)),
        ]
        if jerk_level is not None:
            caps.append(lookahead.jerk_speed_limit(spline(s, 3), jerk_level))
        v_cap = np.minimum.reduce(caps)
        return SpeedLimits(qdd_c, t_min, v_eq4, v_cap, v_accel, dq, ddq)

    def spline_values(self, spline: BSpline, x: np.ndarray) -> np.ndarray:
        """``spline(x)``: the joints (M, n) of the joint spline at arc lengths ``x`` (M,)."""
        return spline(x)

    def pass_bounds(self, s: np.ndarray, lim: SpeedLimits, a_plan: np.ndarray) -> tuple:
        """What :meth:`plan_passes` needs in every round (NumPy: nothing; it finds its own)."""
        return ()

    def plan_passes(
        self,
        s: np.ndarray,
        v_cap: np.ndarray,
        accel_scale: np.ndarray,
        lim: SpeedLimits,
        bounds: tuple,
        a_plan: np.ndarray,
        ends: tuple[float, float],
    ) -> np.ndarray:
        """The exact look-ahead passes (stage 3) under the cap; returns the speed (m,) [m/s].

        ``accel_scale`` (m,) scales the acceleration ``a_plan`` (n,) sample by sample; ``ends``
        are the entry and exit speeds [m/s]; ``bounds`` from :meth:`pass_bounds`.
        """
        # a lowered acceleration also lowers the constant-speed limits that depend on it
        v_eff = np.minimum(v_cap, np.sqrt(accel_scale) * lim.v_accel)
        a = a_plan * accel_scale[:, None]
        x = lookahead.forward_pass(s, v_eff**2, lim.dq, lim.ddq, a, ends[0] ** 2)
        x = lookahead.backward_pass(s, x, lim.dq, lim.ddq, a, ends[1] ** 2)
        return np.sqrt(x)

    def space_filter(self, v: np.ndarray, half_width: int) -> np.ndarray:
        """:func:`sprayplan.planning.planner.space_filter`: the speed (m,) [m/s]."""
        return np.sqrt(np.maximum(filters.centred_moving_average(v**2, half_width), 0.0))

    def space_filter_capped(self, v: np.ndarray, half_width: int, v_cap: np.ndarray) -> np.ndarray:
        """:meth:`space_filter`, then at most ``v_cap`` (m,) [m/s]."""
        return np.minimum(self.space_filter(v, half_width), v_cap)

    def time_law(
        self,
        s: np.ndarray,
        v: np.ndarray,
        dt: float,
        window: int,
        v_start: float,
        v_end: float,
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """The time law at period ``dt`` [s] through the causal average of ``window`` samples.

        Returns:
            ``(s_f, v_f, m)``: arc length [m] and speed [m/s] after the filter (its delay
            included, ``m + window - 1`` samples) and ``m``, the samples before it.
        """
        t_k = timing.sample_times(s, v)
        t_out, s_out, v_out = timing.resample(t_k, s, v, dt)
        s_f = filters.causal_moving_average(s_out, window, s[0], s[-1], v_start * dt, v_end * dt)
        v_f = filters.causal_moving_average(v_out, window, v_start, v_end)
        return s_f, v_f, len(s_out)


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only float64 copy of ``a``: the limits' own kind of array.

    Whatever a caller's ``Limits`` holds, the compiled check then has one signature (numba
    compiles one per combination of writable and read-only arguments; the warm-up builds
    this one).
    """
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class CompiledStages(CompiledPathStages, NumpyStages):
    """:class:`NumpyStages` by the compiled kernels: the same numbers (see the module).

    Attributes:
        kernel: :mod:`sprayplan.kernels.plan_kernel`, loaded. Shapes its kernels do not take
            (too few samples, another number of dimensions) go to the NumPy form.
    """

    def finite_differences(self, q: np.ndarray, dt: float) -> Derivatives:
        """:meth:`NumpyStages.finite_differences`, compiled from 4 samples of a 2-D ``q``."""
        if len(q) < 4 or q.ndim != 2:
            return super().finite_differences(q, dt)
        q = np.ascontiguousarray(q)
        qd, qdd, qddd = np.empty_like(q), np.empty_like(q), np.empty_like(q)
        self.kernel.finite_differences(q, float(dt), 2.0 * dt, dt**2, dt**3, qd, qdd, qddd)
        return qd, qdd, qddd

    def check(
        self, traj: Any, limits: Limits, robot=None, tcp_positions: np.ndarray | None = None
    ) -> LimitCheck:
        """:meth:`NumpyStages.check` compiled (from 2 samples)."""
        if len(traj.q) < 2:
            return super().check(traj, limits, robot, tcp_positions)
        M, n = traj.q.shape
        vel, acc, jerk, pos_r = (np.empty(n) for _ in range(4))
        args = np.empty(4, dtype=np.int64)
        has_jerk = limits.joint_jerk is not None
        has_pos = limits.joint_lower is not None and limits.joint_upper is not None
        self.kernel.check(
            *(np.require(a, float, ["C", "W"]) for a in (traj.q, traj.qd, traj.qdd, traj.qddd)),
            float(traj.dt),
            _read_only(limits.joint_velocity),
            _read_only(limits.joint_acceleration),
            _read_only(limits.joint_jerk if has_jerk else np.empty(0)),
            _read_only(limits.joint_lower if has_pos else np.zeros(n)),
            _read_only(limits.joint_upper if has_pos else np.zeros(n)),
            has_pos,
            vel,
            acc,
            jerk,
            pos_r,
            args,
        )
        row = int(args[0]) // n  # of the stacked forward and central differences
        times = {"joint_velocity": float(traj.t[row if row < M - 1 else row - (M - 1)])}
        times["joint_acceleration"] = float(traj.t[int(args[1]) // n])
        if has_jerk:
            times["joint_jerk"] = float(traj.t[int(args[2]) // n])
        if has_pos:
            times["joint_position"] = float(traj.t[int(args[3]) // n])
        if tcp_positions is None and robot is not None:
            tcp_positions = robot.fk_positions(traj.q)
        peak = np.empty(2)
        self.kernel.speed_peak(
            np.ascontiguousarray(traj.position if tcp_positions is None else tcp_positions),
            float(traj.dt),
            peak,
        )
        times["speed"] = float(traj.t[int(peak[1])])
        return LimitCheck(
            vel,
            acc,
            jerk if has_jerk else None,
            float(peak[0] / limits.speed),
            times,
            pos_r if has_pos else None,
        )

    def required_scale(
        self, q: np.ndarray, v: np.ndarray, dt: float, limits: Limits, jerk_boost: float
    ) -> tuple[np.ndarray, float, Derivatives | None]:
        """:meth:`NumpyStages.required_scale` compiled (the jerk term's power by NumPy).

        The factors have the same bits; the derivatives are left to the output (``None``: the
        rounds before the last do not need them), and the jerk ratio is exact where it exceeds
        1 (only there does it act).
        """
        if len(q) < 4:
            return super().required_scale(q, v, dt, limits, jerk_boost)
        q = np.ascontiguousarray(q, dtype=float)
        f, r_j = np.empty(len(q)), np.empty(len(q))
        jerk = np.empty(0) if limits.joint_jerk is None else limits.joint_jerk
        self.kernel.required_factor(
            q,
            np.ascontiguousarray(v, dtype=float),
            dt,
            2.0 * dt,
            dt**2,
            dt**3,
            limits.joint_acceleration,
            limits.joint_velocity,
            jerk,
            float(limits.speed),
            f,
            r_j,
        )
        jerk_ratio = 0.0
        if limits.joint_jerk is not None:
            r_j = np.maximum(r_j, np.concatenate([r_j[1:], [0.0]]))
            bad = r_j > 1.0
            jerk_ratio = float(r_j.max()) if len(r_j) else 0.0
            f[bad] = np.minimum(f[bad], r_j[bad] ** (-2.0 / 3.0 * jerk_boost))
        return f, jerk_ratio, None

    def tcp_speed_scale(self, fk: np.ndarray, dt: float, speed: float) -> np.ndarray:
        """:meth:`NumpyStages.tcp_speed_scale` compiled (from 2 samples)."""
        if len(fk) < 2:
            return super().tcp_speed_scale(fk, dt, speed)
        out = np.empty(len(fk))
        self.kernel.tcp_speed_scale(np.ascontiguousarray(fk, dtype=float), dt * speed, out)
        return out

    def tighten(
        self,
        v_cap: np.ndarray,
        accel_scale: np.ndarray,
        v_space: np.ndarray,
        s_samples: np.ndarray,
        s_out: np.ndarray,
        factor: np.ndarray,
        reach_back: float,
        reach_ahead: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`NumpyStages.tighten` compiled."""
        cap, scale = np.empty(len(s_samples)), np.empty(len(s_samples))
        self.kernel.tighten(
            *(np.ascontiguousarray(a, dtype=float) for a in (v_cap, accel_scale, v_space)),
            *(np.ascontiguousarray(a, dtype=float) for a in (s_samples, s_out, factor)),
            float(reach_back),
            float(reach_ahead),
            cap,
            scale,
        )
        return cap, scale

    def speed_limits(
        self,
        s: np.ndarray,
        q: np.ndarray,
        spline: BSpline,
        a: np.ndarray,
        limits: Limits,
        sample_time: float,
        margin: float,
        jerk_level: np.ndarray | None,
    ) -> SpeedLimits:
        """:meth:`NumpyStages.speed_limits` compiled."""
        m, n = q.shape
        dq, ddq = self._spline_values(spline, s, 1), self._spline_values(spline, s, 2)
        d3q = dq if jerk_level is None else self._spline_values(spline, s, 3)
        jerk = np.empty(0) if jerk_level is None else np.ascontiguousarray(jerk_level, dtype=float)
        qdd_c, t_min = np.empty((m, n)), np.empty((m, n))
        v_eq4, v_accel, v_cap, x_jerk = (np.empty(m) for _ in range(4))
        self.kernel.speed_limits(
            np.ascontiguousarray(s),
            np.ascontiguousarray(q, dtype=float),
            dq,
            ddq,
            d3q,
            np.ascontiguousarray(a, dtype=float),
            np.ascontiguousarray(limits.joint_velocity * margin, dtype=float),
            jerk,
            float(limits.speed),
            float(limits.speed**2),
            float(sample_time),
            float(limits.speed * (1.0 - 1e-6)),
            qdd_c,
            t_min,
            v_eq4,
            v_accel,
            v_cap,
            x_jerk,
        )
        if jerk_level is not None:
            v_cap = np.minimum(v_cap, np.cbrt(x_jerk))
        return SpeedLimits(qdd_c, t_min, v_eq4, v_cap, v_accel, dq, ddq)

    def _spline_values(self, spline: BSpline, x: np.ndarray, nu: int = 0) -> np.ndarray:
        """``spline(x, nu)`` (joints (M, n)) by the compiled evaluation: the same bits."""
        c = np.ascontiguousarray(spline.c.reshape(len(spline.c), -1), dtype=float)
        out = np.empty((len(x), c.shape[1]))
        self.kernel.bspline_eval(
            spline.t, c, spline.k, np.ascontiguousarray(x, dtype=float), nu, out
        )
        return out

    def spline_values(self, spline: BSpline, x: np.ndarray) -> np.ndarray:
        """:meth:`NumpyStages.spline_values` compiled."""
        return self._spline_values(spline, x)

    def pass_bounds(self, s: np.ndarray, lim: SpeedLimits, a_plan: np.ndarray) -> tuple:
        """The compiled passes' bounds at full acceleration, for every round: 6 (m, n)."""
        s = np.ascontiguousarray(s, dtype=float)
        a_plan = np.ascontiguousarray(a_plan, dtype=float)
        bounds = tuple(np.empty(lim.dq.shape) for _ in range(6))
        self.kernel.pass_bounds(s, lim.dq, lim.ddq, a_plan, lookahead.TINY, *bounds)
        return bounds

    def plan_passes(
        self,
        s: np.ndarray,
        v_cap: np.ndarray,
        accel_scale: np.ndarray,
        lim: SpeedLimits,
        bounds: tuple,
        a_plan: np.ndarray,
        ends: tuple[float, float],
    ) -> np.ndarray:
        """:meth:`NumpyStages.plan_passes` compiled, in one call."""
        v_pass = np.empty(len(s))
        self.kernel.plan_passes(
            np.ascontiguousarray(s, dtype=float), v_cap, accel_scale, lim.v_accel, *bounds,
            np.ascontiguousarray(a_plan, dtype=float), ends[0] ** 2, ends[1] ** 2,
            lookahead.TINY, v_pass,
        )  # fmt: skip
        return v_pass

    def space_filter(self, v: np.ndarray, half_width: int) -> np.ndarray:
        """:meth:`NumpyStages.space_filter` compiled (a 1-D ``v``)."""
        if np.ndim(v) != 1:
            return super().space_filter(v, half_width)
        out = np.empty(len(v))
        self.kernel.space_filter(np.ascontiguousarray(v, dtype=float), int(half_width), out)
        return out

    def space_filter_capped(self, v: np.ndarray, half_width: int, v_cap: np.ndarray) -> np.ndarray:
        """:meth:`NumpyStages.space_filter_capped` compiled, in one call."""
        out = np.empty(len(v))
        self.kernel.space_filter_capped(v, half_width, v_cap, out)
        return out

    def time_law(
        self,
        s: np.ndarray,
        v: np.ndarray,
        dt: float,
        window: int,
        v_start: float,
        v_end: float,
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """:meth:`NumpyStages.time_law` compiled (from 2 samples)."""
        if len(s) < 2:
            return super().time_law(s, v, dt, window, v_start, v_end)
        s, v = np.ascontiguousarray(s, dtype=float), np.ascontiguousarray(v, dtype=float)
        t_k = np.empty(len(s))
        self.kernel.sample_times(s, v, t_k)
        m = timing.output_samples(float(t_k[-1]), dt)
        w = max(1, int(window))
        s_f, v_f = np.empty(m + w - 1), np.empty(m + w - 1)
        self.kernel.time_law(s, v, t_k, dt, w, v_start, v_end, v_start * dt, v_end * dt, s_f, v_f)
        return s_f, v_f, m


#: The NumPy stages (they hold nothing).
NUMPY = NumpyStages()


@functools.cache
def _compiled(kernel: ModuleType) -> CompiledStages:
    return CompiledStages(kernel)


def for_kernel(kernel: ModuleType | None) -> NumpyStages:
    """The stages that run ``kernel`` (:mod:`~sprayplan.kernels.plan_kernel`; ``None``: NumPy)."""
    return NUMPY if kernel is None else _compiled(kernel)


def current() -> NumpyStages:
    """The stages of the computation in progress: the plan's, else the kernels once loaded.

    For a stage called on its own (:func:`sprayplan.kernels.compiled.kernel`).
    """
    return for_kernel(compiled.kernel())


@contextmanager
def use(backend: object, samples: int = 0) -> Iterator[NumpyStages]:
    """Choose the stages of one plan and yield them (:func:`sprayplan.kernels.compiled.use`).

    ``backend``: the IK backend setting (``IKBackend`` or its value); ``samples``: the plan's
    path samples, towards AUTO's amortisation. Within the block, a function called without
    the stages (:func:`current`) gets the same ones.
    """
    with compiled.use(backend, samples) as kernel:
        yield for_kernel(kernel)
