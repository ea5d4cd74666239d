"""Data-quality checks of an arm (pipeline.kinematics.quality) on arms of known lengths."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.config import QualityConfig
from pipeline.kinematics.quality import quality_checks, suspect_reason

#: the [quality] defaults, as the keyword numbers quality_checks takes
LIMITS = {k: v for k, v in vars(QualityConfig()).items() if k != "include_suspect"}

N = 200


def _arm(upper_m: float = 0.30, fore_m: float = 0.25, hand_m: float = 0.18,
         wobble_m: float = 0.0) -> tuple[np.ndarray, ...]:
    """A vertical-plane arm swinging about the shoulder; segment lengths as given.

    ``wobble_m`` adds a sinusoidal change of the forearm length (a solver glitch).
    """
    t = np.linspace(0.0, 2.0 * np.pi, N)
    s = np.zeros((N, 3))
    a = 0.3 * np.sin(t)
    e = np.stack([upper_m * np.sin(a), np.zeros(N), -upper_m * np.cos(a)], axis=1)
    fore = fore_m + wobble_m * np.sin(3 * t)
    w = e + np.stack([fore, np.zeros(N), np.zeros(N)], axis=1)
    f = w + np.array([hand_m, 0.0, 0.0])
    return s, e, w, f


def _checks(*arm: np.ndarray, **kwargs):
    s, e, w, f = arm
    base = dict(**LIMITS, interpolated=np.zeros(N, dtype=bool),
                long_gaps=0,
                other_wrist=w + np.array([0.0, 0.35, 0.0]))
    base.update(kwargs)
    return {c.check: c for c in quality_checks(s, e, w, f, **base)}


def test_a_plausible_arm_passes_every_check_with_its_lengths() -> None:
    checks = _checks(*_arm())
    assert all(c.passed for c in checks.values())
    assert checks["upper_arm_m"].value == pytest.approx(0.30, abs=1e-12)
    assert checks["forearm_m"].value == pytest.approx(0.25, abs=1e-12)
    assert checks["hand_m"].value == pytest.approx(0.18, abs=1e-12)
    assert checks["forearm_ratio"].value == pytest.approx(0.25 / 0.30, abs=1e-12)
    assert checks["hand_separation_m"].value == pytest.approx(0.35, abs=1e-12)
    assert checks["upper_arm_spread"].value == pytest.approx(0.0, abs=1e-9)
    assert suspect_reason(list(checks.values())) is None


def test_a_right_hand_that_is_the_left_hand_fails_ratio_and_separation() -> None:
    """The Motive case: RHand a copy of LHand, forearm 0.55 m on a 0.25 m upper arm."""
    s, e, w, f = _arm(upper_m=0.25, fore_m=0.55)
    checks = _checks(s, e, w, f, other_wrist=w.copy())
    assert not checks["forearm_m"].passed  # 0.55 > 0.40
    assert not checks["forearm_ratio"].passed  # 2.2 > 1.5
    assert checks["forearm_ratio"].value == pytest.approx(0.55 / 0.25)
    assert not checks["hand_separation_m"].passed and checks["hand_separation_m"].value == 0
    reason = suspect_reason(list(checks.values()))
    assert reason is not None and "forearm_ratio 2.2 outside [0.5, 1.5]" in reason


def test_a_forearm_changing_length_fails_the_spread_check() -> None:
    """±0.05 m on 0.25 m: (p99 − p1)/median ≈ 0.1/0.25 = 0.4 > 0.25."""
    checks = _checks(*_arm(wobble_m=0.05))
    spread = checks["forearm_spread"]
    assert not spread.passed
    assert spread.value == pytest.approx(0.4, abs=0.01)
    assert checks["upper_arm_spread"].passed


def test_interpolated_share_gap_and_hand_checks() -> None:
    interpolated = np.zeros(N, dtype=bool)
    interpolated[:30] = True  # 15 % of the frames
    checks = _checks(*_arm(), interpolated=interpolated, long_gaps=1)
    assert checks["interpolated_share"].value == pytest.approx(0.15)
    assert not checks["interpolated_share"].passed and not checks["long_gaps"].passed
    s, e, w, _ = _arm()
    no_tip = {c.check for c in quality_checks(s, e, w, None, **LIMITS,
                                              interpolated=np.zeros(N, dtype=bool),
                                              long_gaps=0)}
    assert "hand_m" not in no_tip and "hand_separation_m" not in no_tip


def test_swivel_conditioning_is_recorded_but_not_a_reason_to_suspect() -> None:
    conditioned = np.ones(N, dtype=bool)
    conditioned[: N // 2] = False
    checks = _checks(*_arm(), phi_conditioned=conditioned, max_ill_share=0.2)
    assert checks["phi_ill_share"].value == pytest.approx(0.5)
    assert not checks["phi_ill_share"].passed
    assert suspect_reason(list(checks.values())) is None
