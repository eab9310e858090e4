"""Numerical inverse kinematics along a path (robots with no closed-form IK).

Each sample is solved by damped Newton steps on pinocchio's TCP Jacobian (a
Levenberg-Marquardt step with a tiny damping that grows only near singular
configurations). Along the path the solver is warm-started from the previous sample with
a first-order predictor ``q + J^-1 dx``, so most samples converge in one Newton step; a
sample whose corrector would move far from the predictor (a sign of a configuration-branch
flip) is reached by bisecting the path step instead, and fails with an :class:`IKError`
when even that does not hold the branch.

Pose error: ``[p_target - p; log3(R_target R^T)]`` in base-frame axes [m, rad], matching the
``LOCAL_WORLD_ALIGNED`` Jacobian of :meth:`Robot.jacobian`.

Two implementations of the hot loop (one FK + Jacobian and one 6 x 6 LU per sample) and of the
forward kinematics after it give the same bits (:class:`IKBackend`): pinocchio's, called from
Python (:func:`solve_path` about 17 us per sample on the paper's path), and a compiled kernel
(:mod:`sprayplan.kernels.ik_kernel`, numba; about 1.7 us per sample, verification included) that
repeats pinocchio's arithmetic operation for operation. The first sample, the robust path
(predictor-corrector, bisection), polishing and every error stay on pinocchio. The kernel is
loaded only where its one-off cost (numba's import and loading it from numba's cache, about
0.3 s; compiling it the first time, about 8 s) is paid back, which a single plan of a few
thousand samples is not: ``IKBackend.AUTO``.

Robots with more than six joints (a 7-axis arm, an arm on a rail) have a 6 x n Jacobian and a
null space along the path. Their steps are damped least squares in a joint metric
``W = diag(scale^2)``, ``dq = W J^T (J W J^T + l^2 I)^-1 e`` (``l`` =
:attr:`IKSettings.damping`, ``scale`` = :attr:`IKSettings.joint_scale`, small for a rail),
the minimum-norm correction, and the predictor from one sample to the next adds a null-space
term over the path step ``h`` [m], ``h k (I - J^+ J) g(q)`` (``k`` =
:attr:`IKSettings.nullspace_gain`, ``J^+`` the plain pseudo-inverse): ``g`` pulls each joint
towards the seed with a weight (:attr:`IKSettings.seed_weights`: 1 for revolute joints, 0
for prismatic ones, so a rail is free to take the motion the arm would otherwise make) and
pushes it back from the last :attr:`IKSettings.limit_margin` of its range. Over arc length
this is the smooth flow ``q' = J_W^+ x' + k (I - J^+ J) g(q)``, integrated sample by sample and
corrected onto the path at each sample; ``dq_ds`` is that flow's ``q'``. The first sample is
first moved along the null space to where ``g`` vanishes (``_Solver.settle``). Only pinocchio
runs it (the compiled kernel is for six joints), with the same branch guard and bisection as
six-joint robots; six-joint robots take exactly the code paths they took before.
"""

from __future__ import annotations

import enum
import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.interpolate import BSpline, make_interp_spline
from scipy.linalg.lapack import dgesv
from scipy.spatial.transform import Rotation

from ..errors import IKError, ScenarioError
from .path import CartesianPath, PathSamples
from .robot import Robot, reach_bound

_RESTARTS = 24  # seeds tried for the first sample when the given one fails
_SETTLE_STEPS = 100  # null-space steps that settle a redundant robot's first sample
_PROGRESS_EVERY = 256  # samples between two progress reports
#: Samples after which loading the compiled kernel has paid for itself: about 0.3 s to
#: import numba and load the kernel from its cache, against about 15 us saved per sample.
AMORTISED_SAMPLES = 20_000
#: The same where numba has no writable cache directory and compiles the kernel in every
#: process (about 8 s).
AMORTISED_SAMPLES_UNCACHED = 500_000

__all__ = [
    "AMORTISED_SAMPLES",
    "AMORTISED_SAMPLES_UNCACHED",
    "IKBackend",
    "IKSettings",
    "JointPath",
    "solve_pose",
    "solve_path",
    "refine_joint_path",
    "tcp_positions",
]


class IKBackend(enum.Enum):
    """Which implementation runs the path IK's hot loop and forward kinematics.

    Both give the same bits; they differ in speed and in what they cost to start.

    Attributes:
        AUTO: the compiled kernel where it pays for itself: once loaded in this process, or
            as soon as this process has solved :data:`AMORTISED_SAMPLES` samples (this path's
            included; :data:`AMORTISED_SAMPLES_UNCACHED` where numba cannot cache it);
            pinocchio before that.
        COMPILED: the compiled kernel always (loaded on first use).
        PINOCCHIO: pinocchio's kinematics called from Python, never numba.
    """

    AUTO = "auto"
    COMPILED = "compiled"
    PINOCCHIO = "pinocchio"


