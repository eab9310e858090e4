"""What a controller program is made from, what a writer writes and what a reader reads back.

:class:`ControllerInput` is the planned motion (URDF joint positions at the output period,
the gun's commanded switching times, the samples that must be knots); :class:`Units` maps
URDF joint positions to the controller's (``sign * q + offset``, in deg or rad) and rounds
them as printed; :class:`ProgramData` is what a language's writer prints and
:class:`ParsedProgram` what its reader gives back from the text.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from ...controller import ControllerSettings
from ...errors import OutputError
from ...kinematics.robot import Robot
from ...planning.limits import Limits
from ...planning.trajectory import Trajectory

__all__ = [
    "planning_limits",
    "ControllerInput",
    "Units",
    "GunCommand",
    "ProgramData",
    "ParsedProgram",
    "reference_samples",
]


def _frozen(a: np.ndarray, dtype: type = float) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ControllerInput:
    """The planned motion a controller program is made from.

    Attributes:
        t: (M,) sample times [s], ``t[k] = k dt``.
        q: (M, n) joint positions [rad, URDF convention].
        joint_names: the n joint names.
        dt: sample period [s].
        robot: the robot (forward kinematics of the TCP).
        limits: the limits the planned motion holds (and the rebuilt one must).
        gun_events: ``(time [s], state)`` of each gun switch, at the *commanded* time (the
            delay of the gun already taken off), sorted by time, within ``[0, t[-1]]``.
        keep: sample indices that must be knots (stroke ends).
        gun: (M,) True where paint leaves the gun (the TCP speed is checked there), or
            ``None`` (checked everywhere).
    """

    t: np.ndarray
    q: np.ndarray
    joint_names: tuple[str, ...]
    dt: float
    robot: Robot
    limits: Limits
    gun_events: tuple[tuple[float, bool], ...] = ()
    keep: tuple[int, ...] = ()
    gun: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = _frozen(self.t)
        q = _frozen(self.q)
        if t.ndim != 1 or len(t) < 2:
            raise OutputError(f"a controller program needs at least 2 samples, got {t.size}")
        if q.shape != (len(t), len(self.joint_names)):
            raise OutputError(
                f"q has shape {q.shape}; expected ({len(t)}, {len(self.joint_names)})"
            )
        if not np.isfinite(q).all():
            raise OutputError("q holds values that are not finite")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        object.__setattr__(self, "dt", float(self.dt))
        events = []
        last = -math.inf
        for i, ev in enumerate(self.gun_events):
            time, state = float(ev[0]), bool(ev[1])
            if not (math.isfinite(time) and -1e-9 <= time <= t[-1] + 1e-9):
                raise OutputError(
                    f"gun event {i} at t = {time:.4f} s is outside the program "
                    f"(0 .. {t[-1]:.4f} s); lengthen the approach or shorten the gun delay"
                )
            if time < last:
                raise OutputError(f"gun event {i} at t = {time:.4f} s is before event {i - 1}")
            last = time
            events.append((min(max(time, 0.0), float(t[-1])), state))
        object.__setattr__(self, "gun_events", tuple(events))
        keep = tuple(sorted({int(k) for k in self.keep}))
        if keep and not (0 <= keep[0] and keep[-1] < len(t)):
            raise OutputError(f"keep holds sample indices outside 0 .. {len(t) - 1}")
        object.__setattr__(self, "keep", keep)
        if self.gun is not None:
            gun = _frozen(self.gun, bool)
            if gun.shape != t.shape:
                raise OutputError(f"gun has shape {gun.shape}; expected {t.shape}")
            object.__setattr__(self, "gun", gun)

    @classmethod
    def from_trajectory(
        cls,
        trajectory: Trajectory,
        robot: Robot,
        limits: Limits,
        gun_events: Sequence[tuple[float, bool]] = (),
        keep: Sequence[int] = (),
        gun: np.ndarray | None = None,
    ) -> ControllerInput:
        """The input for a planned :class:`~sprayplan.planning.trajectory.Trajectory`."""
        return cls(
            trajectory.t,
            trajectory.q,
            trajectory.joint_names,
            trajectory.dt,
            robot,
            limits,
            tuple(gun_events),
            tuple(keep),
            gun,
        )

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def duration(self) -> float:
        """Planned cycle time [s]."""
        return float(self.t[-1])


@dataclass(frozen=True, eq=False)
class Units:
    """Controller joint values: ``sign * q_urdf + offset``, in deg (or rad), printed rounded.

    Attributes:
        sign: (n,) +1 or -1.
        offset: (n,) offset in the controller's unit [deg or rad].
        degrees: True for deg (ABB, KUKA, Fanuc), False for rad (UR).
        decimals: digits printed after the point (4 in deg; 8 in rad, because servo samples
            2 ms apart turn a rounding of 1e-6 rad into 0.5 rad/s^2 of acceleration).
    """

    sign: np.ndarray
    offset: np.ndarray
    degrees: bool
    decimals: int

    @classmethod
    def of(cls, signs: Sequence[float], offsets_deg: Sequence[float], degrees: bool) -> Units:
        """Units from the settings' signs and offsets [deg]."""
        off = np.array(offsets_deg, dtype=float)
        return cls(
            _frozen(signs),
            _frozen(off if degrees else np.radians(off)),
            degrees,
            4 if degrees else 8,
        )

    @property
    def quantum(self) -> float:
        """The printed resolution in URDF units [rad]."""
        q = 10.0**-self.decimals
        return math.radians(q) if self.degrees else q

    def to_controller(self, q: np.ndarray) -> np.ndarray:
        """URDF [rad] -> controller values (not rounded)."""
        x = np.degrees(q) if self.degrees else np.asarray(q, dtype=float)
        return self.sign * x + self.offset

    def to_urdf(self, c: np.ndarray) -> np.ndarray:
        """Controller values -> URDF [rad]."""
        x = (np.asarray(c, dtype=float) - self.offset) / self.sign
        return np.radians(x) if self.degrees else x

    def rounded(self, c: np.ndarray) -> np.ndarray:
        """Controller values rounded as printed."""
        return np.round(np.asarray(c, dtype=float), self.decimals)

    def quantize(self, q: np.ndarray) -> np.ndarray:
        """URDF positions as the controller will read them back (printed, then parsed)."""
        return self.to_urdf(self.rounded(self.to_controller(q)))


