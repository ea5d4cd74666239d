"""The planner's constants in one frozen config.

:class:`PlannerConfig`'s defaults are the values the planner is tested with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class PlannerConfig:
    """Tuning constants of :func:`pipeline.planner.plan_motion` (units in the names).

    Attributes
    ----------
    max_stretch_factor
        Largest uniform time stretch of the HMP plan accepted before it is refused.
    max_stretch_factor_mtpe
        The same for the MTPE baseline, whose least-energy arm angle can swing fast where
        the energy is nearly flat in ψ (a slower baseline is still a valid comparison).
    retime_attempts
        Samplings of the path at most (the first and the re-timings after a joint-speed
        violation) before the plan is refused.
    retime_overshoot
        Headroom on a re-timing: a path whose fastest joint runs at r > 1 times its limit is
        stretched by r·overshoot. A uniform stretch by s divides the joint speeds of the same
        path by s, so s = r would just reach the limit; rounding T to whole samples and
        the finite-difference speeds can leave that a little above it, and 3 % headroom
        makes one re-timing enough in practice.
    max_joint_step_rad
        Largest joint step between consecutive samples before the IK is called
        discontinuous (a singularity on the path).
    phi_active_fraction, phi_active_floor_radps
        Φ counts as active above this fraction of its peak speed and above this floor
        (rad/s), as the analysis labels it.
    default_min_segment_s
        The analysis' shortest segment (s) when the model's provenance does not give it.
    mtpe_selection_samples
        Path samples on which the MTPE planner compares the global configurations.
    mtpe_accept_margin
        The MTPE planner takes the first global configuration (in its ranking) whose joint
        speed ratio is at most ``max_stretch_factor_mtpe / mtpe_accept_margin``, i.e. one
        the re-timing can still bring within the limits.
    feasible_margin_rad
        Arm-angle distance kept from the feasible set's boundary (a joint limit): a wanted ψ
        closer to a boundary than this, or beyond it, is moved to this distance inside
        (:func:`pipeline.planner.ik.project_to_feasible_arm_angle`, continuous in the wanted
        ψ). Small, so that a static posture the robot cannot hold is moved no further than
        needed.
    """

    max_stretch_factor: float = 4.0
    max_stretch_factor_mtpe: float = 12.0
    retime_attempts: int = 6
    retime_overshoot: float = 1.03
    max_joint_step_rad: float = 0.2
    phi_active_fraction: float = 0.05
    phi_active_floor_radps: float = 0.05
    default_min_segment_s: float = 0.05
    mtpe_selection_samples: int = 16
    mtpe_accept_margin: float = 1.05
    feasible_margin_rad: float = float(np.deg2rad(0.25))


#: The default :attr:`PlannerConfig.feasible_margin_rad` (rad).
FEASIBLE_MARGIN_RAD = PlannerConfig().feasible_margin_rad
