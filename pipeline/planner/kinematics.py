"""Kinematics of the KUKA LBR iiwa 14 R820: DH parameters, limits, forward kinematics.

Standard (distal) Denavit–Hartenberg convention, ``T_i = Rz(q_i) Tz(d_i) Rx(α_i)`` with every
``a_i = 0``. Link lengths, joint ranges and maximum axis speeds are those of the KUKA data
sheet "LBR iiwa 7 R800, LBR iiwa 14 R820 — Technical data" (KUKA Roboter GmbH, 2016,
section "LBR iiwa 14 R820": axis data, range of motion A1–A7 and speed with rated payload);
the acceleration limits, which the data sheet does not give, are measured ones
(:data:`QDD_LIMIT_RADPS2`).
The zero configuration is the arm pointing straight up. Joint angles are in radians, lengths
in metres, the base frame is x forward, y left, z up.

Every function is vectorised over a leading sample axis.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

N_JOINTS = 7

#: DH twist angles α_i (rad).
DH_ALPHA_RAD = np.array([-np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2,
                         0.0])
#: DH offsets d_i (m): base–shoulder, shoulder–elbow, elbow–wrist, wrist–flange.
DH_D_M = np.array([0.36, 0.0, 0.42, 0.0, 0.40, 0.0, 0.126])
#: Base to shoulder (joint-2 centre), shoulder–elbow, elbow–wrist, wrist–flange (m).
D_BS_M, D_SE_M, D_EW_M, D_WF_M = 0.36, 0.42, 0.40, 0.126
#: Shoulder–wrist length of the straight arm (m), the robot's "arm length".
ARM_LENGTH_M = D_SE_M + D_EW_M

#: Joint position limits ±170, ±120, ±170, ±120, ±170, ±120, ±175° (KUKA data sheet).
Q_LIMIT_RAD = np.deg2rad([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0])
#: Maximum joint speeds 85, 85, 100, 75, 130, 135, 135 °/s (KUKA data sheet, 14 R820).
QD_LIMIT_RADPS = np.deg2rad([85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0])
#: Joint acceleration limits 8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72 rad/s² (≈ 491, 491,
#: 501, 651, 701, 901, 901 °/s²). KUKA's data sheet gives none; these are the averages of the
#: accelerations measured on an LBR iiwa 14 R820 by C. Larsen, "Including a collaborative
#: robot in digital twin manufacturing systems" (MSc thesis, Chalmers, 2019, table 4), as
#: Drake's iiwa model (``manipulation/models/iiwa_description``) uses them.
QDD_LIMIT_RADPS2 = np.array([8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72])


def _as_joints(q: ArrayLike) -> NDArray[np.float64]:
    q_ = np.asarray(q, dtype=np.float64)
    if q_.shape[-1] != N_JOINTS:
        raise ValueError(f"joint vectors have {N_JOINTS} values; got shape {q_.shape}")
    return q_


def dh_transforms(q: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous transforms ``T_{i-1,i}`` of the seven links.

    Parameters
    ----------
    q
        Joint angles (rad), shape (..., 7).

    Returns
    -------
    ndarray
        Shape (..., 7, 4, 4): ``Rz(q_i) Tz(d_i) Rx(α_i)``.
    """
    return _transforms(_as_joints(q), N_JOINTS)


def _transforms(q: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """:func:`dh_transforms` of the first ``n`` links only, shape (..., n, 4, 4)."""
    c, s = np.cos(q[..., :n]), np.sin(q[..., :n])
    ca, sa = np.cos(DH_ALPHA_RAD[:n]), np.sin(DH_ALPHA_RAD[:n])
    t = np.zeros((*c.shape, 4, 4))
    t[..., 0, 0], t[..., 0, 1], t[..., 0, 2] = c, -s * ca, s * sa
    t[..., 1, 0], t[..., 1, 1], t[..., 1, 2] = s, c * ca, -c * sa
    t[..., 2, 1], t[..., 2, 2], t[..., 2, 3] = sa, ca, DH_D_M[:n]
    t[..., 3, 3] = 1.0
    return t


def link_frames(q: ArrayLike, n_frames: int = N_JOINTS) -> NDArray[np.float64]:
    """Base-frame poses ``T_{0,i}`` of the DH frames 1…7 (frame 7 = the flange).

    Parameters
    ----------
    q
        Joint angles (rad), shape (..., 7).
    n_frames
        Only the first ``n_frames`` frames (e.g. 5: up to the wrist).

    Returns
    -------
    ndarray
        Shape (..., n_frames, 4, 4).
    """
    t = _transforms(_as_joints(q), n_frames)
    out = np.empty_like(t)
    acc = t[..., 0, :, :]
    out[..., 0, :, :] = acc
    for i in range(1, n_frames):  # over the links, vectorised over samples
        acc = acc @ t[..., i, :, :]
        out[..., i, :, :] = acc
    return out


def forward_kinematics(q: ArrayLike) -> NDArray[np.float64]:
    """Flange pose ``T_{0,7}`` (base frame), shape (..., 4, 4), of joint angles (..., 7)."""
    return link_frames(q)[..., -1, :, :]


def arm_points(q: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """The robot's arm triangle and flange: ``S, E, W, F`` (base frame, m).

    S = joint-2 centre (origin of DH frame 1), E = joint-4 centre (frame 3), W = joint-6
    centre (frame 5), F = the flange (frame 7).

    Parameters
    ----------
    q
        Joint angles (rad), shape (N, 7) or (7,).

    Returns
    -------
    dict
        ``{"S", "E", "W", "F"}`` each of shape (N, 3) (or (3,)).
    """
    frames = link_frames(q)
    pos = frames[..., :3, 3]
    return {"S": pos[..., 0, :], "E": pos[..., 2, :], "W": pos[..., 4, :], "F": pos[..., 6, :]}


def within_limits(q: ArrayLike, tol_rad: float = 0.0) -> NDArray[np.bool_]:
    """Whether each joint vector (..., 7) lies inside the position limits (plus ``tol_rad``)."""
    q_ = _as_joints(q)
    return np.all(np.abs(q_) <= Q_LIMIT_RAD + tol_rad, axis=-1)
