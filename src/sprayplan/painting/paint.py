"""The painting job end to end: a job in, a planned program and the film it lays down out.

:func:`paint` is the second job of the product beside :func:`sprayplan.plan`: strokes over the
part (:mod:`.strokes`), joined by U-turns (:mod:`.raster`), the whole program planned
(:mod:`.program`), and, when asked, the film (:mod:`.film`) computed from what the robot
does: forward kinematics of the output joints gives the gun's pose at every output sample,
the ``gun`` column says when paint leaves it. The same :func:`trajectory_film` serves any
trajectory file (``sprayplan film``).

The reference beside the film is the *ideal gun*: the same program path, run at exactly the
set speed everywhere, the gun on over the same spans. The difference between the two is the
timing's effect alone; the ideal gun's own non-uniformity is the path's pattern (the pitch,
the overlap, the edges).

The film is computed over the whole part, edges included (:func:`film_grid`). The classic
figures (``film_mean_um``, ``film_cv``, ``film_within_10pct``, ...) are taken inside the edge
margin (``film.margin``, by default half the fan width from the outline); the spec figures
(:mod:`.spec`: ``spec_share``, ``film_p05_um``, ...) over the whole part, and
``edge_spec_share`` over the band within half the fan width of the outline.

With a spec the film is what the program is planned for (:func:`paint`): the pitch and
the outer strokes come from the fan's profile (:func:`~.pitch.plan_layout`, at job load),
the TCP speed along each stroke from the surface's curvature, so that the footprint moves at
one speed (:mod:`.surface_speed`), and the film's mean inside the margin is calibrated on the
part itself, which the plane's closed form misses on a curved part: the gun's build rate is
scaled to the thickness (the film is linear in it), or, when the job fixes the flow, the
painting speed is re-planned (the film goes as one over the speed) until the mean is within
1 %. A job with a target thickness (``brush.target_thickness_um``) and no spec has its build
rate calibrated on the part the same way (nothing else of the spec's planning).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import AcceptanceError
from ..kinematics.robot import Robot
from . import directions
from .directions import ToolPath, check_coverage
from .film.deposition import FilmFigures, deposit, film_figures, gun_poses
from .film.spec import SpecFigures, boundary_distance, spec_figures, spec_shortfall_message
from .film.tuning import Tuning, calibrate, tune
from .job import Job
from .motion.clearance import check_home, collision_model
from .motion.program import Program, ProgramPath, paint_past, plan_program
from .motion.surface_speed import SurfaceSpeed
from .motion.turns import plan_turns
from .part.kinds import SurfaceGrid
from .settings import Direction, SprayPattern
from .toolpath.raster import RasterPath
from .toolpath.strokes import across_extent

__all__ = [
    "Film",
    "PaintResult",
    "paint",
    "gun_poses",
    "film_grid",
    "trajectory_film",
    "ideal_film",
    "film_for_job",
    "make_film",
    "film_regions",
    "check_spec",
]

Progress = Callable[[str, float], None]

#: How a spec's program sets the TCP speed along the strokes from the surface.
SURFACE_SPEED = SurfaceSpeed()


@dataclass(frozen=True, eq=False)
class Film:
    """The film over a part.

    Attributes:
        grid: the surface points it is evaluated at: the whole part.
        film_um: (P,) film thickness of the trajectory [µm].
        figures: its figures inside the edge margin (``interior``).
        ideal_um: (P,) film of the ideal constant-speed gun on the same path [µm] (``None``
            when there is no path to run it on, e.g. a bare trajectory file).
        ideal: the ideal gun's figures inside the margin, or ``None``.
        interior: (P,) bool, the points inside the edge margin; ``None``: all.
        edge: (P,) bool, the points within half the fan width of the outline; ``None``: none.
        spec: the spec figures over the whole part, or ``None`` without a spec.
        ideal_spec: the ideal gun's spec figures, or ``None``.
    """

    grid: SurfaceGrid
    film_um: np.ndarray
    figures: FilmFigures
    ideal_um: np.ndarray | None = None
    ideal: FilmFigures | None = None
    interior: np.ndarray | None = None
    edge: np.ndarray | None = None
    spec: SpecFigures | None = None
    ideal_spec: SpecFigures | None = None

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
        inside = len(self.grid) if self.interior is None else int(self.interior.sum())
        area = self.grid.area if self.interior is None else self.grid.weights[self.interior].sum()
        lines.append(f"({inside} surface points, {area:.3f} m^2)")
        if self.spec is not None:
            s, i_s = self.spec, self.ideal_spec
            lines.append("")
            lines.append(
                f"{'film over the whole part':<32}{'trajectory':>12}"
                + (f"{'ideal gun':>12}" if i_s is not None else "")
            )
            for label, key, fmt in (
                ("share in the spec's band [%]", "spec_share", "pct"),
                ("  in the edge band [%]", "edge_spec_share", "pct"),
                ("p05 / p95 [um]", None, ""),
                ("mean [um]", "mean_um", ".2f"),
            ):
                cells = []
                for fig in (s, i_s):
                    if fig is None:
                        continue
                    if key is None:
                        cells.append(f"{fig.film_p05_um:.1f} / {fig.film_p95_um:.1f}")
                    elif fmt == "pct":
                        cells.append(f"{100 * getattr(fig, key):.1f}")
                    else:
                        cells.append(format(getattr(fig, key), fmt))
                lines.append(f"{label:<32}" + "".join(f"{c:>12}" for c in cells))
            lines.append(f"({len(self.grid)} surface points, {self.grid.area:.3f} m^2)")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, float]:
        """The ``--json`` film keys (and ``ideal_*`` for the reference)."""
        out = dict(self.figures.to_dict())
        if self.ideal is not None:
            out.update({f"ideal_{k}": v for k, v in self.ideal.to_dict().items()})
        if self.spec is not None:
            out.update(self.spec.to_dict())
        if self.ideal_spec is not None:
            out.update({f"ideal_{k}": v for k, v in self.ideal_spec.to_dict().items()})
        return out


@dataclass(frozen=True, eq=False)
class PaintResult:
    """A planned job: the program, and its film when computed.

    Attributes:
        job: the job as planned: its spray's build rate and its paint speed are those the
            program was planned and its film computed with (calibrated on the part when the
            job has a spec or a target thickness).
        program: the planned program.
        film: the film, or ``None`` if not computed.
        transfer: share of the paint leaving the gun that lands on the part (``None``
            without the film).
        tool_path: the raster direction chosen (and those tried) and the coverage.
        tuning: what the film loop did (a spec only).
    """

    job: Job
    program: Program
    film: Film | None = None
    transfer: float | None = None
    tool_path: ToolPath | None = None
    tuning: Tuning | None = None

    def to_dict(self) -> dict[str, object]:
        """The ``--json`` document: program figures, the gun's settings, film figures."""
        doc: dict[str, object] = {"job": self.job.name, "robot": self.job.robot.name}
        doc.update(self.program.summary().to_dict())
        doc["paint_speed_m_s"] = self.job.paint_limits.speed
        doc["build_rate_um_s"] = self.job.spray.build_rate_um_s
        doc["overlap"] = self.job.brush.overlap
        if self.job.layout is not None:
            doc["ripple_cv"] = self.job.layout.ripple_cv
        if self.job.raster.edge_offset is not None:
            doc["edge_offset_m"] = self.job.raster.edge_offset
        doc["gun_extend_m"] = self.job.gun.extend
        if self.program.surface_speed is not None:
            doc["surface_speed_min"] = float(self.program.surface_speed.factor.min())
        if self.transfer is not None:
            doc["transfer_efficiency"] = self.transfer
        if self.tool_path is not None:
            doc.update(self.tool_path.to_dict())
        if self.tuning is not None:
            doc["film_loop_shares"] = list(self.tuning.shares)
            doc["film_loop_rounds_kept"] = self.tuning.accepted
        if self.film is not None:
            doc.update(self.film.to_dict())
        return doc

    def unacceptable(self) -> AcceptanceError | None:
        """The first criterion the job accepts it by that the program misses, or ``None``.

        In order: the clearance in the cell (:meth:`Program.check_clearance`), the film spec
        (:func:`check_spec`), the coverage of the part (:func:`~.toolpath.check_coverage`).
        Every command that writes a program refuses it on this, like a broken limit.
        """
        checks = [self.program.check_clearance, lambda: check_spec(self)]
        if self.tool_path is not None:
            checks.append(lambda: check_coverage(self.tool_path))
        for check in checks:
            try:
                check()
            except AcceptanceError as exc:
                return exc
        return None

    def settings_table(self) -> str:
        """What the planner chose for the film: pitch, outer strokes, speed, build rate."""
        job, lines = self.job, []
        lay = job.layout
        if lay is not None:
            how = "chosen from the fan's profile"
            lines.append(
                f"overlap {job.brush.overlap:.3f} ({how}: pitch {lay.pitch_m * 1000:.1f} mm, "
                f"ripple CV {lay.ripple_cv:.4f}, {lay.n_strokes} strokes)"
            )
            if lay.edge_offset is not None:
                lines.append(lay.edge_text)
        if job.gun.extend > 0:
            line = (
                f"paint {job.gun.extend * 1000:.1f} mm past the outline at both ends of every "
                "stroke (so that the outline gets its film)"
            )
            raster = None if self.tool_path is None else self.tool_path.path
            if raster is not None and max(raster.slants.max(), raster.reaches.max()) > 0:
                most = float(paint_past(job.gun, raster).max())
                line += (
                    f", up to {most * 1000:.1f} mm where the outline is slanted or round "
                    "(as far as the fan still meets the part)"
                )
            lines.append(line)
        flow = "given" if job.flow_given else "set on the gun's flow controller"
        margin = ""
        if job.controller is not None and job.controller.margin > 0:
            margin = f"; {100 * job.controller.margin:g} % under the limits: controller.margin"
        lines.append(
            f"paint speed {job.paint_limits.speed:.4g} m/s, build rate "
            f"{job.spray.build_rate_um_s:.4g} um/s ({flow}{margin})"
        )
        profile = self.program.surface_speed
        if profile is not None and profile.factor.min() < 0.999:  # it slows the gun somewhere
            lines.append(
                f"TCP speed along the strokes set from the surface: the footprint at "
                f"{profile.ratio.min():.3f}-{profile.ratio.max():.3f} of the TCP speed, held at "
                f"{profile.reference:.3f} by a TCP speed down to "
                f"{100 * profile.factor.min():.1f} % of the paint speed"
            )
        if self.transfer is not None:
            lines.append(f"transfer to the part {100 * self.transfer:.1f} % of the paint sprayed")
        spec, film = job.spec, self.film
        if self.tuning is not None and len(self.tuning.shares) > 1:
            shares = " -> ".join(f"{100 * s:.1f}" for s in self.tuning.shares)
            lines.append(
                f"film in the loop: share in band {shares} % (speed along the strokes from the "
                f"film; {self.tuning.accepted} round(s) kept)"
            )
        if spec is not None and film is not None and film.spec is not None:
            met = "met" if film.spec.spec_met else "NOT met"
            lines.append(
                f"spec {spec.thickness_um:g} um +-{100 * spec.tolerance:g} % on "
                f"{100 * spec.coverage:g} % of the part: {met} "
                f"({100 * film.spec.spec_share:.1f} % in the band)"
            )
        return "\n".join(lines)


