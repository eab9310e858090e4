"""The painting job end to end: a job in, a planned program and the film it lays down out.

:func:`paint` is the second job of the product beside :func:`sprayplan.plan`: strokes over the
part (:mod:`.strokes`), joined by U-turns (:mod:`.raster`), the whole program planned (:mod:`.program`), and, when asked, the
film (:mod:`.film`) computed from what the robot does: forward kinematics of the output
joints gives the gun's pose at every output sample, the ``gun`` column says when paint
leaves it. The same :func:`trajectory_film` serves any trajectory file (``sprayplan film``).

The reference beside the film is the *ideal gun*: the same program path, run at exactly the
set speed everywhere, the gun on over the same spans. The difference between the two is the
timing's effect alone; the ideal gun's own non-uniformity is the path's pattern (the pitch,
the overlap, the edges).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..kinematics.robot import Robot
from .film import FilmFigures, SprayPattern, deposit, film_figures
from .job import Job
from .part import SurfaceGrid
from .program import Program, ProgramPath, plan_program
from .raster import join_strokes
from .strokes import part_strokes

__all__ = [
    "Film",
    "PaintResult",
    "paint",
    "gun_poses",
    "film_grid",
    "trajectory_film",
    "ideal_film",
    "film_for_job",
]

Progress = Callable[[str, float], None]


@dataclass(frozen=True, eq=False)
class Film:
    """The film over a part.

    Attributes:
        grid: the surface points it is evaluated at (inside the edge margin).
        film_um: (P,) film thickness of the trajectory [µm].
        figures: its figures.
        ideal_um: (P,) film of the ideal constant-speed gun on the same path [µm] (``None``
            when there is no path to run it on, e.g. a bare trajectory file).
        ideal: the ideal gun's figures, or ``None``.
    """

    grid: SurfaceGrid
    film_um: np.ndarray
    figures: FilmFigures
    ideal_um: np.ndarray | None = None
    ideal: FilmFigures | None = None

    def table(self) -> str:
        """Film figures beside the ideal gun's, as a plain-text table."""
        f, i = self.figures, self.ideal
        rows = [
            ("mean [um]", f.mean_um, None if i is None else i.mean_um, ".2f"),
            ("standard deviation [um]", f.std_um, None if i is None else i.std_um, ".2f"),
            ("coefficient of variation", f.cv, None if i is None else i.cv, ".4f"),
            ("min / max [um]", None, None, ""),
            (
                "area within +-10 % of mean [%]",
                100 * f.within_10pct,
                None if i is None else 100 * i.within_10pct,
                ".1f",
            ),
        ]
        head = f"{'film (inside the edge margin)':<32}{'trajectory':>12}"
        head += f"{'ideal gun':>12}" if i is not None else ""
        lines = [head]
        for label, a, b, fmt in rows:
            if label.startswith("min"):
                a_txt = f"{f.min_um:.1f} / {f.max_um:.1f}"
                b_txt = "" if i is None else f"{i.min_um:.1f} / {i.max_um:.1f}"
            else:
                a_txt = format(a, fmt)
                b_txt = "" if b is None else format(b, fmt)
            lines.append(f"{label:<32}{a_txt:>12}{b_txt:>12}")
        lines.append(f"({len(self.grid)} surface points, {self.grid.area:.3f} m^2)")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, float]:
        """The ``--json`` film keys (and ``ideal_*`` for the reference)."""
        out = dict(self.figures.to_dict())
        if self.ideal is not None:
            out.update({f"ideal_{k}": v for k, v in self.ideal.to_dict().items()})
        return out


@dataclass(frozen=True, eq=False)
class PaintResult:
    """A planned job: the program, and its film when computed.

    Attributes:
        job: the job.
        program: the planned program.
        film: the film, or ``None`` if not computed.
    """

    job: Job
    program: Program
    film: Film | None = None

    def to_dict(self) -> dict[str, object]:
        """The ``--json`` document: program figures, then film figures."""
        doc = {"job": self.job.name, "robot": self.job.robot.name}
        doc.update(self.program.summary().to_dict())
        if self.film is not None:
            doc.update(self.film.to_dict())
        return doc


