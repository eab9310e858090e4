"""Numerical IK: single poses, a painter6 stroke, q'(s), and the failure reports."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from sprayplan.errors import IKError, ScenarioError
from sprayplan.kinematics.ik import IKBackend, IKSettings, solve_path, solve_pose
from sprayplan.kinematics.path import CartesianPath, PathSamples
from sprayplan.kinematics.robot import Robot
from sprayplan.kinematics.robots import urdf_path, urdf_text

SEED = np.radians([0, 30, 0, -40, 60, -40])
GUN_X = Rotation.from_euler("xyz", [0, 90, 0], degrees=True)  # gun pointing +x


@pytest.fixture(scope="module")
def painter():
    return Robot.builtin("painter6")


def _pose_error(robot: Robot, q: np.ndarray, p: np.ndarray, R: np.ndarray) -> tuple[float, float]:
    M = robot.fk(q)
    dp = float(np.linalg.norm(M.translation - p))
    dr = float(Rotation.from_matrix(M.rotation @ R.T).magnitude())
    return dp, dr


def _plane_path(points) -> CartesianPath:
    P = np.asarray(points, dtype=float)
    return CartesianPath(P, Rotation.concatenate([GUN_X] * len(P)))


def _head(samples: PathSamples, k: int) -> PathSamples:
    """The first k samples."""
    return PathSamples(
        samples.s[:k],
        samples.u[:k],
        samples.position[:k],
        samples.rotation[:k],
        samples.tangent[:k],
        samples.waypoint_s,
        samples.waypoint_numbers,
    )


def _robot_with_limits(tmp_path, limits: dict[str, tuple[float, float]], name: str) -> Robot:
    """painter6 with the given joints' position limits replaced [rad]."""
    text = urdf_text("painter6")
    for joint, (lo, hi) in limits.items():
        block = re.search(rf'<joint name="{joint}".*?</joint>', text, re.S).group(0)
        new = re.sub(r'lower="[^"]*" upper="[^"]*"', f'lower="{lo:.9f}" upper="{hi:.9f}"', block)
        assert new != block
        text = text.replace(block, new)
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    return Robot.from_urdf(path, "gun_tip", home=Robot.builtin("painter6").home, name=name)


@pytest.fixture(scope="module")
def unlimited(tmp_path_factory):
    """painter6 with every position limit opened to +-9 rad: the same kinematics."""
    tmp = tmp_path_factory.mktemp("unlimited")
    joints = {f"joint_{i}": (-9.0, 9.0) for i in range(1, 7)}
    return _robot_with_limits(tmp, joints, "painter6_unlimited")


# ---------------------------------------------------------------------- single poses
def test_solve_pose_reaches_random_reachable_poses(painter):
    rng = np.random.default_rng(0)
    lo = np.maximum(painter.q_lower, -np.pi) + 0.2
    hi = np.minimum(painter.q_upper, np.pi) - 0.2
    for _ in range(15):
        q_true = rng.uniform(lo, hi)
        target = painter.fk(q_true)
        q0 = q_true + rng.normal(0.0, 0.05, 6)
        q = solve_pose(painter, target, q0)
        dp, dr = _pose_error(painter, q, target.translation, target.rotation)
        assert dp <= 1e-6 and dr <= 1e-6
        assert painter.within_limits(q).all()


def test_solve_pose_from_home(painter):
    target = pin.SE3(GUN_X.as_matrix(), np.array([2.0, 0.2, 1.1]))
    q = solve_pose(painter, target)
    dp, dr = _pose_error(painter, q, target.translation, target.rotation)
    assert dp <= 1e-6 and dr <= 1e-6


def test_solve_pose_unreachable_raises(painter):
    target = pin.SE3(GUN_X.as_matrix(), np.array([5.0, 0.0, 1.1]))
    with pytest.raises(IKError) as err:
        solve_pose(painter, target, SEED)
    assert err.value.sample_index == 0
    assert err.value.residual[0] > 1.0  # metres away


def test_ik_settings_validate():
    with pytest.raises(ValueError, match="position_tol"):
        IKSettings(position_tol=0.0)
    with pytest.raises(ValueError, match="branch_tol"):
        IKSettings(branch_tol=-1.0)


def test_ik_backend_by_name_and_its_choices():
    assert IKSettings().backend is IKBackend.AUTO
    assert IKSettings(backend="pinocchio").backend is IKBackend.PINOCCHIO
    with pytest.raises(ScenarioError, match="auto, compiled, pinocchio") as err:
        IKSettings(backend="fast")
    assert err.value.field == "ik.backend"


