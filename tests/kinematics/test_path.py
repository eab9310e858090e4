"""CartesianPath: interpolation, arc length, constant-step samples and tangents.

References are independent of the module's arc-length machinery: a reference spline built
from the documented construction (chord-length ``make_interp_spline``) measured by dense
polylines, and finite differences of the path's own pose evaluation.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline
from scipy.spatial.transform import Rotation

from sprayplan.errors import PathError
from sprayplan.kinematics.path import (
    DEVIATION_FLOOR,
    REFUSE_SEGMENT_RATIO,
    REFUSE_SPACING_RATIO,
    WARN_SPACING_RATIO,
    CartesianPath,
)

WAYPOINTS = np.array(
    [
        [2.0, -0.8, 0.7],
        [2.0, 0.3, 0.75],
        [2.05, 1.4, 0.9],
        [2.0, 1.2, 1.2],
        [1.95, 0.0, 1.3],
        [2.0, -0.6, 1.5],
    ]
)
ANGLES = np.array([[0, 90, 0], [5, 85, 0], [0, 90, 10], [-10, 80, 5], [0, 95, -5], [0, 90, 0]])


@pytest.fixture(scope="module")
def path():
    return CartesianPath(WAYPOINTS, Rotation.from_euler("xyz", ANGLES, degrees=True))


def _rz(degrees: list[float]) -> Rotation:
    return Rotation.from_euler("z", np.reshape(degrees, (-1, 1)), degrees=True)


def _chord_u(P: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])


def _reference_spline(P: np.ndarray):
    """The documented construction: not-a-knot spline over the chord-length parameter."""
    return make_interp_spline(_chord_u(P), P, k=min(3, len(P) - 1))


def _polyline_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _curve_length(spline, u0: float, u1: float, n: int) -> float:
    return _polyline_length(spline(np.linspace(u0, u1, n)))


# ---------------------------------------------------------------------- interpolation
def test_passes_through_every_waypoint(path):
    rotations = Rotation.from_euler("xyz", ANGLES, degrees=True)
    s_w = path.s_of_u(_chord_u(WAYPOINTS))
    assert s_w[0] == 0.0
    assert s_w[-1] == pytest.approx(path.length, rel=1e-12)
    assert np.all(np.diff(s_w) > 0)
    pos, rot = path.pose(s_w)
    np.testing.assert_allclose(pos, WAYPOINTS, atol=1e-9)
    np.testing.assert_allclose((rot * rotations.inv()).magnitude(), 0.0, atol=1e-9)
    np.testing.assert_allclose(path.position(s_w), WAYPOINTS, atol=1e-9)


def test_matches_the_documented_chord_length_spline(path):
    ref = _reference_spline(WAYPOINTS)
    u = np.linspace(0, _chord_u(WAYPOINTS)[-1], 57)
    np.testing.assert_allclose(path.position(path.s_of_u(u)), ref(u), atol=1e-9)


def test_arc_length_equals_dense_polyline(path):
    ref = _reference_spline(WAYPOINTS)
    dense = _curve_length(ref, 0.0, _chord_u(WAYPOINTS)[-1], 200_001)
    assert path.length == pytest.approx(dense, rel=1e-6)
    # the path's own positions over arc length trace the same length
    assert _polyline_length(path.position(np.linspace(0, path.length, 200_001))) == (
        pytest.approx(path.length, rel=1e-6)
    )


def test_s_of_u_is_arc_length_and_u_of_s_inverts_it(path):
    ref = _reference_spline(WAYPOINTS)
    u_end = _chord_u(WAYPOINTS)[-1]
    rng = np.random.default_rng(0)
    u = np.sort(rng.uniform(0, u_end, 12))
    for ui, si in zip(u, path.s_of_u(u), strict=True):
        assert si == pytest.approx(_curve_length(ref, 0.0, ui, 40_001), rel=1e-6)
    np.testing.assert_allclose(path.u_of_s(path.s_of_u(u)), u, atol=1e-9)
    s = rng.uniform(0, path.length, 50)
    np.testing.assert_allclose(path.s_of_u(path.u_of_s(s)), s, atol=1e-9)
    assert path.u_of_s(np.array([0.0]))[0] == 0.0
    assert path.u_of_s(np.array([path.length]))[0] == pytest.approx(u_end, abs=1e-9)


# ---------------------------------------------------------------------- sampling
@pytest.mark.parametrize("ds", [0.01, 0.037, 0.25])
def test_sample_steps_are_ds_in_true_arc_length(path, ds):
    samples = path.sample(ds)
    ref = _reference_spline(WAYPOINTS)
    s = samples.s
    assert s[0] == 0.0 and s[-1] == pytest.approx(path.length, rel=1e-12)
    steps = np.diff(s)
    np.testing.assert_allclose(steps[:-1], ds, rtol=1e-12)
    # expected last step, from the length alone
    n_full = int(np.floor(path.length / ds + 1e-9))
    rest = path.length - n_full * ds
    expected_last = rest if rest > 0.25 * ds else ds + rest
    assert steps[-1] == pytest.approx(expected_last, abs=1e-9)
    assert 0.25 * ds < steps[-1] <= 1.25 * ds + 1e-12
    # true arc length between consecutive samples, by dense polylines of the reference spline
    np.testing.assert_allclose(ref(samples.u), samples.position, atol=1e-9)
    pick = np.linspace(0, len(s) - 2, min(25, len(s) - 1)).astype(int)
    for k in pick:
        measured = _curve_length(ref, samples.u[k], samples.u[k + 1], 5_001)
        assert measured == pytest.approx(steps[k], rel=1e-6)
    # poses and tangents are those of the path at s
    pos, rot = path.pose(s)
    np.testing.assert_allclose(samples.position, pos, atol=1e-9)
    np.testing.assert_allclose((samples.rotation * rot.inv()).magnitude(), 0.0, atol=1e-9)
    np.testing.assert_allclose(samples.tangent, path.tangent(samples.u), atol=1e-12)
    np.testing.assert_allclose(samples.waypoint_s, path.s_of_u(_chord_u(WAYPOINTS)), atol=1e-12)
    assert len(samples) == len(s)


def test_sample_merges_a_tiny_last_step():
    P = np.array([[0.0, 0.0, 0.0], [1.005, 0.0, 0.0]])
    path = CartesianPath(P, Rotation.identity(2))
    samples = path.sample(0.1)  # 10 full steps and 5 mm left: merged into the last one
    assert len(samples) == 11
    np.testing.assert_allclose(np.diff(samples.s)[:-1], 0.1, rtol=1e-12)
    assert np.diff(samples.s)[-1] == pytest.approx(0.105, abs=1e-12)
    samples = path.sample(0.2)  # 5 full steps, 5 mm left (< ds/4): merged
    assert np.diff(samples.s)[-1] == pytest.approx(0.205, abs=1e-12)
    samples = path.sample(0.3)  # 3 full steps, 0.105 left (> ds/4): kept
    np.testing.assert_allclose(np.diff(samples.s), [0.3, 0.3, 0.3, 0.105], atol=1e-12)


def test_sample_step_longer_than_path():
    path = CartesianPath(np.array([[0.0, 0, 0], [0.1, 0, 0]]), Rotation.identity(2))
    samples = path.sample(1.0)
    np.testing.assert_allclose(samples.s, [0.0, 0.1], atol=1e-12)


@pytest.mark.parametrize("ds", [0.0, -0.1, np.nan, np.inf])
def test_sample_rejects_bad_step(path, ds):
    with pytest.raises(PathError):
        path.sample(ds)


def test_nearest_waypoint(path):
    samples = path.sample(0.05)
    ws = samples.waypoint_s
    for i, w in enumerate(ws):
        assert samples.nearest_waypoint(w) == i
        assert samples.nearest_waypoint(w + 1e-4) == i
    mid = 0.5 * (ws[1] + ws[2])
    assert samples.nearest_waypoint(mid - 1e-3) == 1
    assert samples.nearest_waypoint(mid + 1e-3) == 2


# ---------------------------------------------------------------------- tangent
def test_tangent_matches_finite_differences(path):
    h = 1e-5
    s = np.linspace(0.02, path.length - 0.02, 40)
    tangent = path.tangent(path.u_of_s(s))
    np.testing.assert_allclose(np.linalg.norm(tangent[:, :3], axis=1), 1.0, atol=1e-12)
    fd_lin = (path.position(s + h) - path.position(s - h)) / (2 * h)
    np.testing.assert_allclose(tangent[:, :3], fd_lin, atol=1e-6)
    _, Rp = path.pose(s + h)
    _, Rm = path.pose(s - h)
    fd_ang = (Rp * Rm.inv()).as_rotvec() / (2 * h)  # left (base-frame) increment
    np.testing.assert_allclose(tangent[:, 3:], fd_ang, atol=1e-5)
    # the body-frame rate is a different vector here: the test can tell the two apart
    fd_body = (Rm.inv() * Rp).as_rotvec() / (2 * h)
    assert np.max(np.abs(fd_body - fd_ang)) > 1e-2


# ---------------------------------------------------------------------- small paths
def test_two_waypoints_give_a_straight_line():
    P = np.array([[0.5, -0.2, 1.0], [1.5, 0.6, 0.4]])
    R = Rotation.from_euler("xyz", [[0, 90, 0], [20, 60, -10]], degrees=True)
    path = CartesianPath(P, R)
    d = P[1] - P[0]
    assert path.length == pytest.approx(np.linalg.norm(d), rel=1e-12)
    s = np.linspace(0, path.length, 33)
    expected = P[0] + np.outer(s / path.length, d)
    np.testing.assert_allclose(path.position(s), expected, atol=1e-12)
    np.testing.assert_allclose(
        path.tangent(path.u_of_s(s))[:, :3], np.tile(d / np.linalg.norm(d), (33, 1)), atol=1e-12
    )
    pos, rot = path.pose(np.array([0.0, path.length]))
    np.testing.assert_allclose(pos, P, atol=1e-12)
    np.testing.assert_allclose((rot * R.inv()).magnitude(), 0.0, atol=1e-9)


def test_three_waypoints_interpolate():
    P = np.array([[0.0, 0.0, 0.0], [0.5, 0.3, 0.0], [1.0, 0.0, 0.2]])
    R = _rz([0, 30, 60])
    path = CartesianPath(P, R)
    assert path.degree == 2
    pos, rot = path.pose(path.s_of_u(_chord_u(P)))
    np.testing.assert_allclose(pos, P, atol=1e-9)
    np.testing.assert_allclose((rot * R.inv()).magnitude(), 0.0, atol=1e-9)
    dense = _curve_length(_reference_spline(P), 0.0, _chord_u(P)[-1], 200_001)
    assert path.length == pytest.approx(dense, rel=1e-6)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_collinear_waypoints_give_a_straight_line(n):
    rng = np.random.default_rng(n)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.1, 0.9, n - 2)), [1.0]])
    a, b = np.array([0.3, -0.5, 1.0]), np.array([1.8, 0.7, 0.2])
    P = a + np.outer(t, b - a)
    path = CartesianPath(P, Rotation.identity(n))
    L = np.linalg.norm(b - a)
    assert path.length == pytest.approx(L, rel=1e-9)
    s = np.linspace(0, L, 41)
    np.testing.assert_allclose(path.position(s), a + np.outer(s / L, b - a), atol=1e-9)


# ---------------------------------------------------------------------- bad input
def test_duplicate_consecutive_waypoints_are_dropped_with_a_warning():
    P = np.array([[0.0, 0.0, 0.0], [0.5, 0.2, 0.0], [0.5, 0.2, 0.0], [1.0, 0.0, 0.3]])
    R = _rz([0, 20, 20, 40])
    with pytest.warns(UserWarning, match="waypoint 2"):
        path = CartesianPath(P, R)
    np.testing.assert_array_equal(path.waypoint_indices, [0, 1, 3])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clean = CartesianPath(P[[0, 1, 3]], R[[0, 1, 3]])
    s = np.linspace(0, clean.length, 17)
    assert path.length == pytest.approx(clean.length, rel=1e-12)
    np.testing.assert_allclose(path.position(s), clean.position(s), atol=1e-12)


def test_same_position_other_orientation_raises():
    P = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]])
    R = _rz([0, 0, 30, 30])
    with pytest.raises(PathError, match="waypoint 2"):
        CartesianPath(P, R)


@pytest.mark.parametrize("n", [0, 1])
def test_fewer_than_two_waypoints_raise(n):
    with pytest.raises(PathError):
        CartesianPath(np.zeros((n, 3)), Rotation.identity(n) if n else Rotation.identity(1)[:0])


def test_all_waypoints_the_same_point_raise():
    with pytest.warns(UserWarning), pytest.raises(PathError):
        CartesianPath(np.ones((3, 3)), Rotation.identity(3))


def test_mismatched_or_bad_arrays_raise():
    with pytest.raises(PathError):
        CartesianPath(np.zeros((3, 2)), Rotation.identity(3))
    with pytest.raises(PathError):
        CartesianPath(np.array([[0, 0, 0], [1.0, 0, 0], [2, 0, 0]]), Rotation.identity(2))
    with pytest.raises(PathError, match="waypoint 1"):
        CartesianPath(np.array([[0, 0, 0], [np.nan, 0, 0], [2, 0, 0]]), Rotation.identity(3))


# ---------------------------------------------------------------------- polyline deviation
def _gun(P) -> CartesianPath:
    P = np.asarray(P, dtype=float)
    return CartesianPath(P, Rotation.identity(len(P)))


def _point_segment_distance(X: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    t = np.clip((X - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(X - (a + t[:, None] * (b - a)), axis=1)


def test_polyline_deviation_against_a_dense_reference(path):
    """The documented measure, from the reference spline at 5,000 points per segment."""
    ref = _reference_spline(WAYPOINTS)
    u = _chord_u(WAYPOINTS)
    expected = [
        _point_segment_distance(
            ref(np.linspace(u[i], u[i + 1], 5000)), WAYPOINTS[i], WAYPOINTS[i + 1]
        ).max()
        for i in range(len(WAYPOINTS) - 1)
    ]
    np.testing.assert_allclose(path.polyline_deviations(), expected, rtol=2e-3, atol=1e-6)


def test_straight_path_does_not_deviate():
    straight = _gun([[2.0, -0.3, 1.1], [2.0, 0.1, 1.1], [2.0, 0.5, 1.1], [2.0, 0.9, 1.1]])
    assert straight.polyline_deviations().max() < 1e-12


def test_paper_raster_passes_without_a_warning(paper_scenario):
    """The thresholds leave the paper's raster, U-turns included, a margin of about 2."""
    path = paper_scenario.path
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        worst = path.check_polyline_deviation()
    dev = path.polyline_deviations()
    assert dev.max() == pytest.approx(0.0628, abs=5e-4)  # off a 1.79 m stroke
    assert dev[3] == pytest.approx(0.0475, abs=5e-4)  # off a 0.25 m U-turn
    assert worst.deviation / worst.spacing == pytest.approx(0.515, abs=0.005)
    assert worst.deviation / worst.spacing < WARN_SPACING_RATIO / 1.9
    assert (worst.start, worst.end) == (worst.segment, worst.segment + 1)


