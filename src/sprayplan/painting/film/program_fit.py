"""The spray model fitted to film readings on a painted part: a raster test panel, or a job.

A shop paints a part with a program planned by sprayplan (its trajectory CSV), then reads the
dry film with a gauge at points of the part (``x, y, z, thickness_um``, in the robot's base
frame). :func:`fit_program` finds the gun whose film, simulated for that very program at the
readings' points (:func:`~.deposition.deposit`, forward kinematics of the written joints,
the gun switched by the CSV's ``gun`` column), best matches the readings: the fan width and
``beta_width`` by robust least squares (SciPy, soft L1, weighted by the gauge's noise), the
build rate in closed form for each (the film is linear in it). ``fan_depth`` keeps its
default (a third of the width) and ``beta_depth`` the job's, which a raster's overlapping
strokes do not tell apart from the width.

May import: :mod:`sprayplan.painting.settings`, :mod:`sprayplan.painting.part`,
:mod:`.deposition`, :mod:`.calibration` and the rooms below painting.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree

from ...errors import ScenarioError
from ..settings import SprayPattern
from .calibration import MIN_READINGS, Estimate, gauge_sigma_um
from .deposition import deposit, gun_poses

__all__ = ["Readings", "ProgramFit", "read_readings", "fit_program"]

_COLUMNS = ("x", "y", "z", "thickness_um")


@dataclass(frozen=True, eq=False)
class Readings:
    """Gauge readings at points of a painted part.

    Attributes:
        points: (N, 3) where each reading was taken, in the robot's base frame [m].
        thickness_um: (N,) the dry film there [µm], >= 0.
        source: the file they came from, for messages.
    """

    points: np.ndarray
    thickness_um: np.ndarray
    source: str = "readings"

    def __len__(self) -> int:
        return len(self.thickness_um)


def read_readings(path: str | os.PathLike[str]) -> Readings:
    """Read ``x, y, z, thickness_um`` (metres, µm; a header line naming them) from a CSV.

    Raises:
        ScenarioError: the file is missing, a column is missing, a value is not a finite
            number, a thickness is negative, or there are fewer than the 7 readings a fit
            needs; the message names the file, the line and the column.
    """
    source = Path(path)
    try:
        lines = source.read_text().splitlines()
    except OSError as exc:
        raise ScenarioError(str(source), None, f"cannot be read ({exc.strerror})") from None
    rows = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.startswith("#")]
    if not rows:
        raise ScenarioError(str(source), None, "holds no readings")
    header = [c.strip() for c in rows[0][1].split(",")]
    missing = [c for c in _COLUMNS if c not in header]
    if missing:
        raise ScenarioError(
            str(source), header, f"needs the columns {', '.join(_COLUMNS)}; missing {missing[0]}"
        )
    idx = [header.index(c) for c in _COLUMNS]
    values = []
    for line, text in rows[1:]:
        cells = [c.strip() for c in text.split(",")]
        row = []
        for k, col in zip(idx, _COLUMNS, strict=True):
            try:
                x = float(cells[k])
            except (IndexError, ValueError):
                x = math.nan
            if not math.isfinite(x):
                raise ScenarioError(
                    f"{source.name}:{line}", cells[k] if k < len(cells) else None,
                    f"column {col} must be a finite number",
                )  # fmt: skip
            if col == "thickness_um" and x < 0:
                raise ScenarioError(f"{source.name}:{line}", x, "a thickness must be >= 0 [µm]")
            row.append(x)
        values.append(row)
    if len(values) < MIN_READINGS:
        raise ScenarioError(
            str(source), len(values), f"has {len(values)} readings; a fit needs {MIN_READINGS}"
        )
    data = np.array(values)
    return Readings(data[:, :3], data[:, 3], source.name)


@dataclass(frozen=True, eq=False)
class ProgramFit:
    """The gun fitted to readings on a part painted by one program.

    Attributes:
        pattern: the fitted gun.
        fan_width: 2a [m]; beta_width: β1 (each with its 1-sigma uncertainty from the fit's
            covariance); build_rate_um_s: f_max [µm/s] (its uncertainty with the shape held
            at the fit).
        rms_um: the residual's root mean square [µm]; rms_share: over the readings' mean.
        model_um: (N,) the fitted gun's film at the readings [µm].
        readings: the readings.
    """

    pattern: SprayPattern
    fan_width: Estimate
    beta_width: Estimate
    build_rate_um_s: Estimate
    rms_um: float
    rms_share: float
    model_um: np.ndarray
    readings: Readings

    def table(self) -> str:
        """The fitted values with their uncertainty, and the residual, as plain text."""
        r = self.readings
        return "\n".join(
            [
                f"spray model fitted to {r.source}: {len(r)} readings on the painted part",
                f"{'parameter':<32}{'value':>10}  +- 1 sigma",
                f"{'fan_width [mm]':<32}{1e3 * self.fan_width.value:>10.2f}"
                f"{1e3 * self.fan_width.sigma:>12.2f}",
                f"{'beta_width':<32}{self.beta_width.value:>10.3f}{self.beta_width.sigma:>12.3f}",
                f"{'build_rate_um_s [um/s]':<32}{self.build_rate_um_s.value:>10.1f}"
                f"{self.build_rate_um_s.sigma:>12.2f}",
                f"residual RMS {self.rms_um:.3f} um ({100 * self.rms_share:.2f} % of the "
                f"readings' mean {float(np.mean(r.thickness_um)):.2f} um)",
            ]
        )

    def brush_yaml(self, source: str = "") -> str:
        """A ``brush:`` block for a job file, with a comment saying where it came from."""
        p = self.pattern
        src = source or self.readings.source
        return (
            "\n".join(
                [
                    f"# fitted by sprayplan calibrate --program from {src}: {len(self.readings)} "
                    f"readings, residual {100 * self.rms_share:.1f} % of their mean",
                    "brush:",
                    f"  fan_width:       {p.fan_width:<12.6g}# m, +- {self.fan_width.sigma:.2g}",
                    f"  fan_depth:       {float(p.fan_depth):<12.6g}# m, the default fan_width / 3",
                    f"  beta_width:      {p.beta_width:<12.6g}# +- {self.beta_width.sigma:.2g}",
                    f"  beta_depth:      {p.beta_depth:<12.6g}# the job's (not measured)",
                    f"  build_rate_um_s: {p.build_rate_um_s:<12.6g}# um/s, "
                    f"+- {self.build_rate_um_s.sigma:.2g}",
                    f"  standoff:        {p.standoff:<12.6g}# m, as painted",
                ]
            )
            + "\n"
        )


def _normals_at(part, points: np.ndarray, spacing: float = 0.005) -> tuple[np.ndarray, float]:
    """The part's outward normals at ``points`` (its nearest surface point's).

    Also returns how far the farthest reading lies from the part's surface points [m].
    """
    grid = part.surface_grid(spacing, 0.0)
    dist, k = cKDTree(grid.points).query(points)
    return grid.normals[k], float(dist.max())


def fit_program(
    readings: Readings,
    job,
    q: np.ndarray,
    gun: np.ndarray,
    dt: float,
) -> ProgramFit:
    """Fit the fan width, ``beta_width`` and the build rate to readings on a painted part.

    Args:
        readings: where the film was read, and what it read.
        job: the job the program was planned for (its robot, part and starting gun).
        q: (M, n) the program's joints [rad], as written (a trajectory CSV).
        gun: (M,) bool, where paint left the gun.
        dt: the program's sample period [s].

    Returns:
        The fitted gun and how well its simulated film matches the readings.

    Raises:
        ScenarioError: a reading lies more than half the fan width off the part's surface
            (another frame, or millimetres), or the program never switches the gun on.
    """
    gun = np.asarray(gun, dtype=bool)
    if not gun.any():
        raise ScenarioError("gun", 0, "the program never switches the gun on: nothing to fit")
    start: SprayPattern = job.spray
    normals, off = _normals_at(job.part, readings.points)
    if off > 0.5 * start.fan_width:
        raise ScenarioError(
            readings.source, off,
            f"a reading lies {1e3 * off:.0f} mm off the part's surface: give x, y, z in "
            "metres, in the robot's base frame",
        )  # fmt: skip
    tip, axis, fan = gun_poses(job.robot, q)
    t = readings.thickness_um
    sigma = gauge_sigma_um(t)

    def unit_film(p: np.ndarray) -> np.ndarray:
        pattern = dataclasses.replace(
            start, fan_width=float(np.exp(p[0])), fan_depth=None, beta_width=float(p[1]),
            build_rate_um_s=1.0,
        )  # fmt: skip
        return deposit(pattern, tip, axis, fan, gun, dt, readings.points, normals)

    def rate_for(f: np.ndarray) -> float:  # weighted least squares of t = rate * f
        w = 1.0 / sigma**2
        den = float(np.sum(w * f * f))
        return float(np.sum(w * f * t)) / den if den > 0 else 0.0

    def residual(p: np.ndarray) -> np.ndarray:
        f = unit_film(p)
        return (rate_for(f) * f - t) / sigma

    p0 = np.array([math.log(start.fan_width), start.beta_width])
    lo, hi = [math.log(0.005), 1.0], [math.log(2.0), 12.0]
    fit = least_squares(residual, p0, bounds=(lo, hi), loss="soft_l1", x_scale=[0.1, 0.3])
    f = unit_film(fit.x)
    rate = rate_for(f)
    model = rate * f
    # uncertainties: the Jacobian of the weighted residual, scaled by its variance
    dof = max(len(t) - 3, 1)
    s2 = float(np.sum(((model - t) / sigma) ** 2)) / dof
    try:
        cov = np.linalg.inv(fit.jac.T @ fit.jac) * s2
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.nan)
    width = float(np.exp(fit.x[0]))
    sig_w = width * math.sqrt(max(cov[0, 0], 0.0))
    sig_b = math.sqrt(max(cov[1, 1], 0.0))
    w = 1.0 / sigma**2
    sig_rate = math.sqrt(s2 / max(float(np.sum(w * f * f)), 1e-300))
    pattern = dataclasses.replace(
        start, fan_width=width, fan_depth=None, beta_width=float(fit.x[1]), build_rate_um_s=rate
    )
    rms = float(np.sqrt(np.mean((model - t) ** 2)))
    mean = float(np.mean(t))
    return ProgramFit(
        pattern=pattern,
        fan_width=Estimate(width, sig_w),
        beta_width=Estimate(float(fit.x[1]), sig_b),
        build_rate_um_s=Estimate(rate, sig_rate),
        rms_um=rms,
        rms_share=rms / mean if mean > 0 else math.nan,
        model_um=model,
        readings=readings,
    )