# ---------------------------------------------------------------------- a stroke
STROKE = [[2.0, -0.8, 0.7], [2.0, -0.2, 0.9], [2.0, 0.5, 1.2], [2.0, 1.4, 1.5]]


@pytest.fixture(scope="module")
def stroke(painter):
    path = _plane_path(STROKE)
    samples = path.sample(0.01)
    calls = []
    joint_path = solve_path(
        painter, path, samples, SEED, progress=lambda done, total: calls.append((done, total))
    )
    return path, samples, joint_path, calls


def test_stroke_every_sample_on_the_pose(painter, stroke):
    _, samples, jp, _ = stroke
    R = samples.rotation.as_matrix()
    assert jp.q.shape == (len(samples), 6)
    np.testing.assert_array_equal(jp.s, samples.s)
    for k, q in enumerate(jp.q):
        dp, dr = _pose_error(painter, q, samples.position[k], R[k])
        assert dp <= 1e-6 and dr <= 1e-6, (k, dp, dr)
    assert np.all(jp.residual[:, 0] <= 1e-6) and np.all(jp.residual[:, 1] <= 1e-6)
    assert all(painter.within_limits(q).all() for q in jp.q)


def test_stroke_holds_one_branch(painter, stroke):
    _, samples, jp, _ = stroke
    dq = np.abs(np.diff(jp.q, axis=0))
    # a 1 cm step moves no joint more than a few hundredths of a radian (no branch flip)
    assert dq.max() < 0.05
    # ... and the step agrees with the first-order prediction q' ds
    ds = np.diff(samples.s)[:, None]
    predicted = 0.5 * (jp.dq_ds[1:] + jp.dq_ds[:-1]) * ds
    assert np.max(np.abs(np.diff(jp.q, axis=0) - predicted)) < 1e-3


def test_joint_spline_is_built_once(stroke):
    _, _, jp, _ = stroke
    spline = jp.spline()
    assert jp.spline() is spline
    np.testing.assert_allclose(spline(jp.s), jp.q, atol=1e-12)


def test_stroke_converges_fast(stroke):
    _, _, jp, calls = stroke
    assert np.median(jp.iterations) <= 2
    assert calls[-1] == (len(jp.s), len(jp.s))


def test_stroke_min_sigma_is_about_the_smallest_singular_value(painter, stroke):
    _, _, jp, _ = stroke
    for k in range(0, len(jp.s), 17):
        sigma = np.linalg.svd(painter.jacobian(jp.q[k]), compute_uv=False)[-1]
        assert jp.min_sigma[k] == pytest.approx(sigma, rel=1e-2)
    assert np.all(jp.min_sigma > 1e-3)


def test_dq_ds_matches_finite_differences_of_solved_path(stroke):
    _, samples, jp, _ = stroke
    s, q = samples.s, jp.q
    k = np.arange(2, len(s) - 3)  # centred stencils on the uniform steps only
    d1 = (q[k + 1] - q[k - 1]) / (s[k + 1] - s[k - 1])[:, None]
    d2 = (q[k + 2] - q[k - 2]) / (s[k + 2] - s[k - 2])[:, None]
    richardson = (4 * d1 - d2) / 3  # O(ds^4) truncation
    # a loose bound (|q'| is ~1 rad/m): catches a wrong frame, sign or scale; the precise
    # comparison is test_jacobian_quantities_are_those_of_the_solved_configuration
    np.testing.assert_allclose(jp.dq_ds[k], richardson, atol=5e-3)


