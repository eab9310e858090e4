"""Film in the loop: the program tuned to the spec from the film it lays.

Two corrections, each measured on the computed film (:mod:`.film`, forward kinematics of the
planned joints), never on a model of it:

* :func:`calibrate`: the mean inside the edge margin brought to ``spec.thickness_um`` (or,
  without a spec, to ``brush.target_thickness_um``). Without the gun's flow in the job, the
  build rate is scaled (the film is linear in it: exact). With it, the painting speed is
  re-planned (the film goes as one over the speed), up to ``limits.speed``.
* :func:`speed_cap_from_film`: where the film is still off along the strokes (slow-downs near
  the part, the ends of the strokes at the part's outline, what the speed set from the
  surface's curvature, :mod:`.surface_speed`, leaves), a TCP speed cap along the path: at
  each gun-on sample, the speed there times the local film over the target (the film goes as
  one over the speed), the local film the mean over the part within half a pitch of where the
  gun aims, smoothed over the fan's depth, at most ``limits.speed``. The planner takes it as a
  cap (:func:`sprayplan.planning.planner.plan`, ``speed_cap``), so every limit still holds;
  the program is re-planned, re-calibrated, and kept only if its share in the spec's band grew
  (:func:`tune`, a few rounds at most).

Peer planners (TOPP-RA, Ruckig, MoveIt) do not know the film; paint simulators compute it and
leave the correction to a person.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.spatial import cKDTree

__all__ = [
    "Tuning",
    "Replanner",
    "Calibrated",
    "Tuned",
    "calibrate",
    "speed_cap_from_film",
    "tune",
    "ROUNDS",
]

#: Rounds of speed correction at most.
ROUNDS = 2


@dataclass(frozen=True)
class Tuning:
    """What the film loop did.

    Attributes:
        shares: the share of the part in the spec's band after calibration, then after each
            round of speed correction tried.
        accepted: rounds kept (a round is kept only when its share is larger).
    """

    shares: tuple[float, ...]
    accepted: int


class Replanner(Protocol):
    """What the film loop needs of the pipeline: the program again, its film, its figures.

    :class:`sprayplan.painting.paint.Replanner` is the pipeline's, over one raster and one
    surface grid.
    """

    def program(self, job, speed_cap=None):
        """The whole program of ``job`` (at its paint speed; ``speed_cap`` along the path)."""
        ...

    def film(self, job, program) -> np.ndarray:
        """(P,) the film [µm] ``program`` lays with ``job``'s spray."""
        ...

    def spec(self, job, film: np.ndarray):
        """The spec's figures of ``film`` over the whole part."""
        ...


@dataclass(frozen=True, eq=False)
class Calibrated:
    """:func:`calibrate`'s result.

    Attributes:
        job: the job with the calibrated build rate (or paint speed).
        program: the program re-planned at the calibrated speed, or ``None`` when the speed
            did not change (the build rate did).
        film: (P,) the film [µm] of the calibrated job.
    """

    job: object
    program: object | None
    film: np.ndarray


@dataclass(frozen=True, eq=False)
class Tuned:
    """:func:`tune`'s result: the best job, program and film found, and what the loop did."""

    job: object
    program: object
    film: np.ndarray
    tuning: Tuning


def _interior_mean(film: np.ndarray, weights: np.ndarray, interior: np.ndarray) -> float:
    return float(np.average(film[interior], weights=weights[interior]))