def film_grid(job: Job) -> SurfaceGrid:
    """The job's surface points for the film: ``film.spacing`` apart over the whole part."""
    return job.part.surface_grid(job.film.spacing, 0.0)


def film_regions(job: Job, grid: SurfaceGrid) -> tuple[np.ndarray, np.ndarray]:
    """``(interior, edge)``: the grid's points inside the edge margin, and near the outline.

    Both (P,) bool: inside ``film.margin`` (half the fan width by default) of the outline, all
    of them where the margin leaves none; within half the fan width of the outline.
    """
    dist = boundary_distance(job.part, grid, job.film.spacing)
    margin = job.brush.fan_width / 2 if job.film.margin is None else job.film.margin
    interior = dist >= margin
    if not interior.any():
        interior = np.ones(len(grid), dtype=bool)
    return interior, dist < job.brush.fan_width / 2


def make_film(
    job: Job, grid: SurfaceGrid, film_um: np.ndarray, ideal_um=None, regions=None
) -> Film:
    """The film over the job's grid with its figures: inside the margin, and for the spec.

    Args:
        job: the job (its part, fan width, ``film.margin`` and spec).
        grid: from :func:`film_grid`.
        film_um: (P,) the trajectory's film [µm].
        ideal_um: (P,) the ideal gun's film [µm], or ``None``.
        regions: :func:`film_regions` of the grid, when known already.
    """
    interior, edge = film_regions(job, grid) if regions is None else regions
    w = grid.weights

    def figures(f):
        return None if f is None else film_figures(f[interior], w[interior])

    def spec(f):
        if f is None or job.spec is None:
            return None
        return spec_figures(f, w, edge, job.spec)

    return Film(
        grid,
        film_um,
        figures(film_um),
        ideal_um,
        figures(ideal_um),
        interior,
        edge,
        spec(film_um),
        spec(ideal_um),
    )