@dataclass(frozen=True)
class IKSettings:
    """Settings of the numerical IK.

    Attributes:
        position_tol: position residual to reach at every sample [m].
        orientation_tol: orientation residual to reach at every sample [rad].
        max_iterations: Newton steps allowed at one sample (the first one gets 10x).
        max_step: largest joint change of one Newton step [rad]; longer steps are scaled.
        branch_tol: largest distance between predictor and solution [rad] before the step
            is bisected; a larger correction means another configuration branch.
        max_bisections: how many times a path step may be halved.
        max_joint_step: largest change of any joint between two consecutive solved poses
            [rad]; a larger one is bisected, then reported as a branch flip.
        singular_sigma: smallest singular value of J below which the configuration counts as
            singular [m or rad per rad].
        backend: the implementation of the hot loop (:class:`IKBackend`; same results).
        damping: ``l`` of the damped least-squares steps of robots with more than six joints
            [m or rad]; it grows with the error near a singular configuration.
        nullspace_gain: ``k`` of the null-space term of robots with more than six joints
            [1/m]: the share of the distance to the preferred configuration made up per
            metre of path.
        seed_weights: (n,) weight of each joint's pull towards the seed in that term
            [-]; ``None``: 1 for revolute joints, 0 for prismatic ones (a rail goes where the
            arm's joints want it).
        limit_margin: the share of each half range, at both ends, where that term pushes a
            joint back towards the middle [-].
        limit_gain: the push at the limit, in half ranges [-]; it grows quadratically from 0
            at the margin's edge.
        joint_scale: (n,) how freely each joint moves in the minimum-norm steps of robots
            with more than six joints [-] (the metric ``W = diag(scale^2)``); ``None``: 1
            for revolute joints and, for prismatic ones, their velocity limit over the
            fastest revolute joint's [rad/m] (a rail then takes a small share of the quick
            motions; the null-space term moves it freely).
    """

    position_tol: float = 1e-6
    orientation_tol: float = 1e-6
    max_iterations: int = 30
    max_step: float = 0.3
    branch_tol: float = 0.05
    max_bisections: int = 8
    max_joint_step: float = 0.5
    singular_sigma: float = 1e-3
    backend: IKBackend = IKBackend.AUTO
    damping: float = 1e-4
    nullspace_gain: float = 1.0
    seed_weights: tuple[float, ...] | None = None
    limit_margin: float = 0.15
    limit_gain: float = 2.0
    joint_scale: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("position_tol", "orientation_tol", "max_step", "branch_tol"):
            if not getattr(self, name) > 0:
                raise ScenarioError(f"ik.{name}", getattr(self, name), "must be > 0")
        for name in ("damping", "nullspace_gain", "limit_gain"):
            if not getattr(self, name) >= 0:
                raise ScenarioError(f"ik.{name}", getattr(self, name), "must be >= 0")
        if not 0 < self.limit_margin < 1:
            raise ScenarioError("ik.limit_margin", self.limit_margin, "must be in (0, 1)")
        if self.seed_weights is not None:
            weights = tuple(float(w) for w in self.seed_weights)
            if not all(w >= 0 for w in weights):
                raise ScenarioError("ik.seed_weights", self.seed_weights, "must be >= 0")
            object.__setattr__(self, "seed_weights", weights)
        if self.joint_scale is not None:
            scale = tuple(float(w) for w in self.joint_scale)
            if not all(w > 0 and np.isfinite(w) for w in scale):
                raise ScenarioError("ik.joint_scale", self.joint_scale, "must be finite and > 0")
            object.__setattr__(self, "joint_scale", scale)
        try:
            object.__setattr__(self, "backend", IKBackend(self.backend))
        except ValueError:
            choices = ", ".join(b.value for b in IKBackend)
            raise ScenarioError("ik.backend", self.backend, f"must be one of {choices}") from None


@dataclass(frozen=True, eq=False)
class JointPath:
    """Joint positions along the path, one row per path sample.

    Attributes:
        samples: the path samples these rows solve.
        q: (m, n) joint positions [rad or m].
        dq_ds: (m, n) joint velocity per unit TCP speed [rad/m or m/m]: ``J^-1 x tangent``
            for six joints; for more, the null-space flow's ``J^+ x tangent + k (I - J^+ J)
            g(q)`` (see the module's notes).
        iterations: (m,) Newton steps each sample took (bisection steps included).
        residual: (m, 2) final position [m] and orientation [rad] residuals.
        jacobian: (m, 6, n) TCP Jacobian at each sample (:meth:`Robot.jacobian`).
        reference: (n,) the configuration the null-space term pulls towards (the seed) for
            a robot with more than six joints, else ``None``.
    """

    samples: PathSamples
    q: np.ndarray
    dq_ds: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    jacobian: np.ndarray
    reference: np.ndarray | None = None

    @property
    def s(self) -> np.ndarray:
        """(m,) arc length of each sample [m]."""
        return self.samples.s

    @functools.cached_property
    def min_sigma(self) -> np.ndarray:
        """(m,) smallest singular value of the Jacobian at each sample.

        Computed on first use (about 1.7 us per sample, more than the compiled IK itself),
        which is where an error message quotes it: from the eigenvalues of ``J J^T``.
        """
        return _min_sigma(self.jacobian)

    def spline(self) -> BSpline:
        """Interpolating spline of the joint positions over arc length, ``q(s)``.

        Quintic (C4, SciPy's not-a-knot ends) when there are at least 6 samples: its third
        derivative, which the jerk cap and the output's jerk depend on, is continuous, and
        on the paper's path it is within 202 rad/m^3 of a 1 mm-sampled reference where a
        cubic's piecewise-constant one is 309 off (peaks about 630). Cubic or linear for
        fewer samples.
        """
        return self._spline

    @functools.cached_property
    def _spline(self) -> BSpline:
        # built once: the refinement and the planner's stages sample the same spline
        k = 5 if len(self.s) >= 6 else (3 if len(self.s) >= 4 else 1)
        return make_interp_spline(self.s, self.q, k=k)


def _default_joint_scale(robot: Robot) -> np.ndarray:
    """(n,) :attr:`IKSettings.joint_scale` by default: 1 for revolute joints, less for prismatic.

    A prismatic joint's is its velocity limit over the fastest revolute joint's [rad/m]: a
    metre of its travel costs what that joint turns while it travels it (painter6's rail:
    1 m/s against 8.7 rad/s, 0.11); 0.1 where a velocity limit is missing.
    """
    qd = np.asarray(robot.qd_max, dtype=float)
    prismatic = np.asarray(robot.prismatic)
    revolute_qd = qd[~prismatic & np.isfinite(qd) & (qd > 0)]
    scale = np.ones(robot.n_joints)
    for j in np.flatnonzero(prismatic):
        ok = np.isfinite(qd[j]) and qd[j] > 0 and revolute_qd.size > 0
        scale[j] = qd[j] / revolute_qd.max() if ok else 0.1
    return scale


def _min_sigma(jac: np.ndarray) -> np.ndarray:
    """(m,) smallest singular value of each Jacobian (m, 6, n), from the eigenvalues of J J^T.

    (Cheaper than an SVD.)
    """
    return np.sqrt(np.maximum(np.linalg.eigvalsh(jac @ jac.transpose(0, 2, 1))[:, 0], 0.0))


