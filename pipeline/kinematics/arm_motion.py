"""An arm moving over time (human or robot) and the trunk frame it is judged in.

:class:`ArmMotion` is what the evaluation compares and the reports draw: the shoulder S,
elbow E, wrist W and fingertip/flange F positions, the hand orientation O and the swivel
angle Φ (paper eq. 1) over time, with the body or mounting frame (:class:`TrunkFrame`) the
RULA angles are measured in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TrunkFrame:
    """The body (or robot mounting) frame the RULA angles are measured in.

    Parameters
    ----------
    up
        Up direction, shape (3,); the robot's "down" is its negative.
    forward
        Forward direction, shape (3,); made horizontal (⟂ up) and unit length.
    midline_offset_m
        Distance of the body midline to the left of the shoulder S (humans: half the
        shoulder breadth). The robot, scored as a right arm, uses the same default.
    """

    up: tuple[float, float, float]
    forward: tuple[float, float, float]
    midline_offset_m: float = 0.18

    def axes(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Unit ``up``, ``forward`` (horizontal) and ``left`` = up × forward, each (3,)."""
        up = np.asarray(self.up, dtype=np.float64)
        up = up / np.linalg.norm(up)
        fwd = np.asarray(self.forward, dtype=np.float64)
        fwd = fwd - (fwd @ up) * up
        norm = np.linalg.norm(fwd)
        if norm < 1e-9:
            raise ValueError(f"forward {self.forward} is parallel to up {self.up}")
        fwd = fwd / norm
        return up, fwd, np.cross(up, fwd)


@dataclass(frozen=True)
class ArmMotion:
    """An arm moving over time: the inputs RULA and the comparison need.

    Parameters
    ----------
    t_s
        Time, (N,) s.
    s, e, w, f
        Shoulder, elbow, wrist, fingertip/flange, (N, 3) m.
    o_wxyz
        Hand/flange orientation, (N, 4) unit quaternions.
    phi_rad
        Swivel angle Φ (paper eq. 1), (N,) rad.
    trunk
        Body or mounting frame for RULA.
    q_rad
        Robot joint angles, (N, 7) rad; None for a human arm.
    extra
        Labels carried along (trial id, task, participant).
    """

    t_s: FloatArray
    s: FloatArray
    e: FloatArray
    w: FloatArray
    f: FloatArray
    o_wxyz: FloatArray
    phi_rad: FloatArray
    trunk: TrunkFrame
    q_rad: FloatArray | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def window(self, t0_s: float, t1_s: float) -> ArmMotion:
        """The frames with t0 ≤ t ≤ t1 (a small tolerance for rounding)."""
        keep = (self.t_s >= t0_s - 1e-9) & (self.t_s <= t1_s + 1e-9)
        return ArmMotion(self.t_s[keep], self.s[keep], self.e[keep], self.w[keep],
                         self.f[keep], self.o_wxyz[keep], self.phi_rad[keep], self.trunk,
                         None if self.q_rad is None else self.q_rad[keep], self.extra)