def check_spec(result: PaintResult) -> None:
    """Raise :class:`AcceptanceError` (exit 3) when the film misses the job's spec.

    The message says what was reached and what limits it, in one line.
    """
    film, spec = result.film, result.job.spec
    if film is None or spec is None or film.spec is None or film.spec.spec_met:
        return
    message = spec_shortfall_message(film.spec, spec)
    job = result.job
    extent = across_extent(job.part, job.raster)
    if job.brush.fan_width > extent:
        message += (
            f"; the fan ({job.brush.fan_width:g} m) is wider than the part across the strokes "
            f"({extent:.3g} m)"
        )
    raise AcceptanceError("spec", film.spec.spec_share, spec.coverage, message)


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

    The chain, one stage after another, typed values between them (each stage's module in
    brackets)::

        for each raster direction to try (.directions)  # the direction loop
            strokes over the part (.toolpath.strokes), joined by U-turns (.toolpath.raster)
            the program (ProgramPlanner: .motion.turns, .motion.program, .motion.clearance)
        the tool path chosen (.directions.choose)
        the film (.film.deposition) over the part's surface points (.part)
        calibrated on the part, then the speed corrected from the film (.film.tuning, with
            one Replanner for the loop's re-plans)
        the ideal gun's film, the figures (.film.spec)

    Args:
        job: from :func:`~sprayplan.painting.job.load_job`.
        progress: optional callback ``progress(stage, fraction_done)``.
        with_film: compute the film and its ideal-gun reference (and, for a spec or a
            target thickness, calibrate the build rate or the speed on the part).

    Returns:
        The program (every limit checked on its output), its film, and the job as planned.

    Raises:
        ScenarioError: the strokes cannot be laid over the part.
        IKError: a program point cannot be reached.
        PlanningError: the limits cannot all be met.
    """
    if progress is not None:
        progress("tool path", 0.0)
    planner = ProgramPlanner(progress)
    part = job.part if job.surfaces is None else job.surfaces
    auto = job.raster.direction is Direction.AUTO
    tried = []
    for raster in directions.to_try(part, job.raster):
        tried.append(directions.try_raster(part, job.brush, raster, planner, job))
        if not auto and tried[-1].program is not None:
            break  # an explicit direction that plans: the others are not needed
    tool_path = directions.choose(tried, auto, job.coverage)
    program = tool_path.program
    if not with_film:
        return PaintResult(job, program, tool_path=tool_path)
    grid = film_grid(job)  # .part: the surface points the film is computed on
    regions = film_regions(job, grid)
    loop = Replanner(tool_path.path, grid, regions, planner, progress)
    film = loop.film(job, program)  # .film: the deposition model
    tuning = None
    if job.film_target_um is not None:  # .film.tuning: calibrated on the part itself
        cal = calibrate(job, grid, film, regions[0], loop)
        job, program, film = cal.job, cal.program or program, cal.film
        if job.spec is not None:  # the film in the loop: the speed from the film
            tuned = tune(job, grid, regions[0], program, film, loop)
            job, program, film, tuning = tuned.job, tuned.program, tuned.film, tuned.tuning
    tr = program.trajectory
    ideal = ideal_film(program.program_path, job.paint_limits.speed, tr.dt, job.spray, grid)
    sprayed = job.spray.total_flux * float(np.count_nonzero(program.gun)) * tr.dt
    transfer = float(film @ grid.weights) / sprayed if sprayed > 0 else None
    return PaintResult(
        job, program, make_film(job, grid, film, ideal, regions), transfer, tool_path, tuning
    )


@dataclass(frozen=True, eq=False)
class ProgramPlanner:
    """The program stage: the whole program of a job over a raster, checked in its cell.

    ``planner(job, raster, speed_cap=None)``. With a spec, the TCP speed along the strokes is
    set from the surface (:mod:`.motion.surface_speed`) unless ``speed_cap`` is given: the
    film's cap (:mod:`.film.tuning`) is measured on a program that had it, and carries it.

    Attributes:
        progress: optional callback ``progress(stage, fraction_done)``.
    """

    progress: Progress | None = None

    def __call__(self, job: Job, raster: RasterPath, speed_cap=None) -> Program:
        """The program of ``job`` over ``raster``."""
        cm = collision_model(job)  # .motion.clearance: the robot, the part and the cell
        if cm is not None:
            check_home(job, cm)
        seed = job.seed_q if job.seed_q is not None else job.home_q
        # .motion.turns: the gun's orientation off the part chosen for the wrist, along the IK
        raster, turns = plan_turns(
            job.robot, raster, job.gun, job.approach, job.robot.home if seed is None else seed,
            job.settings.ik, cm,
        )  # fmt: skip
        program = plan_program(
            job.robot,
            raster,
            job.paint_limits,
            job.settings,
            home_q=job.home_q,
            seed_q=seed,
            approach=job.approach,
            gun=job.gun,
            progress=self.progress,
            collision=cm,
            speed_cap=speed_cap,
            surface_speed=SURFACE_SPEED if job.spec is not None and speed_cap is None else None,
        )
        return dataclasses.replace(program, turns=turns)


@dataclass(frozen=True, eq=False)
class Replanner:
    """The program and film stages again, for the film loop: one raster, one surface grid.

    What :mod:`.film.tuning` asks of the pipeline (:class:`~.film.tuning.Replanner`).

    Attributes:
        raster: the chosen tool path's strokes.
        grid: the film's surface points.
        regions: (interior, edge) masks of the grid (:func:`film_regions`).
        planner: the program stage.
        progress: optional callback ``progress(stage, fraction_done)``.
    """

    raster: RasterPath
    grid: SurfaceGrid
    regions: tuple[np.ndarray, np.ndarray | None]
    planner: ProgramPlanner
    progress: Progress | None = None

    def program(self, job: Job, speed_cap=None) -> Program:
        """The program of ``job`` over the raster (``speed_cap`` along the path, if any)."""
        return self.planner(job, self.raster, speed_cap)

    def film(self, job: Job, program: Program) -> np.ndarray:
        """(P,) the film [µm] ``program`` lays on the grid with ``job``'s spray."""
        tr = program.trajectory

        def film_progress(done: int, total: int) -> None:
            if self.progress is not None:
                self.progress("film", done / max(total, 1))

        return trajectory_film(
            job.robot, tr.q, program.gun, tr.dt, job.spray, self.grid, film_progress
        )

    def spec(self, job: Job, film: np.ndarray) -> SpecFigures | None:
        """The spec's figures of ``film`` over the whole part."""
        return make_film(job, self.grid, film, regions=self.regions).spec


def film_for_job(job: Job, q: np.ndarray, gun: np.ndarray, dt: float) -> Film:
    """The film of a trajectory (``q``, ``gun``, ``dt``) over the job's part, no reference."""
    grid = film_grid(job)
    return make_film(job, grid, trajectory_film(job.robot, q, gun, dt, job.spray, grid))
