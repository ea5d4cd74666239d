"""``compute_arm_frames``: its defaults and the ``[swivel]`` thresholds it passes on
(docs/method.md §Swivel conditioning).

Closed forms for the planted arm of :func:`tests.kinematics.test_arm_frames._arm` (SW of
length 0.5 m, E at ``radius`` from SW's midpoint): elbow flexion = 2·atan(radius / 0.25 m);
SW tilt = the angle planted between SW and the vertical.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.kinematics.arm_frames import compute_arm_frames
from tests.kinematics.test_arm_frames import DT, UP, _arm

N = 60


def _frame(arm: dict[str, np.ndarray], **kwargs: object) -> pd.DataFrame:
    return compute_arm_frames(arm["shoulder"], arm["elbow"], arm["wrist"], arm["fingertip"],
                              arm["wrist_rotation"], frame_time_s=DT, up=UP, cutoff_hz=6.0,
                              order=4, **kwargs)  # type: ignore[arg-type]


def _tilted_sw(tilt_deg: float) -> np.ndarray:
    """SW of 0.5 m pointing down and forward, ``tilt_deg`` off the vertical, (N, 3)."""
    a = np.radians(tilt_deg)
    return np.tile([0.0, -0.5 * np.cos(a), 0.5 * np.sin(a)], (N, 1))


def test_trial_id_defaults_to_the_empty_string():
    frame = _frame(_arm(N))
    assert list(frame["trial_id"].cat.categories) == [""]
    assert (frame["trial_id"] == "").all()


def test_default_thresholds_leave_a_nearly_straight_arm_conditioned():
    """E 1 mm off SW: flexion 2·atan(0.001/0.25) = 0.46°, > 0, so Φ is defined on every
    frame under the default thresholds (0°); a 1° threshold would leave them all out."""
    arm = _arm(N, radius=np.full(N, 0.001))
    assert np.degrees(2 * np.arctan(0.001 / 0.25)) == pytest.approx(0.458, abs=1e-3)
    assert _frame(arm)["phi_conditioned"].all()
    assert not _frame(arm, min_elbow_flexion_deg=1.0)["phi_conditioned"].any()


def test_default_thresholds_leave_a_nearly_vertical_sw_conditioned():
    """SW 0.5° off the vertical: conditioned under the default thresholds (0°), not under
    a 1° minimum tilt."""
    arm = _arm(N, sw=_tilted_sw(0.5))
    assert _frame(arm)["phi_conditioned"].all()
    assert not _frame(arm, min_sw_tilt_deg=1.0)["phi_conditioned"].any()


@pytest.mark.parametrize(("min_sw_tilt_deg", "conditioned"), [(5.0, True), (15.0, False)])
def test_min_sw_tilt_is_passed_on(min_sw_tilt_deg, conditioned):
    """SW 10° off the vertical, the elbow bent (radius 0.12 m: flexion 51°): conditioned
    under a 5° minimum tilt, nowhere under 15° (and then no Φ speed)."""
    frame = _frame(_arm(N, sw=_tilted_sw(10.0)), min_sw_tilt_deg=min_sw_tilt_deg,
                   min_elbow_flexion_deg=15.0)
    assert (frame["phi_conditioned"] == conditioned).all()
    assert frame["phi_speed_radps"].notna().all() == conditioned