def _fine_dq_ds(robot, path, s: float, q_near: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """dq/ds by central differences of IK solved to 1e-11 at s +- h (error ~1e-7 rad/m)."""
    tight = IKSettings(position_tol=1e-11, orientation_tol=1e-11)
    qs = []
    for sk in (s + h, s - h):
        p, R = path.pose(np.array([sk]))
        qs.append(solve_pose(robot, pin.SE3(R.as_matrix()[0], p[0]), q_near, tight))
    return (qs[0] - qs[1]) / (2 * h)


def test_jacobian_quantities_are_those_of_the_solved_configuration(painter, stroke):
    path, samples, jp, _ = stroke
    for k in range(3, len(samples) - 3, 7):
        sigma = np.linalg.svd(painter.jacobian(jp.q[k]), compute_uv=False)[-1]
        assert jp.min_sigma[k] == pytest.approx(sigma, rel=1e-6), k
        fd = _fine_dq_ds(painter, path, samples.s[k], jp.q[k])
        np.testing.assert_allclose(jp.dq_ds[k], fd, atol=1e-5, err_msg=f"sample {k}")


# ---------------------------------------------------------------------- failures
UNREACHABLE = [[2.0, -0.3, 1.1], [2.0, 0.3, 1.1], [5.0, 0.3, 1.1]]


@pytest.fixture(scope="module")
def unreachable(painter):
    path = _plane_path(UNREACHABLE)
    samples = path.sample(0.01)
    with pytest.raises(IKError) as err:
        solve_path(painter, path, samples, SEED)
    return path, samples, err.value


def test_unreachable_waypoint_names_the_sample(painter, unreachable):
    path, samples, e = unreachable
    k = e.sample_index
    assert 0 < k < len(samples)
    assert e.arc_length == pytest.approx(samples.s[k], abs=1e-12)
    wp_s = path.s_of_u(
        np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(np.array(UNREACHABLE), axis=0), axis=1))]
        )
    )
    assert e.waypoint_index == int(np.argmin(np.abs(wp_s - samples.s[k])))
    assert f"sample {k}" in str(e)
    # the failing sample lies at the edge of the workspace, and everything before it is solved
    assert np.hypot(*samples.position[k, :2]) > 2.4
    jp = solve_path(painter, path, _head(samples, k), SEED)
    assert len(jp.q) == k


def test_unreachable_sample_fails_without_joint_limits_too(unlimited, unreachable):
    """The failing pose is out of reach whatever the limits: the cause is reach."""
    path, samples, e = unreachable
    with pytest.raises(IKError) as err:
        solve_path(unlimited, path, samples, SEED)
    assert err.value.sample_index == e.sample_index
    assert err.value.cause == "reach"


def test_unreachable_waypoint_cause_is_reach(unreachable):
    _, _, e = unreachable
    assert e.cause == "reach", str(e)
    assert e.joint is None


@pytest.mark.parametrize("distance", [2.0, 6.0])
def test_a_first_pose_beyond_the_link_lengths_tries_no_other_seed(painter, monkeypatch, distance):
    """Other seeds are tried for a first pose the given seed misses, unless no configuration
    reaches it (beyond the sum of the link lengths): then the first attempt is the answer."""
    from sprayplan.kinematics import ik
    from sprayplan.kinematics.reach import reach_bound

    assert 2.0 < reach_bound(painter) < 6.0
    attempts = []
    solve = ik._Solver.solve
    monkeypatch.setattr(
        ik._Solver, "solve", lambda self, q0, *a: attempts.append(q0) or solve(self, q0, *a)
    )
    solver = ik._Solver(painter, IKSettings(), painter.home)
    R = Rotation.from_euler("y", 90, degrees=True).as_matrix()
    # the given seed: a configuration far from any solution, so that its Newton fails
    q, e, _, ok = solver.solve_first(painter.home + 3.0, np.array([distance, 0.0, 1.0]), R)
    if distance > reach_bound(painter):
        assert not ok and len(attempts) == 1 and np.linalg.norm(e[:3]) > 1.0
    else:
        assert ok and len(attempts) > 1  # found from another seed
        assert _pose_error(painter, q, np.array([distance, 0.0, 1.0]), R)[0] < 1e-6


def test_pose_beyond_a_joint_limit_names_the_joint(painter, tmp_path):
    limit = np.radians(5.0)
    narrow = _robot_with_limits(tmp_path, {"joint_1": (-limit, limit)}, "painter6_narrow")
    path = _plane_path([[2.0, 0.0, 1.1], [2.0, 1.2, 1.1]])
    samples = path.sample(0.01)
    with pytest.raises(IKError) as err:
        solve_path(narrow, path, samples, SEED)
    e = err.value
    assert e.cause == "joint limit"
    assert e.joint == "joint_1"
    assert "joint_1" in str(e)
    # the same path on the full-range robot: the first sample that needs |q1| > 5 deg
    free = solve_path(painter, path, samples, SEED)
    beyond = np.flatnonzero(np.abs(free.q[:, 0]) > limit + 1e-9)
    assert len(beyond) and beyond[0] > 0
    assert e.sample_index == beyond[0]
    assert e.arc_length == pytest.approx(samples.s[beyond[0]], abs=1e-12)
    assert e.residual[0] <= 1e-6  # reachable, just not within the limit


def test_builtin_urdf_is_the_one_loaded(painter):
    assert painter.source == str(urdf_path("painter6"))
