"""What the turn planner did to a raster's turns: the record :mod:`.turns` returns.

:class:`TurnPlan` is kept with the program (:attr:`.program.Program.turns`) so that the
summary and the JSON say what changed off the part; it sits below :mod:`.program` and
:mod:`.turns`, which both read it.

May import: the rooms below painting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TurnPlan"]


@dataclass(frozen=True)
class TurnPlan:
    """What :func:`.turns.plan_turns` did to each turn.

    Attributes:
        sigma: (n_strokes - 1,) smallest singular value along each turn as kept [-] (``nan``
            where the IK did not get there).
        rotation_deg: (n_strokes - 1,) the angle of the candidate kept [deg] (0: the
            raster's own turn).
        lift_m: (n_strokes - 1,) how far the middle of each turn was moved back from the
            part [m] (0: where the raster laid it).
        run_in_m: how far the run-in before the first stroke was moved from the part [m].
        run_out_m: the same for the run-out after the last stroke [m].
    """

    sigma: np.ndarray
    rotation_deg: np.ndarray
    lift_m: np.ndarray
    run_in_m: float = 0.0
    run_out_m: float = 0.0

    def moved(self) -> str | None:
        """One line on what was re-planned, or ``None`` when the raster's turns were kept."""
        parts = []
        n = len(self.rotation_deg)
        turned = self.rotation_deg > 0.0
        lifted = self.lift_m > 0.0
        if turned.any():
            top = float(self.rotation_deg.max())
            parts.append(f"{int(turned.sum())} of {n} turns turned (up to {top:.0f} deg)")
        if lifted.any():
            top = float(self.lift_m.max())
            parts.append(f"{int(lifted.sum())} of {n} turns moved off the part (up to {top:.2f} m)")
        for name, lift in (("run-in", self.run_in_m), ("run-out", self.run_out_m)):
            if lift > 0.0:
                parts.append(f"the {name} moved off the part {lift:.2f} m")
        return "; ".join(parts) if parts else None

    def to_dict(self) -> dict[str, object]:
        """JSON-ready: each turn's rotation [deg] and lift [m], the run-in's and run-out's."""
        return {
            "rotation_deg": [float(x) for x in self.rotation_deg],
            "lift_m": [float(x) for x in self.lift_m],
            "run_in_m": float(self.run_in_m),
            "run_out_m": float(self.run_out_m),
        }