def solve_square(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The solutions x (m, n) of ``A[k] x[k] = b[k]``: regular systems A (m, n, n), b (m, n).

    Gaussian elimination with partial pivoting (the first of equal pivots) and back
    substitution summed left to right, vectorised over the stack: no LAPACK, so that the
    compiled kernel (``ik_kernel.solve_square``) repeats it bit for bit on any machine. The
    kernel takes a third of ``np.linalg.solve``'s time for 6 x 6 systems; this NumPy form
    about 1.8x its time (0.7 us more per sample, against pinocchio's 40 us of IK).
    """
    M = np.array(A, dtype=float)
    y = np.array(b, dtype=float)
    m, n = y.shape
    rows = np.arange(m)
    for c in range(n):
        p = c + np.argmax(np.abs(M[:, c:, c]), axis=1)
        swap = p != c
        if swap.any():
            r, pr = rows[swap], p[swap]
            top, top_y = M[r, c].copy(), y[r, c].copy()
            M[r, c], y[r, c] = M[r, pr], y[r, pr]
            M[r, pr], y[r, pr] = top, top_y
        for i in range(c + 1, n):
            f = M[:, i, c] / M[:, c, c]
            M[:, i, c + 1 :] = M[:, i, c + 1 :] - f[:, None] * M[:, c, c + 1 :]
            y[:, i] = y[:, i] - f * y[:, c]
    for i in range(n - 1, -1, -1):
        acc = y[:, i].copy()
        for j in range(i + 1, n):
            acc = acc - M[:, i, j] * y[:, j]
        y[:, i] = acc / M[:, i, i]
    return y


def _clearly_regular(jac: np.ndarray, lower: np.ndarray | None = None) -> bool:
    """Whether :func:`_min_sigma` of every Jacobian (m, 6, 6) is surely above 1e-12.

    Without computing it: ``sigma_min >= lower = |det J| / |J|_F^5``, as
    ``sigma_min >= |det J| / sigma_max^5`` (``lower`` (m,) from the kernel, else computed
    here); the bound must be far above both 1e-12 and the rounding of the eigenvalues (about
    eps |J|^2).
    """
    fro = np.sqrt(np.einsum("mij,mij->m", jac, jac))
    if lower is None:
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            lower = np.abs(np.linalg.det(jac)) / fro**5
    return bool(np.all((lower > 1e-9) & (lower > 1e-5 * fro)))


class _Solver:
    """Newton iterations for one robot; keeps the last Jacobian for the predictor.

    ``reference`` (n,) is the configuration the null-space term of a redundant robot pulls
    towards (the robot's home if ``None``).
    """

    def __init__(
        self, robot: Robot, settings: IKSettings, reference: np.ndarray | None = None
    ) -> None:
        robot.check_plannable()
        self.robot = robot
        self.settings = settings
        self.model, self.data, self.fid = robot.model, robot.new_data(), robot.tcp_frame_id
        self.J = np.zeros((6, robot.n_joints))
        self.square = robot.n_joints == 6
        if not self.square:
            self._init_redundant(reference)

    # ------------------------------------------------------------------ redundant robots
    def _init_redundant(self, reference: np.ndarray | None) -> None:
        robot, st = self.robot, self.settings
        n = robot.n_joints
        self.reference = np.array(robot.home if reference is None else reference, dtype=float)
        if st.seed_weights is None:
            self.weights = np.where(robot.prismatic, 0.0, 1.0)
        elif len(st.seed_weights) != n:
            raise ScenarioError(
                "ik.seed_weights",
                st.seed_weights,
                f"needs {n} values (one per joint of robot {robot.name}), "
                f"got {len(st.seed_weights)}",
            )
        else:
            self.weights = np.array(st.seed_weights)
        lo, hi = robot.q_lower, robot.q_upper
        self.bounded = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        self.mid = np.where(self.bounded, 0.5 * (lo + hi), 0.0)
        self.half = np.where(self.bounded, 0.5 * (hi - lo), 1.0)
        self.lam2 = st.damping**2
        # the metric of the minimum-norm steps, W = diag(scale^2), so that a rail takes a
        # small share of the quick motions (IKSettings.joint_scale)
        if st.joint_scale is None:
            scale = _default_joint_scale(robot)
        elif len(st.joint_scale) != n:
            raise ScenarioError(
                "ik.joint_scale",
                st.joint_scale,
                f"needs {n} values (one per joint of robot {robot.name}), "
                f"got {len(st.joint_scale)}",
            )
        else:
            scale = np.array(st.joint_scale)
        self.W = scale * scale

    def preference(self, q: np.ndarray) -> np.ndarray:
        """``g(q)`` (n,): towards the reference, weighted, and away from the limits [rad or m]."""
        st = self.settings
        g = self.weights * (self.reference - q)
        r = (q - self.mid) / self.half
        edge = 1.0 - st.limit_margin
        excess = np.where(self.bounded, np.maximum(np.abs(r) - edge, 0.0) / st.limit_margin, 0.0)
        return g - st.limit_gain * self.half * excess * excess * np.sign(r)

    def _dls(self, e: np.ndarray) -> np.ndarray:
        """Damped least-squares step for ``e`` with the current J: ``W J^T (J W J^T + l^2 I)^-1 e``.

        Near a singular configuration (a step that is not finite or over 10 ``max_step``)
        the damping grows with the error, as in Levenberg-Marquardt.
        """
        J = self.J
        WJt = self.W[:, None] * J.T
        A = J @ WJt
        dq = None
        try:
            dq = WJt @ np.linalg.solve(A + self.lam2 * np.eye(6), e)
        except np.linalg.LinAlgError:
            pass
        if (
            dq is None
            or not np.all(np.isfinite(dq))
            or (np.max(np.abs(dq)) > 10 * self.settings.max_step)
        ):
            lam = 1e-3 + np.linalg.norm(e)
            dq = WJt @ np.linalg.solve(A + lam * lam * np.eye(6), e)
        return dq

    def null_space(self, g: np.ndarray) -> np.ndarray:
        """``(I - J^+ J) g`` with the current J (the plain pseudo-inverse, damped by ``l``).

        Not ``W``-weighted: the metric that keeps a slow joint out of quick motions would
        also slow its null-space motion down, and a rail is to take exactly that.
        """
        J = self.J
        try:
            return g - J.T @ np.linalg.solve(J @ J.T + self.lam2 * np.eye(6), J @ g)
        except np.linalg.LinAlgError:
            return np.zeros_like(g)

    def predict(self, e: np.ndarray, h: float, q: np.ndarray) -> np.ndarray:
        """The predictor's step from ``q`` (where ``self.J`` is) for error ``e`` over ``h`` [m].

        Six joints: :meth:`step`. More: the minimum-norm step plus the null-space term
        ``h k (I - J^+ J) g(q)``; scaled down, as :meth:`step`, to at most ``max_step``.
        """
        if self.square:
            return self.step(e)
        dq = self._dls(e) + (h * self.settings.nullspace_gain) * self.null_space(self.preference(q))
        biggest = np.max(np.abs(dq))
        if biggest > self.settings.max_step:
            dq *= self.settings.max_step / biggest
        return dq

    def rates(self, Q: np.ndarray, jac: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        """``dq_ds`` (m, n) of a redundant robot: the null-space flow's ``q'`` at each row."""
        g = self.preference(Q)
        Jt = jac.transpose(0, 2, 1)
        WJt = self.W[:, None] * Jt
        eye = self.lam2 * np.eye(6)
        x = WJt @ np.linalg.solve(jac @ WJt + eye, tangent[..., None])
        proj = Jt @ np.linalg.solve(jac @ Jt + eye, np.einsum("mij,mj->mi", jac, g)[..., None])
        return x[..., 0] + self.settings.nullspace_gain * (g - proj[..., 0])

    # ------------------------------------------------------------------ every robot

    def error(self, q: np.ndarray, p_t: np.ndarray, R_t: np.ndarray) -> np.ndarray:
        """Pose error at q; also leaves the Jacobian at q in ``self.J``."""
        self.J = pin.computeFrameJacobian(
            self.model, self.data, q, self.fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        M = self.data.oMf[self.fid]
        e = np.empty(6)
        e[:3] = p_t - M.translation
        e[3:] = pin.log3(R_t @ M.rotation.T)
        return e

    def step(self, e: np.ndarray) -> np.ndarray:
        """Damped least-squares step for error e with the current Jacobian."""
        J = self.J
        if not self.square:
            dq = self._dls(e)
            biggest = np.max(np.abs(dq))
            if biggest > self.settings.max_step:
                dq *= self.settings.max_step / biggest
            return dq
        try:
            if J.shape[0] == J.shape[1]:
                dq = np.linalg.solve(J, e)
            else:
                raise np.linalg.LinAlgError
        except np.linalg.LinAlgError:
            dq = np.zeros(J.shape[1])
        if not np.all(np.isfinite(dq)) or np.max(np.abs(dq)) > 10 * self.settings.max_step:
            # near-singular: Levenberg-Marquardt with damping scaled to the error
            lam = 1e-3 + np.linalg.norm(e)
            dq = J.T @ np.linalg.solve(J @ J.T + lam * lam * np.eye(6), e)
        biggest = np.max(np.abs(dq))
        if biggest > self.settings.max_step:
            dq *= self.settings.max_step / biggest
        return dq

    def converged(self, e: np.ndarray) -> bool:
        st = self.settings
        return bool(
            abs(e[0]) <= st.position_tol
            and abs(e[1]) <= st.position_tol
            and abs(e[2]) <= st.position_tol
            and np.linalg.norm(e[:3]) <= st.position_tol
            and np.linalg.norm(e[3:]) <= st.orientation_tol
        )

    def solve_first(
        self, q0: np.ndarray, p_t: np.ndarray, R_t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, int, bool]:
        """Newton from ``q0``, then, if that fails or leaves the joint limits, from other seeds.

        The other seeds are a fixed (deterministic) set of configurations spread over the
        joint ranges; among the solutions within the limits the one closest to ``q0`` wins.
        None is tried for a target beyond :func:`~.robot.reach_bound` (no configuration
        gets there: 24 restarts of 300 iterations, 1.5 s, would only confirm it).
        """
        budget = 10 * self.settings.max_iterations
        q, e, it, ok = self.solve(q0, p_t, R_t, budget)
        if ok and self.robot.within_limits(q).all():
            return self.settle(q, e, p_t, R_t, it)
        if float(np.linalg.norm(p_t)) > reach_bound(self.robot):
            return q, e, it, False
        lo = np.where(np.isfinite(self.robot.q_lower), self.robot.q_lower, -np.pi)
        hi = np.where(np.isfinite(self.robot.q_upper), self.robot.q_upper, np.pi)
        seeds = np.random.default_rng(0).uniform(lo, hi, size=(_RESTARTS, len(lo)))
        best = None
        total = it
        for seed in seeds:
            qs, es, its, oks = self.solve(seed, p_t, R_t, budget)
            total += its
            if oks and self.robot.within_limits(qs).all():
                dist = float(np.linalg.norm(qs - q0))
                if best is None or dist < best[0]:
                    best = (dist, qs, es)
        if best is None:
            return q, e, total, ok  # the first attempt's outcome explains the failure
        return self.settle(best[1], best[2], p_t, R_t, total)

    def settle(
        self, q: np.ndarray, e: np.ndarray, p_t: np.ndarray, R_t: np.ndarray, it: int
    ) -> tuple[np.ndarray, np.ndarray, int, bool]:
        """A redundant robot's first solution moved along its null space to where ``g`` is 0.

        Steps of half the projected preference ``(I - J^+ J) g(q)``, each corrected back onto
        the pose and kept only within the joint limits, until the step is below 1e-9 (at most
        :data:`_SETTLE_STEPS`): the path starts in the configuration the null-space term
        keeps it near, the seed's, instead of where Newton happened to stop. Six joints:
        ``q`` as it is.
        """
        if self.square:
            return q, e, it, True
        st = self.settings
        for _ in range(_SETTLE_STEPS):
            self.error(q, p_t, R_t)
            dq = 0.5 * self.null_space(self.preference(q))
            biggest = float(np.max(np.abs(dq)))
            if not biggest > 1e-9:
                break
            if biggest > st.max_step:
                dq *= st.max_step / biggest
            q_new, e_new, its, ok = self.solve(q + dq, p_t, R_t, st.max_iterations)
            it += its + 1
            if not ok or not self.robot.within_limits(q_new).all():
                break
            q, e = q_new, e_new
        return q, e, it, True

    def solve(
        self, q0: np.ndarray, p_t: np.ndarray, R_t: np.ndarray, max_iterations: int
    ) -> tuple[np.ndarray, np.ndarray, int, bool]:
        """Newton from q0. Returns (q, error, iterations, converged)."""
        q = np.array(q0, dtype=float)
        e = self.error(q, p_t, R_t)
        it = 0
        while not self.converged(e):
            if it >= max_iterations:
                return q, e, it, False
            q = q + self.step(e)
            e = self.error(q, p_t, R_t)
            it += 1
        return q, e, it, True


def solve_pose(
    robot: Robot,
    pose: pin.SE3,
    q0: np.ndarray | None = None,
    settings: IKSettings | None = None,
) -> np.ndarray:
    """Joint positions (n,) [rad] that put the TCP at ``pose``, by Newton from ``q0``.

    A robot with more than six joints ends as near ``q0`` as its null space allows
    (``_Solver.settle``).

    Raises:
        IKError: no convergence (``cause="reach"``) or a solution outside the joint limits
            (``cause="joint limit"``); the sample fields are 0.
    """
    settings = settings or IKSettings()
    q0 = robot.home if q0 is None else np.asarray(q0, dtype=float)
    solver = _Solver(robot, settings, q0)
    q, e, _, ok = solver.solve_first(q0, pose.translation, pose.rotation)
    _raise_if_bad(robot, q, e, ok, 0, 0.0, 0)
    return q


def _residual(e: np.ndarray) -> tuple[float, float]:
    ep, er = e[:3], e[3:]
    return float(np.sqrt(ep @ ep)), float(np.sqrt(er @ er))


def _raise_if_bad(
    robot: Robot,
    q: np.ndarray,
    e: np.ndarray,
    ok: bool,
    index: int,
    s: float,
    waypoint: int,
    sigma: float | None = None,
    singular_sigma: float = 1e-3,
) -> None:
    """Raise the :class:`IKError` that explains a failed or out-of-limits solution, if any.

    ``sigma`` is the smallest singular value of the Jacobian where Newton stopped; below
    ``singular_sigma`` a failure is blamed on a singularity rather than on the reach.
    """
    if not ok:  # Newton ignores the limits: no convergence means out of reach (or singular)
        if sigma is not None and sigma < singular_sigma:
            cause, who, detail = "singularity", None, f"Jacobian singular (sigma_min {sigma:.2g})"
        else:
            cause, who, detail = "reach", None, "the pose is out of the robot's reach"
        raise IKError(index, s, waypoint, _residual(e), cause, who, detail)
    joint = _limit_joint(robot, q)
    if joint is not None:
        j = robot.joint_names.index(joint)
        if robot.prismatic[j]:
            need = f"needs {q[j]:.4f} m, range [{robot.q_lower[j]:.3f}, {robot.q_upper[j]:.3f}] m"
        else:
            need = (
                f"needs {np.degrees(q[j]):.2f} deg, range [{np.degrees(robot.q_lower[j]):.1f}, "
                f"{np.degrees(robot.q_upper[j]):.1f}] deg"
            )
        raise IKError(
            index,
            s,
            waypoint,
            _residual(e),
            "joint limit",
            joint,
            need,
        )


def _limit_joint(robot: Robot, q: np.ndarray, tol: float = 1e-9) -> str | None:
    inside = robot.within_limits(q, tol)
    if inside.all():
        return None
    return robot.joint_names[int(np.flatnonzero(~inside)[0])]


def solve_path(
    robot: Robot,
    path: CartesianPath,
    samples: PathSamples,
    seed_q: np.ndarray | None = None,
    settings: IKSettings | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> JointPath:
    """Solve the IK at every path sample, holding one configuration branch.

    Args:
        robot: the robot.
        path: the path (used for intermediate poses when a step has to be bisected).
        samples: the samples to solve, from ``path.sample(ds)``.
        seed_q: (n,) first guess for the first sample [rad]; the robot's home if ``None``.
        settings: IK settings.
        progress: optional callback ``progress(done, total)``, called every 256 samples.

    Returns:
        The joint path.

    Raises:
        IKError: at the first sample that cannot be solved to tolerance on the same branch
            (names the sample, its arc length, the nearest waypoint, the residual and the
            cause).
    """
    settings = settings or IKSettings()
    q0 = robot.home if seed_q is None else np.asarray(seed_q, dtype=float)
    solver = _Solver(robot, settings, q0)
    m, n = len(samples), robot.n_joints
    kernel = _kernel_for(robot, settings.backend, m, path_loop=True)
    Q = np.empty((m, n))
    iterations = np.zeros(m, dtype=int)
    residual = np.empty((m, 2))
    mats = samples.rotation.as_matrix()
    P = samples.position
    tangent = samples.tangent
    S = samples.s

    q, e, it, ok = solver.solve_first(q0, P[0], mats[0])
    _raise_if_bad(robot, q, e, ok, 0, 0.0, samples.nearest_waypoint(0.0))
    solver.error(q, P[0], mats[0])  # FK and Jacobian at the first sample, for the predictor

    Q[0], iterations[0] = q, it
    # The hot loop, one FK + Jacobian and one LU per sample: at the predictor q_pred of
    # sample k, the Jacobian's LU gives both the Newton correction to sample k and the
    # predictor step to sample k + 1 (_pinocchio_loop, or the kernel's path_loop). A sample
    # they stop at takes the robust path here. Residuals are verified for all samples after.
    # (more than six joints: the same, with the null-space term in the predictor, by
    # _redundant_loop; see the module's notes)
    if m > 1:
        q_pred = q + solver.predict(_pose_error(solver, P[1], mats[1]), S[1] - S[0], q)
    else:
        q_pred = q.copy()
    corr_tol2 = settings.branch_tol**2
    jump_tol2 = settings.max_joint_step**2
    k = 1
    while k < m:
        # a chunk ends at the next sample that reports progress
        end = m if progress is None else min(-(-k // _PROGRESS_EVERY) * _PROGRESS_EVERY, m - 1) + 1
        args = (k, end, q_pred, P, mats, Q, iterations, corr_tol2, jump_tol2)
        if kernel is not None:
            stop = kernel.path_loop(*args)
        elif solver.square:
            stop = _pinocchio_loop(solver, *args)
        else:
            stop = _redundant_loop(solver, *args, S)
        if stop < end:  # the robust path: data is at Q[stop - 1]
            solver.error(Q[stop - 1], P[stop - 1], mats[stop - 1])
            q_k, e, it = _continue(
                solver, robot, path, samples, stop, Q[stop - 1], P[stop], mats[stop]
            )
            Q[stop], iterations[stop] = q_k, it
            if stop + 1 < m:  # solver.data is at Q[stop]
                e_next = _pose_error(solver, P[stop + 1], mats[stop + 1])
                q_pred = Q[stop] + solver.predict(e_next, S[stop + 1] - S[stop], Q[stop])
            end = stop + 1
        if progress is not None and ((end - 1) % _PROGRESS_EVERY == 0 or end == m):
            progress(end, m)
        k = end
    _count_solved(kernel, m)
    jac = np.empty((m, 6, n))
    lower = _verify(solver, robot, samples, Q, iterations, residual, P, mats, jac, kernel)
    outside = ~((Q >= robot.q_lower - 1e-9) & (Q <= robot.q_upper + 1e-9))
    if outside.any():
        k = int(np.flatnonzero(outside.any(axis=1))[0])
        e = np.concatenate([residual[k, :1], np.zeros(2), residual[k, 1:], np.zeros(2)])
        _raise_if_bad(
            robot, Q[k], e, True, k, float(samples.s[k]), samples.nearest_waypoint(samples.s[k])
        )
    # Eq. 8 at unit speed: q'(s) = J^-1 x tangent (least squares when J is singular); with
    # more than six joints, the null-space flow's q'(s)
    if n != 6:
        dq_ds = solver.rates(Q, jac, tangent)
        return JointPath(samples, Q, dq_ds, iterations, residual, jac, solver.reference.copy())
    if _clearly_regular(jac, lower) or _min_sigma(jac).min() > 1e-12:
        dq_ds = solve_square(jac, tangent) if kernel is None else kernel.solve_square(jac, tangent)
    else:
        dq_ds = np.einsum("mij,mj->mi", np.linalg.pinv(jac), tangent)
    return JointPath(samples, Q, dq_ds, iterations, residual, jac)


def _targets(M: pin.SE3, P: np.ndarray, mats: np.ndarray, k: int, rhs: np.ndarray) -> None:
    """Fill ``rhs`` (6, 2): the pose errors from ``M`` to the targets of samples k and k + 1.

    Column 0 is the Newton correction's right-hand side, column 1 the predictor's; the last
    sample predicts nothing and reuses its own target.
    """
    p_now, Rt_now = M.translation, M.rotation.T
    rhs[:3, 0] = P[k] - p_now
    rhs[3:, 0] = pin.log3(mats[k] @ Rt_now)
    nxt = min(k + 1, len(P) - 1)
    rhs[:3, 1] = P[nxt] - p_now
    rhs[3:, 1] = pin.log3(mats[nxt] @ Rt_now)


def _pinocchio_loop(
    solver: _Solver,
    k0: int,
    k1: int,
    q_pred: np.ndarray,
    P: np.ndarray,
    mats: np.ndarray,
    Q: np.ndarray,
    iterations: np.ndarray,
    corr_tol2: float,
    jump_tol2: float,
) -> int:
    """Samples ``k0 .. k1 - 1`` of the hot loop with pinocchio; the kernel's ``path_loop``.

    Updates ``Q``, ``iterations`` and the predictor ``q_pred`` in place; returns the first
    sample that needs the robust path (``Q`` and ``q_pred`` left as they were before it),
    or ``k1``.
    """
    model, data, fid = solver.model, solver.data, solver.fid
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jacobian = pin.computeFrameJacobian
    rhs = np.empty((6, 2))
    for k in range(k0, k1):
        J = jacobian(model, data, q_pred, fid, world)
        _targets(data.oMf[fid], P, mats, k, rhs)
        _, _, x, info = dgesv(J, rhs)
        corr = x[:, 0]
        q_k = q_pred + corr
        jump = q_k - Q[k - 1]
        if info != 0 or corr @ corr > corr_tol2 or jump @ jump > jump_tol2:
            return k
        iterations[k] = 1
        q_pred += x[:, 1]
        Q[k] = q_k
    return k1


def _redundant_loop(
    solver: _Solver,
    k0: int,
    k1: int,
    q_pred: np.ndarray,
    P: np.ndarray,
    mats: np.ndarray,
    Q: np.ndarray,
    iterations: np.ndarray,
    corr_tol2: float,
    jump_tol2: float,
    S: np.ndarray,
) -> int:
    """:func:`_pinocchio_loop` for more than six joints (``S`` (m,): the samples' arc length).

    At the predictor ``q_pred`` of sample k, one solve of ``J W J^T + l^2 I`` gives the
    minimum-norm correction to sample k and the predictor step to sample k + 1, one of
    ``J J^T + l^2 I`` the projection of the null-space preference ``g(q_pred)``; the
    predictor adds ``h k (I - J^+ J) g`` over the step ``h = s[k+1] - s[k]``.
    """
    model, data, fid = solver.model, solver.data, solver.fid
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jacobian = pin.computeFrameJacobian
    damping = solver.lam2 * np.eye(6)
    gain = solver.settings.nullspace_gain
    W = solver.W[:, None]
    m = len(P)
    rhs = np.empty((6, 2))
    for k in range(k0, k1):
        J = jacobian(model, data, q_pred, fid, world)
        _targets(data.oMf[fid], P, mats, k, rhs)
        g = solver.preference(q_pred)
        WJt = W * J.T
        try:
            x = WJt @ np.linalg.solve(J @ WJt + damping, rhs)
            ng = g - J.T @ np.linalg.solve(J @ J.T + damping, J @ g)
        except np.linalg.LinAlgError:
            return k
        corr = x[:, 0]
        q_k = q_pred + corr
        jump = q_k - Q[k - 1]
        ok = np.all(np.isfinite(x)) and np.all(np.isfinite(ng))
        if not ok or corr @ corr > corr_tol2 or jump @ jump > jump_tol2:
            return k
        iterations[k] = 1
        nxt = min(k + 1, m - 1)
        q_pred += x[:, 1] + ((S[nxt] - S[k]) * gain) * ng
        Q[k] = q_k
    return k1


def tcp_positions(
    robot: Robot, q: np.ndarray, backend: IKBackend = IKBackend.AUTO
) -> np.ndarray:
    """TCP positions for many configurations, ``q`` (m, n) [rad] -> (m, 3) [m].

    :meth:`Robot.fk_positions`, by the compiled kernel where ``backend`` uses it (AUTO: only
    when this process has it loaded already); the same bits, 0.3 us instead of 1.2 us per
    configuration.
    """
    kernel = _kernel_for(robot, backend, 0)
    return robot.fk_positions(q) if kernel is None else kernel.fk_positions(q)


# ---------------------------------------------------------------------- the compiled kernel
_solved = [0]  # samples this process has solved without the kernel (AUTO's amortisation)


@functools.cache
def _kernel_module():
    """:mod:`sprayplan.kernels.ik_kernel`, imported (numba with it) on first use."""
    from ..kernels import ik_kernel

    return ik_kernel


@functools.cache
def _product_mode() -> int | None:
    """The kernel's :func:`~.ik_kernel.product_mode`; computing it loads the kernel."""
    return _kernel_module().product_mode()


def _kernel_loaded() -> bool:
    return _product_mode.cache_info().currsize > 0


def _kernel_for(robot: Robot, backend: IKBackend, samples: int, path_loop: bool = False):
    """The compiled kernel (``ik_kernel.Kernel``) for ``robot``, or ``None`` for pinocchio.

    ``samples`` is the size of the job about to run (counted towards AUTO's amortisation;
    0: use the kernel only if it is loaded); ``path_loop`` asks for the hot loop too, which
    needs 6 joints and a NumPy whose rounding the kernel repeats.
    """
    if backend is IKBackend.PINOCCHIO:
        return None
    if backend is IKBackend.AUTO and not _kernel_loaded():
        if samples == 0 or _solved[0] + samples < AMORTISED_SAMPLES:
            return None
        from ..kernels import compiled

        if not compiled.ready():  # not built at install time: never compile in a user's run
            return None
        try:
            module = _kernel_module()
        except ImportError:  # a numba that does not import: pinocchio does the work
            return None
        if not module.CACHED and _solved[0] + samples < AMORTISED_SAMPLES_UNCACHED:
            return None  # no cache to load from: it would be compiled in this process
    chain = robot.serial_chain
    if chain is None:
        return None
    mode = _product_mode()
    if path_loop and (mode is None or robot.n_joints != 6):
        return None
    return _kernel_module().Kernel(chain, mode)


def _count_solved(kernel, samples: int) -> None:
    if kernel is None:
        _solved[0] += samples


def _pose_error(solver: _Solver, p_t: np.ndarray, R_t: np.ndarray) -> np.ndarray:
    """Pose error from the configuration whose FK is in ``solver.data`` to the target."""
    M = solver.data.oMf[solver.fid]
    return np.concatenate((p_t - M.translation, pin.log3(R_t @ M.rotation.T)))


def _verify(
    solver: _Solver,
    robot: Robot,
    samples: PathSamples,
    Q: np.ndarray,
    iterations: np.ndarray,
    residual: np.ndarray,
    P: np.ndarray,
    mats: np.ndarray,
    jac: np.ndarray,
    kernel=None,
) -> np.ndarray | None:
    """Check every sample's residual by FK; polish the few that miss the tolerance.

    Also fills ``jac`` (m, 6, n) with the Jacobian at each solved configuration. Returns the
    kernel's lower bounds of the Jacobians' smallest singular values (for
    :func:`_clearly_regular`), or ``None`` without the kernel.
    """
    lower = None
    if kernel is not None:
        pos, rot, jac[:], lower = kernel.fk_jacobians(Q)
    else:
        model, data, fid = robot.model, robot.new_data(), robot.tcp_frame_id
        pos = np.empty((len(Q), 3))
        rot = np.empty((len(Q), 3, 3))
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for k, qk in enumerate(Q):
            jac[k] = pin.computeFrameJacobian(model, data, qk, fid, world)
            M = data.oMf[fid]
            pos[k] = M.translation
            rot[k] = M.rotation
    err_p = np.linalg.norm(P - pos, axis=1)
    E = mats @ rot.transpose(0, 2, 1)
    # SciPy checks that every matrix is a rotation (a determinant and a Gram matrix per
    # sample) and orthogonalises those that are not; the kernel checks it faster, and then
    # SciPy's conversion of valid matrices gives the same bits
    valid = kernel is not None and kernel.orthonormal(E)
    err_r = Rotation.from_matrix(E, assume_valid=valid).magnitude()
    residual[:, 0], residual[:, 1] = err_p, err_r
    st = solver.settings
    for k in np.flatnonzero((err_p > st.position_tol) | (err_r > st.orientation_tol)):
        q, e, it, ok = solver.solve(Q[k], P[k], mats[k], st.max_iterations)
        if not ok or abs(q - Q[k]).max() > st.branch_tol:
            wp = samples.nearest_waypoint(float(samples.s[k]))
            _raise_if_bad(robot, q, e, ok, int(k), float(samples.s[k]), wp)
        Q[k] = q
        jac[k] = solver.J
        if lower is not None:
            lower[k] = 0.0  # not recomputed for the polished sample: no claim
        iterations[k] += it
        residual[k] = _residual(e)
    return lower


def _continue(
    solver: _Solver,
    robot: Robot,
    path: CartesianPath,
    samples: PathSamples,
    k: int,
    q_prev: np.ndarray,
    p_t: np.ndarray,
    R_t: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Solve sample k from the solution at k-1 (whose Jacobian is in solver.J)."""
    st = solver.settings
    s_prev, s_goal = samples.s[k - 1], samples.s[k]
    # first-order predictor from the previous Jacobian
    q, e, total, ok = _predict_correct(
        solver, q_prev, p_t, R_t, st.max_iterations, float(s_goal - s_prev)
    )
    if ok and np.max(np.abs(q - q_prev)) <= st.max_joint_step:
        return q, e, total
    # bisect the path step: continuation through intermediate poses
    solver.error(q_prev, *_pose_at(path, s_prev))  # restore J at q_prev
    q_cur, s_cur = q_prev, s_prev
    h = (s_goal - s_prev) / 2
    depth = 0
    while s_cur < s_goal - 1e-15:
        s_next = min(s_cur + h, s_goal)
        pt, Rt = (p_t, R_t) if s_next >= s_goal else _pose_at(path, s_next)
        q_try, e, it, ok = _predict_correct(
            solver, q_cur, pt, Rt, st.max_iterations, float(s_next - s_cur)
        )
        total += it
        jump = np.max(np.abs(q_try - q_cur))
        if ok and jump <= st.max_joint_step:
            q_cur, s_cur = q_try, s_next
            continue
        depth += 1
        if depth > st.max_bisections:
            wp = samples.nearest_waypoint(s_next)
            sigma = float(np.linalg.svd(solver.J, compute_uv=False)[-1])
            if ok:
                raise IKError(
                    k,
                    float(s_goal),
                    wp,
                    _residual(e),
                    "branch flip",
                    None,
                    f"the joints would jump {jump:.3f} rad between neighbouring samples",
                )
            _raise_if_bad(robot, q_try, e, ok, k, float(s_goal), wp, sigma, st.singular_sigma)
        solver.error(q_cur, *_pose_at(path, s_cur))
        h /= 2
    return q_cur, e, total


def _predict_correct(
    solver: _Solver,
    q_prev: np.ndarray,
    p_t: np.ndarray,
    R_t: np.ndarray,
    max_iterations: int,
    h: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, int, bool]:
    """Predictor from solver.J at q_prev over ``h`` [m] of path, then Newton.

    Checks the corrector stays close to the predictor.
    """
    q_pred = q_prev + solver.predict(_pose_error(solver, p_t, R_t), h, q_prev)
    q, e, it, ok = solver.solve(q_pred, p_t, R_t, max_iterations)
    if ok and np.max(np.abs(q - q_pred)) > solver.settings.branch_tol:
        ok = False  # the corrector jumped: treat as a failure, the caller bisects
    return q, e, it + 1, ok


def _pose_at(path: CartesianPath, s: float) -> tuple[np.ndarray, np.ndarray]:
    p, R = path.pose(np.array([s]))
    rot: Rotation = R
    return p[0], rot.as_matrix()[0]


def refine_joint_path(
    robot: Robot,
    path: CartesianPath,
    joint_path: JointPath,
    tolerance: float = 2e-5,
    settings: IKSettings | None = None,
    max_rounds: int = 12,
) -> JointPath:
    """Add IK samples where the joint spline strays from the path between samples.

    The output joints come from :meth:`JointPath.spline`; between two samples its forward
    kinematics can leave the Cartesian path where the joints turn sharply (a tight turn, a
    reversal of direction, a near-singular stretch). Each round checks the midpoint of every
    step and solves the IK there where the TCP would be more than ``tolerance`` [m] (or
    ``tolerance`` per metre in orientation [rad]) off; the new samples make the grid uneven
    only where it has to be.

    Returns:
        ``joint_path`` itself when nothing needed refining, else a denser joint path.
    """
    settings = settings or IKSettings()
    solver = _Solver(robot, settings, joint_path.reference)
    kernel = _kernel_for(robot, settings.backend, 0)  # only if loaded (or asked for)
    for _ in range(max_rounds):
        # a point inside every step (the middle in u: no arc-length inversion needed)
        u_mid = 0.5 * (joint_path.samples.u[1:] + joint_path.samples.u[:-1])
        mid = path.s_of_u(u_mid)
        q_mid = joint_path.spline()(mid)
        p_mid = path.position_at_u(u_mid)  # positions only: rotations where a point is re-solved
        fk = robot.fk_positions(q_mid) if kernel is None else kernel.fk_positions(q_mid)
        bad = np.flatnonzero(np.linalg.norm(fk - p_mid, axis=1) > tolerance)
        if len(bad) == 0:
            return joint_path
        mats = path.pose_at_u(u_mid)[1].as_matrix()
        q_new = np.empty((len(bad), robot.n_joints))
        res_new = np.empty((len(bad), 2))
        for i, j in enumerate(bad):
            q, e, _, ok = solver.solve(q_mid[j], p_mid[j], mats[j], settings.max_iterations)
            if not ok or np.max(np.abs(q - q_mid[j])) > settings.max_joint_step:
                q, e, _, ok = solver.solve(
                    joint_path.q[j], p_mid[j], mats[j], settings.max_iterations
                )
            if not ok:
                wp = joint_path.samples.nearest_waypoint(float(mid[j]))
                _raise_if_bad(robot, q, e, ok, int(j), float(mid[j]), wp)
            q_new[i] = q
            res_new[i] = _residual(e)
        joint_path = _merge(robot, path, joint_path, mid[bad], q_new, res_new, solver)
    return joint_path


def _merge(
    robot: Robot,
    path: CartesianPath,
    jp: JointPath,
    s_new: np.ndarray,
    q_new: np.ndarray,
    res_new: np.ndarray,
    solver: _Solver,
) -> JointPath:
    """A joint path with the samples (s_new, q_new) inserted in order."""
    s_all = np.concatenate([jp.s, s_new])
    order = np.argsort(s_all, kind="stable")
    samples = path.samples_at(s_all[order])
    q = np.concatenate([jp.q, q_new])[order]
    jac = np.array([robot.jacobian(qk) for qk in q_new])
    tangent_new = path.tangent(path.u_of_s(s_new))
    if solver.square:
        dq_new = np.array(
            [np.linalg.lstsq(J, tv, rcond=None)[0] for J, tv in zip(jac, tangent_new, strict=True)]
        )
    else:
        dq_new = solver.rates(q_new, jac, tangent_new)
    it_new = np.ones(len(s_new), dtype=int)
    return JointPath(
        samples,
        q,
        np.concatenate([jp.dq_ds, dq_new])[order],
        np.concatenate([jp.iterations, it_new])[order],
        np.concatenate([jp.residual, res_new])[order],
        np.concatenate([jp.jacobian, jac])[order],
        jp.reference,
    )
