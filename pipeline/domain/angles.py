"""Angles on the circle (radians)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def wrap_angle(angle_rad: ArrayLike) -> NDArray[np.float64]:
    """The angle wrapped to (−π, π] (rad), any shape.

    ``arg(exp(i·angle))``, with −π (the argument's other end) mapped to π. Within
    (−π, π] the result is the input to within one ulp (the complex exponential rounds), so
    wrapping twice gives the result of wrapping once to within one ulp.

    Parameters
    ----------
    angle_rad
        Angles (rad); NaN stays NaN.

    Returns
    -------
    ndarray
        float64, the shape of ``angle_rad`` (0-d for a scalar).
    """
    wrapped = np.angle(np.exp(1j * np.asarray(angle_rad)))
    return np.asarray(np.where(wrapped == -np.pi, np.pi, wrapped), dtype=np.float64)