@pytest.mark.parametrize(
    "points, words",
    [
        # two waypoints 1 um apart: a 77 mm swing off a 0.4 m stroke
        (
            [[2.0, 0.0, 1.1], [2.0, 0.2, 1.1], [2.0, 0.2, 1.100001], [2.0, 0.4, 1.1]],
            ["waypoints 0 and 1 strays 77 mm", "waypoints 1 and 2 beside it 0.001 mm apart"],
        ),
        # a raster by its 8 corners: 1.34 m off the corners' polyline
        (
            [[2, -0.7, 1.5], [2, 1.3, 1.5], [2, 1.3, 1.25], [2, -0.7, 1.25], [2, -0.7, 1.0],
             [2, 1.3, 1.0], [2, 1.3, 0.75], [2, -0.7, 0.75]],
            ["waypoints 0 and 1 strays 1.338 m", "segment 2.000 m long"],
        ),
    ],
    ids=["1um-apart", "raster-by-corners"],
)  # fmt: skip
def test_far_deviation_is_refused_with_figure_and_waypoints(points, words):
    path = _gun(points)
    with pytest.raises(PathError) as info:
        path.check_polyline_deviation()
    for text in words:
        assert text in str(info.value)


def test_moderate_deviation_warns_and_names_the_waypoints():
    fillet = _gun([[2.0, 0.0, 1.0], [2.0, 0.5, 1.0], [2.0, 0.51, 1.01], [2.0, 0.51, 1.5]])
    with pytest.warns(UserWarning) as caught:
        worst = fillet.check_polyline_deviation()
    assert len(caught) == 1
    message = str(caught[0].message)
    assert "between waypoints 0 and 1 strays 99.4 mm" in message
    assert "waypoints 1 and 2 beside it 14.1 mm apart" in message
    assert WARN_SPACING_RATIO < worst.deviation / worst.spacing < REFUSE_SPACING_RATIO
    assert worst.deviation < REFUSE_SEGMENT_RATIO * worst.length


def test_deviation_numbers_waypoints_as_in_the_callers_list():
    """A dropped repeat keeps its number: the segment after it is 'waypoints 2 and 3'."""
    P = [[2.0, 0.0, 1.0], [2.0, 0.5, 1.0], [2.0, 0.5, 1.0], [2.0, 0.51, 1.01], [2.0, 0.51, 1.5]]
    with pytest.warns(UserWarning, match="waypoint 2 repeats waypoint 1"):
        path = _gun(P)
    with pytest.warns(UserWarning, match="waypoints 1 and 3 beside it"):
        worst = path.check_polyline_deviation()
    assert (worst.segment, worst.start, worst.end) == (0, 0, 1)


def test_tiny_deviation_never_warns():
    """Below DEVIATION_FLOOR nothing is said, however close the waypoints (a 2 mm dab)."""
    dab = _gun([[2.0, 0.0, 1.1], [2.0, 0.001, 1.1], [2.0, 0.001, 1.1005], [2.0, 0.002, 1.1]])
    assert dab.polyline_deviations().max() < DEVIATION_FLOOR
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dab.check_polyline_deviation()
