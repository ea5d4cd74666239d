"""The planner's constants in one frozen config, checked when it is made.

:class:`PlannerConfig`'s defaults are the values the planner is tested with; each setting's
allowed range is in :data:`PLANNER_RANGES` (a value outside it is a
:class:`~pipeline.errors.ConfigError` naming the setting).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from pipeline.config import Range
from pipeline.errors import ConfigError

#: The allowed range of every :class:`PlannerConfig` setting. Stretch limits from 1 (none)
#: to 100; the velocity margin in (0, 1] (1: the data-sheet limit itself); the profile grid
#: from 64 to 16,384 intervals (its arrays stay below a few MB); the arm-angle smoothing at
#: most a quarter of the movement; fractions in [0, 1]; margins and floors ≥ 0 and bounded.
PLANNER_RANGES: dict[str, Range] = {
    "max_stretch_factor": Range(1, 100),
    "max_stretch_factor_mtpe": Range(1, 100),
    "velocity_margin": Range(0, 1, lo_open=True),
    "retime_attempts": Range(1, 20),
    "profile_intervals": Range(64, 16384),
    "arm_angle_smoothing": Range(0, 0.25, lo_open=True),
    "max_joint_step_rad": Range(0, np.pi, lo_open=True),
    "phi_active_fraction": Range(0, 1),
    "phi_active_floor_radps": Range(0, 100),
    "default_min_segment_s": Range(0, 10),
    "mtpe_selection_samples": Range(1, 1024),
    "mtpe_accept_margin": Range(1, 10),
    "feasible_margin_rad": Range(0, np.deg2rad(10.0)),
}

#: Knots the arm-angle smoothing kernel spans on each side at least
#: (``arm_angle_smoothing × profile_intervals``), so that the smoothed ψ is smooth between
#: the profile's knots too.
MIN_SMOOTHING_KNOTS = 16

_INTEGER_SETTINGS = ("retime_attempts", "profile_intervals", "mtpe_selection_samples")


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
    velocity_margin
        Fraction of each joint's data-sheet speed limit the plan may use: the finite
        differences of consecutive samples stay within ``velocity_margin × q̇_max``
        (docs/method.md §Planner, "Safety").
    retime_attempts
        Samplings at the rate at most (the first, and re-samplings after a sampled finite
        difference came out above its bound) before the plan is refused. The stretch is
        decided on the continuous profile, so the first sampling is within the bounds in
        practice.
    profile_intervals
        Intervals of the fixed progress grid τ = t/T ∈ [0, 1] on which the continuous joint
        path is evaluated and the stretch decided (independent of the sample rate).
    arm_angle_smoothing
        Half-width of the arm-angle smoothing kernel, as a fraction of the movement
        (progress units): where ψ is moved into the joint-limit feasible set (HMP) or rides
        a limit (MTPE), the corners of the moved ψ are rounded over ± this much, so that the
        joints have bounded accelerations. At least ``MIN_SMOOTHING_KNOTS`` profile
        intervals.
    max_joint_step_rad
        Largest joint step between consecutive points of the progress grid before the IK is
        called discontinuous (a singularity on the path).
    phi_active_fraction, phi_active_floor_radps
        Φ counts as active above this fraction of its peak speed and above this floor
        (rad/s), as the analysis labels it.
    default_min_segment_s
        The analysis' shortest segment (s) when the model's provenance does not give it.
    mtpe_selection_samples
        Intervals of the progress subsample on which the MTPE planner compares the global
        configurations.
    mtpe_accept_margin
        The MTPE planner takes the first global configuration (in its ranking) whose
        stretch for the joint limits is at most ``max_stretch_factor_mtpe /
        mtpe_accept_margin``.
    feasible_margin_rad
        Arm-angle distance kept from the feasible set's boundary (a joint limit): a wanted ψ
        closer to a boundary than this, or beyond it, is moved to this distance inside
        (:func:`pipeline.planner.ik.project_to_feasible_arm_angle`, continuous in the wanted
        ψ). Small, so that a static posture the robot cannot hold is moved no further than
        needed; it also holds the smoothed ψ inside the limits.

    Raises
    ------
    ConfigError
        A setting outside :data:`PLANNER_RANGES` (or not a number), or a smoothing kernel
        narrower than ``MIN_SMOOTHING_KNOTS`` profile intervals.
    """

    max_stretch_factor: float = 4.0
    max_stretch_factor_mtpe: float = 12.0
    velocity_margin: float = 0.95
    retime_attempts: int = 3
    profile_intervals: int = 1024
    arm_angle_smoothing: float = 0.03
    max_joint_step_rad: float = 0.2
    phi_active_fraction: float = 0.05
    phi_active_floor_radps: float = 0.05
    default_min_segment_s: float = 0.05
    mtpe_selection_samples: int = 16
    mtpe_accept_margin: float = 1.05
    feasible_margin_rad: float = float(np.deg2rad(0.25))

    def __post_init__(self) -> None:
        """Check every setting against :data:`PLANNER_RANGES`; one error lists each problem."""
        problems = []
        for f in fields(self):
            value = getattr(self, f.name)
            rule = PLANNER_RANGES[f.name]
            integer = f.name in _INTEGER_SETTINGS
            number = (isinstance(value, int | float | np.integer | np.floating)
                      and not isinstance(value, bool))
            if not number or (integer and float(value) != math.floor(float(value))):
                kind = "an integer" if integer else "a number"
                problems.append(f"PlannerConfig.{f.name} must be {kind}, got {value!r}")
            elif not rule.contains(float(value)):
                problems.append(f"PlannerConfig.{f.name} must be {rule.rule()}, got {value!r}")
        if not problems and (self.arm_angle_smoothing * self.profile_intervals
                             < MIN_SMOOTHING_KNOTS):
            problems.append(
                f"PlannerConfig.arm_angle_smoothing × profile_intervals must be at least "
                f"{MIN_SMOOTHING_KNOTS}, got {self.arm_angle_smoothing} × "
                f"{self.profile_intervals}")
        if problems:
            raise ConfigError("; ".join(problems))


#: The default :attr:`PlannerConfig.feasible_margin_rad` (rad).
FEASIBLE_MARGIN_RAD = PlannerConfig().feasible_margin_rad