@dataclass(frozen=True)
class GunCommand:
    """One gun switch as written.

    Attributes:
        time: the commanded switching time [s].
        state: True: on.
        point: index of the motion point it is attached to (UR: the servo sample after
            which the line stands).
        lead: how long before that point it switches [s] (>= 0; 0 for UR).
    """

    time: float
    state: bool
    point: int
    lead: float


@dataclass(frozen=True, eq=False)
class ProgramData:
    """What a writer prints.

    Attributes:
        language: ``"ur"``, ``"abb"``, ``"kuka"`` or ``"fanuc"``.
        name: the program name.
        period: controller period [s].
        times: (K,) time of each point [s], from the first (the start, reached at rest).
        q: (K, n) controller joint values, rounded as printed [deg or rad].
        gun: the gun switches.
        output: the gun's digital output number.
        lookahead_time, gain: URScript servoj parameters.
    """

    language: str
    name: str
    period: float
    times: np.ndarray
    q: np.ndarray
    gun: tuple[GunCommand, ...]
    output: int
    lookahead_time: float = 0.1
    gain: float = 300.0


@dataclass(frozen=True, eq=False)
class ParsedProgram:
    """What a reader reads back from a program's text.

    Attributes:
        name: the program name.
        times: (K,) time of each point [s] (the first is 0).
        q: (K, n) controller joint values [deg or rad].
        gun: ``(time [s], state)`` of each gun switch, at the time the program commands it.
        lines: number of lines (Fanuc: of the ``/MN`` section).
        output: the digital output the gun lines switch (``None`` without any).
    """

    name: str
    times: np.ndarray
    q: np.ndarray
    gun: tuple[tuple[float, bool], ...]
    lines: int
    output: int | None = None
    notes: dict[str, object] = field(default_factory=dict)


def reference_samples(inp: ControllerInput, period: float) -> tuple[np.ndarray, np.ndarray]:
    """The planned motion on the controller's period grid: ``(tg (G,), qg (G, n))``.

    The grid is ``0, period, 2 period, ...`` up to the first multiple at or after the end;
    past the end the robot holds the last sample (it is at rest there). Where the period is
    a whole multiple of ``dt`` the samples are the planned ones; otherwise a C2 cubic spline
    through the planned samples (zero end velocity) gives them.
    """
    T = inp.duration
    G = int(math.ceil(T / period - 1e-9)) + 1
    tg = np.arange(G) * period
    ratio = period / inp.dt
    step = int(round(ratio))
    if step >= 1 and abs(ratio - step) < 1e-9:
        idx = np.minimum(np.arange(G) * step, len(inp.t) - 1)
        qg = inp.q[idx].copy()
    else:
        spline = CubicSpline(inp.t, inp.q, axis=0, bc_type="clamped")
        qg = spline(np.minimum(tg, T))
    return tg, qg


def planning_limits(settings: ControllerSettings, limits: Limits) -> Limits:
    """``limits`` less ``settings.margin``: what a program for a controller is planned with.

    Speed, joint velocity, acceleration and jerk scaled by ``1 - margin``; position limits
    kept. The written program is then checked against ``limits`` themselves, strictly
    (:data:`~.motion.RATIO_ALLOWANCE`).
    """
    k = 1.0 - settings.margin
    return dataclasses.replace(
        limits,
        speed=limits.speed * k,
        joint_acceleration=limits.joint_acceleration * k,
        joint_velocity=limits.joint_velocity * k,
        joint_jerk=None if limits.joint_jerk is None else limits.joint_jerk * k,
    )