def calibrate(
    job,
    grid,
    film: np.ndarray,
    interior: np.ndarray,
    replanner: Replanner,
    speed_cap: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Calibrated:
    """The mean inside the margin brought to the job's target (:attr:`Job.film_target_um`).

    Args:
        job: the job (its spec or target thickness, spray and limits).
        grid: the film's surface grid.
        film: (P,) the film [µm] of ``job``'s program.
        interior: (P,) bool, the points inside the edge margin.
        replanner: re-plans the program at ``job.paint_speed`` and computes its film.
        speed_cap: the TCP speed cap the program carries, for a re-plan.

    Returns:
        The job with the calibrated build rate (or speed), the re-planned program when the
        speed changed, and the film.
    """
    target = job.film_target_um
    mean = _interior_mean(film, grid.weights, interior)
    if not job.flow_given:  # the film is linear in the build rate: exact
        scale = target / mean
        spray = dataclasses.replace(job.spray, build_rate_um_s=job.spray.build_rate_um_s * scale)
        return Calibrated(dataclasses.replace(job, spray=spray), None, film * scale)
    program = None
    for _ in range(3):  # the film goes as 1 / speed: re-plan at the corrected speed
        if abs(mean / target - 1.0) <= 0.01:
            break
        speed = min(job.limits.speed, job.paint_limits.speed * mean / target)
        if speed == job.paint_limits.speed:
            break  # at the speed cap: the flow is too high for it
        job = dataclasses.replace(job, paint_speed=speed)
        program = replanner.program(job, speed_cap)
        film = replanner.film(job, program)
        mean = _interior_mean(film, grid.weights, interior)
    return Calibrated(job, program, film)


def speed_cap_from_film(job, program, grid, film: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """A TCP speed cap along the program path that moves the film toward the target.

    See the module docstring. The cap is ``limits.speed`` away from the gun-on samples.
    """
    tr, path = program.trajectory, program.program_path.path
    on = np.flatnonzero(program.gun > 0)
    top = job.limits.speed
    s_on = tr.s[on]
    pos, rot = path.pose(np.clip(s_on, 0.0, path.length))
    aim = pos + job.brush.standoff * rot.as_matrix()[:, :, 2]
    tree = cKDTree(grid.points)
    near = tree.query_ball_point(aim, r=0.5 * job.brush.pitch)
    w = grid.weights
    ratio = np.ones(len(on))
    for i, idx in enumerate(near):
        if len(idx) >= 3:
            ratio[i] = float(np.average(film[idx], weights=w[idx])) / job.spec.thickness_um
    # the fan's depth, in samples along the stroke
    step = float(np.median(np.diff(s_on))) if len(s_on) > 1 else 1.0
    size = max(1, int(round(float(job.spray.fan_depth) / max(step, 1e-9))))
    desired = uniform_filter1d(tr.v[on] * np.clip(ratio, 0.5, 2.0), size, mode="nearest")
    desired = np.clip(desired, 0.25 * top, top)
    # samples with the gun off keep the full speed (the turns, the approach)
    off = np.setdiff1d(np.arange(len(tr.s)), on)
    s_all = np.concatenate([s_on, tr.s[off]])
    v_all = np.concatenate([desired, np.full(len(off), top)])
    order = np.argsort(s_all, kind="stable")
    s_all, v_all = s_all[order], v_all[order]
    keep = np.concatenate([[True], np.diff(s_all) > 0])
    s_all, v_all = s_all[keep], v_all[keep]

    def cap(s: np.ndarray) -> np.ndarray:
        return np.interp(s, s_all, v_all, left=top, right=top)

    return cap


def tune(job, grid, interior, program, film, replanner: Replanner, rounds: int = ROUNDS) -> Tuned:
    """Rounds of :func:`speed_cap_from_film`, each kept only if the share in band grew.

    Args:
        job: the calibrated job.
        grid: the film's surface grid.
        interior: (P,) bool, the points inside the edge margin (what :func:`calibrate` uses).
        program: its program.
        film: (P,) its film [µm].
        replanner: re-plans a program with a speed cap, computes its film and its figures.
        rounds: rounds at most.

    Returns:
        The best job, program and film found, and what the loop did.
    """
    best = replanner.spec(job, film)
    shares = [best.spec_share]
    accepted = 0
    for _ in range(rounds):
        if best.spec_met:
            break
        cap = speed_cap_from_film(job, program, grid, film)
        trial = replanner.program(job, cap)
        cal = calibrate(job, grid, replanner.film(job, trial), interior, replanner, cap)
        trial_job, trial_film = cal.job, cal.film
        trial = cal.program or trial  # a given flow: re-planned at the calibrated speed
        fig = replanner.spec(trial_job, trial_film)
        shares.append(fig.spec_share)
        if fig.spec_share <= best.spec_share:
            break
        job, program, film, best = trial_job, trial, trial_film, fig
        accepted += 1
    return Tuned(job, program, film, Tuning(tuple(shares), accepted))
