"""Swivel angle Φ of the arm triangle S–E–W about the shoulder–wrist line."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

_AXES = {"x": 0, "y": 1, "z": 2}


def up_vector(up_axis: str) -> NDArray[np.float64]:
    """Unit vector of an up-axis label such as ``"+y"``, ``"-z"`` or ``"z"``."""
    label = up_axis.strip().lower()
    sign = -1.0 if label.startswith("-") else 1.0
    axis = label.lstrip("+-")
    if axis not in _AXES:
        raise ValueError(f"up axis must be one of +x, +y, +z, -x, -y, -z; got {up_axis!r}")
    v = np.zeros(3)
    v[_AXES[axis]] = sign
    return v


def swivel_angle(
    s: ArrayLike, e: ArrayLike, w: ArrayLike, up: ArrayLike, *, unwrap: bool = True
) -> NDArray[np.float64]:
    """Swivel angle Φ (rad) of the elbow about the shoulder–wrist axis.

    u = (W − S)/|W − S|; r_ref = −up projected on the plane ⟂ u; r_E = the unit vector from
    the elbow's foot C on SW to E; Φ = atan2((r_ref × r_E)·u, r_ref·r_E). Φ = 0 when the
    elbow is as low as it can be; positive Φ turns the elbow counter-clockwise seen from the
    wrist looking back at the shoulder (right-hand rule about u).

    Parameters
    ----------
    s, e, w
        Shoulder, elbow and wrist positions, shape (N, 3) or (3,), any length unit.
    up
        Up direction, shape (3,) (need not be unit length).
    unwrap
        Unwrap over the frame axis so that Φ is continuous in time.

    Returns
    -------
    ndarray
        Φ in radians, shape (N,) (or a 0-d array for single poses). NaN where the arm is
        straight (E on SW) or SW is vertical (no reference direction).
    """
    s_, e_, w_ = (np.asarray(x, dtype=np.float64) for x in (s, e, w))
    up_ = np.asarray(up, dtype=np.float64)
    up_ = up_ / np.linalg.norm(up_)
    sw = w_ - s_
    u = sw / np.linalg.norm(sw, axis=-1, keepdims=True)
    down = -up_
    r_ref = down - np.sum(down * u, axis=-1, keepdims=True) * u
    se = e_ - s_
    r_e = se - np.sum(se * u, axis=-1, keepdims=True) * u
    with np.errstate(invalid="ignore", divide="ignore"):
        r_ref = r_ref / np.linalg.norm(r_ref, axis=-1, keepdims=True)
        r_e = r_e / np.linalg.norm(r_e, axis=-1, keepdims=True)
    sin = np.sum(np.cross(r_ref, r_e) * u, axis=-1)
    cos = np.sum(r_ref * r_e, axis=-1)
    phi = np.arctan2(sin, cos)
    if unwrap and phi.ndim == 1 and phi.size > 1:
        finite = np.isfinite(phi)
        phi[finite] = np.unwrap(phi[finite])
    return np.asarray(phi, dtype=np.float64)
