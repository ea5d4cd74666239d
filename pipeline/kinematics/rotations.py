"""Rotations of BVH joints and hand orientation quaternions (NumPy, vectorised over frames).

Conventions (stated once, used everywhere): rotation matrices act on column vectors
(active rotations); a joint's local-to-parent rotation is the product of its rotation
channels in the order they are listed, each about the joint's *current* (intrinsic) axis,
so ``Zrotation Xrotation Yrotation`` gives ``R = Rz(z) @ Rx(x) @ Ry(y)``; quaternions are
``w, x, y, z``, unit length, and made sign-continuous over time (``q`` and ``-q`` are the
same rotation).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def matrix_from_axis_angle(axis: str, angles_rad: FloatArray) -> FloatArray:
    """Elementary rotations about ``axis`` (``"X"``, ``"Y"`` or ``"Z"``), (N,) -> (N, 3, 3)."""
    theta = np.asarray(angles_rad, dtype=np.float64)
    c, s = np.cos(theta), np.sin(theta)
    i = _AXIS_INDEX[axis.upper()]
    j, k = (i + 1) % 3, (i + 2) % 3
    m = np.zeros((theta.shape[0], 3, 3))
    m[:, i, i] = 1.0
    m[:, j, j] = c
    m[:, k, k] = c
    m[:, j, k] = -s
    m[:, k, j] = s
    return m


def matrix_from_intrinsic_euler(axes: str, angles_deg: FloatArray) -> FloatArray:
    """Rotation matrices from intrinsic Euler angles in BVH channel order.

    Written out with NumPy (``scipy.spatial.transform.Rotation.from_euler`` with an
    upper-case sequence gives the same matrices, as the tests check, but is several times
    slower for the per-joint arrays of a whole recording).

    Parameters
    ----------
    axes
        Rotation channel axes in file order, e.g. ``"ZXY"``; any number of letters (an
        empty string gives identities).
    angles_deg
        Angles in degrees, shape (N, len(axes)).

    Returns
    -------
    ndarray
        Shape (N, 3, 3): ``R = R_a1(θ1) @ R_a2(θ2) @ R_a3(θ3)``.
    """
    angles = np.radians(np.asarray(angles_deg, dtype=np.float64))
    n = angles.shape[0]
    if not axes:
        return np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    result = matrix_from_axis_angle(axes[0], angles[:, 0])
    for col, axis in enumerate(axes[1:], start=1):
        result = np.matmul(result, matrix_from_axis_angle(axis, angles[:, col]))
    return result


def quaternion_from_matrix(matrices: FloatArray) -> FloatArray:
    """Unit quaternions ``w, x, y, z`` of rotation matrices, shape (N, 3, 3) -> (N, 4)."""
    xyzw = Rotation.from_matrix(np.asarray(matrices, dtype=np.float64)).as_quat()
    return np.asarray(np.roll(np.atleast_2d(xyzw), 1, axis=-1), dtype=np.float64)


def matrix_from_quaternion(q_wxyz: FloatArray) -> FloatArray:
    """Rotation matrices of quaternions ``w, x, y, z`` (normalised first), (N, 4) -> (N, 3, 3)."""
    q = np.atleast_2d(np.asarray(q_wxyz, dtype=np.float64))
    return np.asarray(Rotation.from_quat(np.roll(q, -1, axis=-1)).as_matrix(), dtype=np.float64)


def make_sign_continuous(q_wxyz: FloatArray) -> FloatArray:
    """Flip quaternion signs so that consecutive quaternions have a non-negative dot product.

    The first quaternion is kept as given (its sign is then made ``w >= 0``); each later one
    takes the sign that keeps it in the same hemisphere as its predecessor. Shape (N, 4).
    """
    q = np.array(q_wxyz, dtype=np.float64, copy=True)
    if q.shape[0] == 0:
        return q
    if q[0, 0] < 0:
        q[0] = -q[0]
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.where(dots < 0, -1.0, 1.0)
    signs = np.concatenate(([1.0], np.cumprod(flips)))
    return q * signs[:, None]


def rotation_angle_between(q_a: FloatArray, q_b: FloatArray) -> FloatArray:
    """Angle (rad, in [0, π]) of the rotation taking ``q_a`` to ``q_b``; both (N, 4), w x y z.

    Uses ``2·atan2(|v|, |w|)`` of the relative quaternion, accurate for small angles too,
    and independent of either quaternion's sign.
    """
    a = np.asarray(q_a, dtype=np.float64)
    b = np.asarray(q_b, dtype=np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    # relative rotation r = conj(a) ⊗ b: its scalar part is a·b
    w = np.sum(a * b, axis=-1)
    v = (a[..., :1] * b[..., 1:] - b[..., :1] * a[..., 1:]
         - np.cross(a[..., 1:], b[..., 1:]))
    return np.asarray(2.0 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w)), dtype=np.float64)
