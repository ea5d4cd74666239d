"""Assertions that know the maths: quaternions up to sign, angles up to whole turns."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def assert_same_rotation(actual: ArrayLike, expected: ArrayLike, atol: float) -> None:
    """Unit quaternions (…, 4) that are the same rotation: q and −q are equal.

    Compares |q·q̂| with 1, so ``atol`` bounds 1 − |cos(θ/2)| of the rotation θ between them
    (θ ≈ 2·sqrt(2·atol) for small angles).
    """
    a, e = np.asarray(actual, dtype=np.float64), np.asarray(expected, dtype=np.float64)
    assert a.shape == e.shape, (a.shape, e.shape)
    np.testing.assert_allclose(np.linalg.norm(a, axis=-1), 1.0, atol=1e-9,
                               err_msg="not unit quaternions")
    np.testing.assert_allclose(np.abs(np.sum(a * e, axis=-1)), 1.0, atol=atol)


def assert_same_angle(actual: ArrayLike, expected: ArrayLike, atol: float) -> None:
    """Angles (radians) equal modulo 2π: the wrapped difference is within ``atol``."""
    diff = np.asarray(actual, dtype=np.float64) - np.asarray(expected, dtype=np.float64)
    wrapped = np.angle(np.exp(1j * diff))  # independent of pipeline.domain.angles
    np.testing.assert_allclose(wrapped, 0.0, atol=atol)