def gun_poses(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gun tip, axis and fan direction at each joint sample, by forward kinematics.

    Args:
        robot: the robot, its TCP frame at the gun tip.
        q: (M, n) joint positions.

    Returns:
        ``(tip, axis, fan)``, each (M, 3): the TCP position [m], its z axis (the gun axis,
        toward the surface) and its x axis (the fan's long axis).
    """
    model, data, fid = robot.model, robot.new_data(), robot.tcp_frame_id
    tip = np.empty((len(q), 3))
    rot = np.empty((len(q), 3, 3))
    for k, qk in enumerate(np.asarray(q, dtype=float)):
        pin.forwardKinematics(model, data, qk)
        M = pin.updateFramePlacement(model, data, fid)
        tip[k], rot[k] = M.translation, M.rotation
    return tip, rot[:, :, 2], rot[:, :, 0]


def film_grid(job: Job) -> SurfaceGrid:
    """The job's surface points for film figures: ``film.spacing`` apart, inside the margin."""
    margin = job.brush.fan_width / 2 if job.film.margin is None else job.film.margin
    return job.part.surface_grid(job.film.spacing, margin)


def trajectory_film(
    robot: Robot,
    q: np.ndarray,
    gun: np.ndarray,
    dt: float,
    spray: SprayPattern,
    grid: SurfaceGrid,
    progress: Callable[[int, int], None] | None = None,
) -> np.ndarray:
    """Film [µm] that joint samples ``q`` (M, n) with gun state ``gun`` (M,) lay on ``grid``."""
    tip, axis, fan = gun_poses(robot, q)
    return deposit(
        spray,
        tip,
        axis,
        fan,
        np.asarray(gun, dtype=bool),
        dt,
        grid.points,
        grid.normals,
        progress,
    )


def ideal_film(
    program_path: ProgramPath, speed: float, dt: float, spray: SprayPattern, grid: SurfaceGrid
) -> np.ndarray:
    """Film [µm] of the ideal gun: the program path at exactly the set speed, same spans.

    Args:
        program_path: the program's Cartesian part and its spray spans.
        speed: the set speed [m/s].
        dt: sample period [s].
        spray: the spray pattern.
        grid: where the film is evaluated.
    """
    path, spans = program_path.path, program_path.spray_spans
    s = np.arange(spans[0, 0], spans[-1, 1] + speed * dt, speed * dt)
    s = s[s <= path.length]
    pos, rot = path.pose(s)
    mats = rot.as_matrix()
    on = program_path.gun_on(s)
    return deposit(spray, pos, mats[:, :, 2], mats[:, :, 0], on, dt, grid.points, grid.normals)


def paint(job: Job, progress: Progress | None = None, *, with_film: bool = True) -> PaintResult:
    """Plan a paint job and, by default, the film it lays down.

    Args:
        job: from :func:`~sprayplan.painting.job.load_job`.
        progress: optional callback ``progress(stage, fraction_done)``.
        with_film: compute the film and its ideal-gun reference.

    Returns:
        The program (every limit checked on its output) and its film.

    Raises:
        ScenarioError: the strokes cannot be laid over the part.
        IKError: a program point cannot be reached.
        PlanningError: the limits cannot all be met.
    """
    # The chain, one stage per module: part -> strokes -> raster -> program -> film.
    if progress is not None:
        progress("tool path", 0.0)
    strokes = part_strokes(job.part, job.brush, job.raster)  # .strokes: planners per part
    raster = join_strokes(strokes, job.brush)  # .raster: U-turns, one pose sequence
    program = plan_program(  # .program: approach, the look-ahead, retract, gun events
        job.robot,
        raster,
        job.limits,
        job.settings,
        home_q=job.home_q,
        seed_q=job.seed_q if job.seed_q is not None else job.home_q,
        approach=job.approach,
        gun=job.gun,
        progress=progress,
    )
    if not with_film:
        return PaintResult(job, program)
    grid = film_grid(job)  # .part: the surface points the film is computed on

    def film_progress(done: int, total: int) -> None:
        if progress is not None:
            progress("film", done / max(total, 1))

    tr = program.trajectory
    film = trajectory_film(job.robot, tr.q, program.gun, tr.dt, job.spray, grid, film_progress)
    ideal = ideal_film(program.program_path, job.limits.speed, tr.dt, job.spray, grid)
    weights = grid.weights
    return PaintResult(
        job,
        program,
        Film(grid, film, film_figures(film, weights), ideal, film_figures(ideal, weights)),
    )


def film_for_job(job: Job, q: np.ndarray, gun: np.ndarray, dt: float) -> Film:
    """The film of a trajectory (``q``, ``gun``, ``dt``) over the job's part, no reference."""
    grid = film_grid(job)
    film = trajectory_film(job.robot, q, gun, dt, job.spray, grid)
    return Film(grid, film, film_figures(film, grid.weights))
