"""Swivel angle Φ of the arm triangle S–E–W about the shoulder–wrist line, and where it is defined.

docs/method.md §Swivel angle, §Swivel conditioning.
"""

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
    if unwrap and phi.ndim == 1:
        phi = unwrap_finite(phi)
    return np.asarray(phi, dtype=np.float64)


def unwrap_finite(phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Φ (rad, (N,)) unwrapped over its finite frames (NaN frames skipped), in place.

    The unwrapping of :func:`swivel_angle`; returns ``phi``.
    """
    if phi.size > 1:
        finite = np.isfinite(phi)
        phi[finite] = np.unwrap(phi[finite])
    return phi


def swivel_conditioning(s: ArrayLike, e: ArrayLike, w: ArrayLike, up: ArrayLike
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Elbow flexion and shoulder–wrist tilt (deg): how well Φ (paper eq. 1) is defined.

    Φ is the angle of the arm plane S–E–W about SW. It is undefined for a straight arm (no
    plane) and its reference r_ref (−up projected on the plane ⟂ SW) is undefined for a
    vertical SW; near either, Φ and dΦ/dt change fast for small movements of the points
    (docs/method.md §Swivel conditioning).

    Parameters
    ----------
    s, e, w
        Shoulder, elbow and wrist positions, shape (N, 3) or (3,), any length unit.
    up
        Up direction, shape (3,) or (N, 3) (need not be unit length).

    Returns
    -------
    elbow_flexion_deg, sw_tilt_deg
        Shape (N,) (0-d for single poses). Elbow flexion = 180° − the angle at E between
        ES and EW, in [0, 180] (0: straight arm). SW tilt = the angle between the line SW
        and the vertical line, in [0, 90] (0: SW vertical, up or down; 90: horizontal).
        NaN where a segment has zero length (flexion: S = E or E = W; tilt: S = W) or an
        input is not finite.
    """
    s_, e_, w_, up_ = (np.asarray(x, dtype=np.float64) for x in (s, e, w, up))
    upper, fore, sw = e_ - s_, w_ - e_, w_ - s_
    # the angle between S→E and E→W is 180° minus the angle at E; atan2 of |a × b| and a·b
    # is accurate near 0° and 180°, where arccos of the cosine is not
    flexion = np.arctan2(np.linalg.norm(np.cross(upper, fore), axis=-1),
                         np.sum(upper * fore, axis=-1))
    degenerate = (np.linalg.norm(upper, axis=-1) == 0) | (np.linalg.norm(fore, axis=-1) == 0)
    flexion = np.where(degenerate, np.nan, flexion)
    up_b = np.broadcast_to(up_, sw.shape)
    tilt = np.arctan2(np.linalg.norm(np.cross(sw, up_b), axis=-1),
                      np.abs(np.sum(sw * up_b, axis=-1)))
    tilt = np.where((np.linalg.norm(sw, axis=-1) == 0)
                    | (np.linalg.norm(up_b, axis=-1) == 0), np.nan, tilt)
    return (np.asarray(np.degrees(flexion), dtype=np.float64),
            np.asarray(np.degrees(tilt), dtype=np.float64))


def phi_conditioned_from_angles(elbow_flexion_deg: ArrayLike, sw_tilt_deg: ArrayLike, *,
                                min_elbow_flexion_deg: float, min_sw_tilt_deg: float
                                ) -> NDArray[np.bool_]:
    """The conditioning rule on the angles of :func:`swivel_conditioning` (deg).

    True where the elbow flexion is at least ``min_elbow_flexion_deg`` and the SW tilt at
    least ``min_sw_tilt_deg``, both positive (with zero thresholds only an exactly straight
    arm or vertical SW is ill-conditioned); False where either is NaN.
    """
    flexion = np.asarray(elbow_flexion_deg, dtype=np.float64)
    tilt = np.asarray(sw_tilt_deg, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        ok = ((flexion >= min_elbow_flexion_deg) & (tilt >= min_sw_tilt_deg)
              & (flexion > 0) & (tilt > 0))
    return np.asarray(ok, dtype=np.bool_)


def phi_conditioned(s: ArrayLike, e: ArrayLike, w: ArrayLike, up: ArrayLike, *,
                    min_elbow_flexion_deg: float, min_sw_tilt_deg: float
                    ) -> NDArray[np.bool_]:
    """Whether Φ (paper eq. 1) is well defined on each frame (``[swivel]``).

    :func:`phi_conditioned_from_angles` of :func:`swivel_conditioning` (docs/method.md
    §Swivel conditioning): the elbow bent by at least ``min_elbow_flexion_deg`` and SW at
    least ``min_sw_tilt_deg`` off vertical.

    Parameters
    ----------
    s, e, w
        Shoulder, elbow and wrist positions, shape (N, 3) or (3,).
    up
        Up direction, shape (3,) or (N, 3).
    min_elbow_flexion_deg, min_sw_tilt_deg
        Thresholds (deg).

    Returns
    -------
    ndarray
        Bool, shape (N,) (0-d for single poses).
    """
    flexion, tilt = swivel_conditioning(s, e, w, up)
    return phi_conditioned_from_angles(flexion, tilt,
                                       min_elbow_flexion_deg=min_elbow_flexion_deg,
                                       min_sw_tilt_deg=min_sw_tilt_deg)
