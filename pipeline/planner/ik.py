"""Analytic inverse kinematics of the iiwa parameterised by the arm angle ψ.

Method of Shimizu et al., "Analytical inverse kinematic computation for 7-DOF redundant
manipulators with joint limits and its application to redundancy resolution", IEEE T-RO
24(5), 2008, in the form Faria et al. give it for the KUKA LBR iiwa ("Position-based
kinematics for 7-DoF serial manipulators with global configuration control, joint limit
and singularity avoidance", Mech. Mach. Theory 121, 2018).

- The shoulder S (joint-2 centre) and the wrist W (joint-6 centre, ``W = F − d7 z_7``) fix
  q4 by the law of cosines: ``|SW|² = d3² + d5² + 2 d3 d5 cos q4``.
- The *reference plane* is the arm with q3 = 0; its shoulder rotation is ``R_03°``.
- Every solution is that reference arm turned by ψ about the unit shoulder–wrist line u:
  ``R_03 = R_u(ψ) R_03° = A_s sin ψ + B_s cos ψ + C_s`` and
  ``R_47 = R_34ᵀ R_03ᵀ R_07 = A_w sin ψ + B_w cos ψ + C_w``.
- The *global configuration* GC = (sign q2, sign q4, sign q6) picks one of the 8 solutions
  of a given (pose, ψ).
- The joints are read from R_03 = Z(q1, q2, q3) Rx(π/2) and R_47 = Z(q5, q6, q7), with
  Z(a, b, c) = Rz(a) Ry(b) Rz(c): a = atan2(GC·Z₁₂, GC·Z₀₂), c = atan2(GC·Z₂₁, −GC·Z₂₀),
  b = GC·arccos Z₂₂ (GC = GC2 for the shoulder, GC6 for the wrist).

*Aligned axes* (q2 = 0: joints 1 and 3 on one axis, the upper arm vertical; q6 = 0: joints
5 and 7 on one axis, the flange along the forearm). There the pose fixes only the sum
σ = a + c, and the atan2 arguments of a and c (all ∝ sin b) sink into rounding noise: read
as before, a and c are off by ~1e-16/|sin b| each, and the arccos by ~√1e-16. So where
|b| < ``ALIGNED_RAD`` (and likewise where π − |b| < ``ALIGNED_RAD``, outside the limits):

- b = GC·atan2(|sin b|, cos b), |sin b| from the four atan2 arguments (exact to ~1e-16);
- a keeps its atan2 value (the branch of the regular neighbourhood, to ~1e-16/|sin b|);
- c = σ − a wrapped to (−π, π], σ = atan2((1 + cos b) sin σ, (1 + cos b) cos σ) from
  Z₁₀ − Z₀₁ and Z₀₀ + Z₁₁, well conditioned there: the pose is reached to rounding for
  every a (likewise near b = ±π, outside the joint limits, with a − c from Z₁₀ + Z₀₁ and
  Z₀₀ − Z₁₁).

*The free split* at the singularity itself (a's atan2 arguments below ``SPLIT_NOISE``: the
singular arm angle ψ* of a singular pose): a is the atan2 of the arguments' ψ-derivatives
K0 cos ψ − K1 sin ψ, i.e. the limit of the regular solution as ψ decreases to ψ*
(ψ → ψ*⁺), and c = σ − a. Turning the arm by ψ about u tilts joint 3's axis (the upper
arm) and joint 5's (the forearm) normal to the arm plane S–E–W, so this limit is
q3 = −GC2·GC4·π/2 at q2 = 0 and q5 = GC4·GC6·π/2 at q6 = 0. The joints of a pose are thus
continuous in ψ from above at ψ*; from below the same GC's solution tends to
(a + π, b, c + π): in one GC a path through b = 0 flips a and c by π on one side whatever
the split (the continuous motion through it changes the sign of b, i.e. GC2 or GC6). Where
|sin b| < ``SPLIT_NOISE`` this limit is taken on both sides of ψ* (off the pose by about
``SPLIT_NOISE`` at most; the pose fixes the split to no better than ~1e-4 there). A path
that reaches a singular pose along a direction other than ψ can see a jump of a and c (not
of the pose) at that one sample: the pose alone does not fix the split. Where the
ψ-derivatives vanish too (the arm also straight, q4 = 0: ψ moves neither axis) a = 0 is
taken. :func:`_feasible` reads the same joints, so the feasible arm angles agree with the
IK.

The human swivel angle Φ (docs/method.md §Swivel angle; up = base z) of the robot triangle
S–E–W is ``Φ = Φ°(W) + ψ``, where Φ° is the swivel angle of the reference-plane elbow: both
measure the elbow's turn about the same line u with the same right-hand sign, so their
offset depends on the wrist position (and GC4) only (:func:`swivel_offset_rad`).

Joint-limit feasible ψ intervals are found on a dense ψ grid (vectorised over poses and ψ)
and their ends refined by bisection (:func:`feasible_arm_angle_intervals`).
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline.domain.angles import wrap_angle
from pipeline.errors import PlanningError
from pipeline.kinematics import swivel_angle
from pipeline.planner.kinematics import (
    D_BS_M,
    D_EW_M,
    D_SE_M,
    D_WF_M,
    Q_LIMIT_RAD,
    arm_points,
    link_frames,
)

FloatArray = NDArray[np.float64]

#: The 8 global configurations (sign q2, sign q4, sign q6).
GLOBAL_CONFIGURATIONS: tuple[tuple[int, int, int], ...] = tuple(
    (a, b, c) for a, b, c in itertools.product((1, -1), repeat=3))

#: Base-frame up direction used for the swivel angle of the robot.
UP = np.array([0.0, 0.0, 1.0])

#: |q2| or |q6| (rad) within this of 0 or π: the aligned-axes reading of the module docstring.
ALIGNED_RAD = 1e-4
#: The atan2 arguments of q1 (q5) below this are rounding noise: the split is the ψ-limit.
SPLIT_NOISE = 1e-12

#: A joint this close to its limit marks a feasible arm angle that may lie within the
#: projection margin of the feasible set's boundary (:func:`project_to_feasible_arm_angle`).
NEAR_LIMIT_RAD = np.deg2rad(10.0)


def _norm(v: FloatArray) -> FloatArray:
    """Euclidean norms over the last axis, shape (..., 1): ``np.linalg.norm``'s arithmetic."""
    return np.asarray(np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True)))


def _clip_unit(x: FloatArray) -> FloatArray:
    """``np.clip(x, -1, 1)`` (NaN stays NaN), without its wrapper's overhead."""
    return np.minimum(np.maximum(x, -1.0), 1.0)


def _first_last(a: FloatArray) -> FloatArray:
    """``np.moveaxis(a, 0, -1)`` (a view), without its wrapper's overhead."""
    return a.transpose((*range(1, a.ndim), 0))


def global_configuration(q: ArrayLike) -> NDArray[np.int_]:
    """GC = (sign q2, sign q4, sign q6) of joint vectors (..., 7); zero counts as +1."""
    q_ = np.asarray(q, dtype=np.float64)
    return np.where(q_[..., [1, 3, 5]] < 0.0, -1, 1)


def _as_poses(pose: ArrayLike) -> FloatArray:
    t = np.asarray(pose, dtype=np.float64)
    if t.shape[-2:] != (4, 4):
        raise ValueError(f"poses are 4×4 homogeneous matrices; got shape {t.shape}")
    return t.reshape(-1, 4, 4)


def shoulder_wrist(pose: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Shoulder S (fixed, joint-2 centre) and wrist W = F − d7 z_7 of flange poses (N, 4, 4)."""
    t = _as_poses(pose)
    w = t[:, :3, 3] - D_WF_M * t[:, :3, 2]
    s = np.empty_like(w)
    s[:] = (0.0, 0.0, D_BS_M)
    return s, w


def elbow_joint_rad(x_sw: FloatArray, gc4: int | NDArray[np.int_]) -> FloatArray:
    """q4 from the shoulder–wrist vectors (N, 3); :class:`PlanningError` when out of reach."""
    dist = _norm(x_sw)[:, 0]
    cos4 = (dist**2 - D_SE_M**2 - D_EW_M**2) / (2.0 * D_SE_M * D_EW_M)
    out = (cos4 > 1.0 + 1e-12) | (cos4 < -1.0 + 1e-9)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise PlanningError(
            f"pose {i}: wrist at {dist[i]:.4f} m from the shoulder is out of reach "
            f"(the arm spans {abs(D_SE_M - D_EW_M):.2f}–{D_SE_M + D_EW_M:.2f} m)")
    return np.asarray(gc4 * np.arccos(_clip_unit(cos4)), dtype=np.float64)


def reference_shoulder_rotation(x_sw: FloatArray, q4: FloatArray) -> FloatArray:
    """``R_03°`` of the reference plane (q3 = 0) reaching the wrist, shape (N, 3, 3).

    With q3 = 0 the wrist in frame 3 is v = (−d5 sin q4, d3 + d5 cos q4, 0) and the chain is
    planar: q1° = atan2(y, x) of SW, q2° = atan2(√(x² + y²), z) − atan2(v_x, v_y). When SW is
    vertical (the shoulder singularity) q1° = 0 is taken.
    """
    beta = np.arctan2(-D_EW_M * np.sin(q4), D_SE_M + D_EW_M * np.cos(q4))
    horiz = np.hypot(x_sw[:, 0], x_sw[:, 1])
    q1 = np.where(horiz > 1e-12, np.arctan2(x_sw[:, 1], x_sw[:, 0]), 0.0)
    q2 = np.arctan2(horiz, x_sw[:, 2]) - beta
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    r = np.empty((q1.size, 3, 3))  # Rz(q1°) Rx(−π/2) Rz(q2°) Rx(π/2) Rz(0) Rx(π/2)
    r[:, 0, 0], r[:, 0, 1], r[:, 0, 2] = c1 * c2, c1 * s2, s1
    r[:, 1, 0], r[:, 1, 1], r[:, 1, 2] = s1 * c2, s1 * s2, -c1
    r[:, 2, 0], r[:, 2, 1], r[:, 2, 2] = -s2, c2, 0.0
    return r


GcLike = tuple[int, int, int] | NDArray[np.int_]


def _gc_rows(gc: GcLike, n: int) -> NDArray[np.int_]:
    """Global configurations as an (n, 3) array of ±1 (one GC for all, or one per row)."""
    rows = np.empty((n, 3), dtype=np.int_)
    rows[:] = gc
    return rows


def arm_angle_coefficients(pose: ArrayLike, gc: GcLike) -> dict[str, FloatArray]:
    """Shimizu's coefficient matrices of a flange pose: R_03 and R_47 as functions of ψ.

    Parameters
    ----------
    pose
        Flange poses in the base frame, shape (N, 4, 4) or (4, 4).
    gc
        Global configuration (sign q2, sign q4, sign q6), shape (3,) or one per pose (N, 3).

    Returns
    -------
    dict
        ``flat`` (N, 3, 18): the matrices A, B, C of ``R_03 = A sin ψ + B cos ψ + C`` and of
        ``R_47`` flattened side by side (:func:`shimizu_matrices`); ``q4`` (N,), ``u`` (N, 3)
        unit SW, ``S``, ``W``, ``gc`` (N, 3), ``R_ref`` (N, 3, 3) = ``R_03°``, and the
        entries the joints are read from (``K``, signs). Pass it as ``coef`` to the
        functions below to reuse it for the same poses and GC.
    """
    t = _as_poses(pose)
    gcs = _gc_rows(gc, t.shape[0])
    s, w = shoulder_wrist(t)
    x_sw = w - s
    q4 = elbow_joint_rad(x_sw, gcs[:, 1])
    u = x_sw / _norm(x_sw)
    r_ref = reference_shoulder_rotation(x_sw, q4)
    abc = shimizu_matrices(u, r_ref, q4, t[:, :3, :3])
    coef = {"q4": q4, "u": u, "S": s, "W": w, "gc": gcs.astype(np.float64), "R_ref": r_ref,
            "flat": abc.transpose(2, 0, 1)}
    coef.update(_compact_entries(abc, coef["gc"], q4))
    return coef


def shimizu_matrices(u: FloatArray, r_ref: FloatArray, q4: FloatArray, r_07: FloatArray
                     ) -> FloatArray:
    """A, B, C of ``R_03 = A sin ψ + B cos ψ + C`` and of ``R_47``, shape (3, 18, N).

    Shimizu et al. (2008) eq. 13–14: ``R_03 = R_u(ψ) R_03°`` with Rodrigues' ``R_u(ψ) =
    [u]× sin ψ − [u]×² cos ψ + (I + [u]×²)``, so ``A_s = [u]× R_03°``, ``B_s = −[u]×² R_03°
    = R_03° − u uᵀ R_03°``, ``C_s = u uᵀ R_03°`` (|u| = 1); ``R_47 = R_34ᵀ R_03ᵀ R_07``, so
    ``A_w, B_w, C_w = R_34ᵀ A_sᵀ R_07, …``. Written out entry by entry over the poses (the
    last axis): ``u`` (N, 3) unit SW, ``r_ref`` (N, 3, 3) = R_03°, ``q4`` (N,), ``r_07``
    (N, 3, 3) the flange rotation. Axis 1 holds R_03 then R_47, each row by row.
    """
    n = q4.shape[0]
    uu = np.ascontiguousarray(u.T)  # (3, N)
    r = np.ascontiguousarray(r_ref.transpose(1, 2, 0))  # (row, col, N)
    rot = np.ascontiguousarray(r_07.transpose(1, 2, 0))
    out = np.empty((3, 2, 3, 3, n))
    shoulder = out[:, 0]  # (A/B/C, row, col, N)
    shoulder[0, 0] = uu[1] * r[2] - uu[2] * r[1]  # [u]× R_03°, row by row
    shoulder[0, 1] = uu[2] * r[0] - uu[0] * r[2]
    shoulder[0, 2] = uu[0] * r[1] - uu[1] * r[0]
    v = uu[0] * r[0] + uu[1] * r[1] + uu[2] * r[2]  # uᵀ R_03° (col, N)
    np.multiply(uu[:, None, :], v[None, :, :], out=shoulder[2])
    np.subtract(r, shoulder[2], out=shoulder[1])
    # M = Sᵀ R_07 for S = A_s, B_s, C_s: M_ij = Σ_k S_ki R07_kj
    m = (shoulder[:, 0, :, None, :] * rot[0, None, :, :]
         + shoulder[:, 1, :, None, :] * rot[1, None, :, :]
         + shoulder[:, 2, :, None, :] * rot[2, None, :, :])
    c4, s4 = np.cos(q4), np.sin(q4)  # R_34ᵀ rows: (c4, s4, 0), (0, 0, −1), (−s4, c4, 0)
    wrist = out[:, 1]
    wrist[:, 0] = c4 * m[:, 0] + s4 * m[:, 1]
    np.negative(m[:, 2], out=wrist[:, 1])
    wrist[:, 2] = c4 * m[:, 1] - s4 * m[:, 0]
    return out.reshape(3, 18, n)


#: The entries of R_03 (0) and R_47 (1) the joints are read from: the atan2 numerators of
#: q1, q3, q5, q7, their denominators, and the arccos arguments of q2, q6
#: (:func:`_joints_from_coefficients`).
_WHICH = np.array([0, 0, 1, 1, 0, 0, 1, 1, 0, 1])
_ROWS = np.array([1, 2, 1, 2, 0, 2, 0, 2, 2, 2])
_COLS = np.array([1, 2, 2, 1, 1, 0, 2, 0, 1, 2])
_FLAT = 9 * _WHICH + 3 * _ROWS + _COLS  # into R_03, R_47 flattened side by side (N, 18)
#: Limits of q1, q3, q5, q7 and q2, q6 (rad).
_LIMIT_ATAN, _LIMIT_ACOS = Q_LIMIT_RAD[[0, 2, 4, 6]], Q_LIMIT_RAD[[1, 5]]


#: Rows: (1 ± cos b)·(sin, cos) of σ = a + c and δ = a − c of the shoulder (R_03, q1 ± q3)
#: and the wrist (R_47, q5 ± q7) as combinations of R_03, R_47 flattened side by side: with
#: Z = R_03 Rx(−π/2) (Z₀₁ = −R03[0,2], Z₁₁ = −R03[1,2]) and Z = R_47, the sum rows are
#: Z₁₀ − Z₀₁, Z₀₀ + Z₁₁ and the difference rows −(Z₁₀ + Z₀₁), Z₁₁ − Z₀₀.
_SPLIT_MAP = np.zeros((8, 18))
_SPLIT_MAP[[0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7],
           [3, 2, 0, 5, 3, 2, 0, 5, 12, 10, 9, 13, 12, 10, 9, 13]] = [
    1, 1, 1, -1, -1, 1, -1, -1, 1, -1, 1, 1, -1, -1, -1, 1]

#: The two columns of each _SPLIT_MAP row and their signs, shapes (2, 8).
_SPLIT_COL = np.array([np.flatnonzero(row) for row in _SPLIT_MAP]).T
_SPLIT_SIGN = np.take_along_axis(_SPLIT_MAP, _SPLIT_COL.T, axis=1).T

_COMPACT_KEYS = ("K", "flat", "acos_sign", "q4", "q4_ok")


def _compact(coef: dict[str, FloatArray]) -> dict[str, FloatArray]:
    """The part of :func:`arm_angle_coefficients` the joints are computed from."""
    return {k: coef[k] for k in _COMPACT_KEYS}


def _compact_entries(abc: FloatArray, gc: FloatArray, q4: FloatArray
                     ) -> dict[str, FloatArray]:
    """The 10 entries the joints need, ``K`` (3, 10, N), and signs (N, 2).

    ``K[0] sin ψ + K[1] cos ψ + K[2]`` are those entries of R_03, R_47 with the GC signs of the
    atan2 arguments already applied (exact: they are ±1); ``acos_sign`` multiplies the
    arccos results (the ``_SPLIT_MAP`` rows, read only at aligned axes, are formed there
    from ``flat``: :func:`_aligned_axes`). ``abc`` (3, 18, N): the A, B, C matrices
    of R_03 and R_47 flattened side by side (:func:`shimizu_matrices`); ``gc`` (N, 3) and
    ``q4`` (N,) of the poses.
    """
    gc2, gc6 = gc[:, 0:1], gc[:, 2:3]
    atan_sign = np.concatenate([gc2, -gc2, gc6, gc6, gc2, -gc2, gc6, -gc6], axis=1)
    k = abc[:, _FLAT]  # (3, 10, N): the poses on the long, last axis
    k[:, :8] *= atan_sign.T
    return {"K": k, "acos_sign": np.concatenate([gc2, gc6], axis=1), "q4": q4,
            "q4_ok": np.abs(q4) <= Q_LIMIT_RAD[3]}


def _take(compact: dict[str, FloatArray], rows: NDArray[np.intp] | NDArray[np.bool_]
          ) -> dict[str, FloatArray]:
    """The compact coefficients of some poses."""
    return {k: _rows_of(k, v, rows) for k, v in compact.items()}


def _rows_of(key: str, value: FloatArray, rows: NDArray[np.intp] | NDArray[np.bool_]
             ) -> FloatArray:
    """Some poses' part of a coefficient: ``K`` has the poses last, every other one first."""
    return value[..., rows] if key == "K" else value[rows]


def _entries(compact: dict[str, FloatArray], psi: FloatArray,
             trig: tuple[FloatArray, FloatArray] | None = None) -> FloatArray:
    """The 10 signed entries (10, ...) at ψ (N,) or (N, M); ``trig`` = sin ψ, cos ψ if known.

    The entries come first, so every operation runs along the poses (and arm angles).
    """
    extra = (slice(None), slice(None)) + (None,) * (psi.ndim - 1)
    sin, cos = (np.sin(psi), np.cos(psi)) if trig is None else trig
    k0, k1, k2 = compact["K"]
    return np.asarray(k0[extra] * sin + k1[extra] * cos + k2[extra])


def _any_aligned(acos: FloatArray) -> bool:
    """Whether some |q2| or |q6| (``acos``, ≥ 0) is within ``ALIGNED_RAD`` of 0 or π."""
    return bool(acos.size) and bool(acos.min() < ALIGNED_RAD
                                    or acos.max() > np.pi - ALIGNED_RAD)


def _aligned_axes(compact: dict[str, FloatArray], psi: FloatArray, r: FloatArray,
                  atan: FloatArray, acos: FloatArray) -> None:
    """Re-read the joints of aligned axes (|q2| or |q6| within ``ALIGNED_RAD`` of 0 or π).

    The module docstring's rule, in place: for each such joint pair (a, b, c) of ψ (N,) or
    (N, M), with ``r`` its :func:`_entries` (entries last: a view), ``atan`` = (q1, q3, q5,
    q7) and ``acos`` = (|q2|, |q6|) (last: views, written through) as read regularly
    (arccos, no GC sign): |b| = atan2(|sin b|, cos b), a its atan2 value or, where that is
    noise (< ``SPLIT_NOISE``), the ψ → ψ*⁺ limit, and c = σ − a (cos b > 0) or a − δ
    (cos b < 0), wrapped to (−π, π]. Vectorised over the pairs found.
    """
    lead_pair = np.nonzero((acos < ALIGNED_RAD) | (acos > np.pi - ALIGNED_RAD))
    lead, pair = lead_pair[:-1], lead_pair[-1]
    rows, k = lead[0], np.arange(pair.size)
    ra = 2 * pair  # a = q1 or q5 in ``atan``; c = q3 or q7 next to it
    rr = r[lead]
    cos_b = rr[k, 8 + pair]
    sin_b = np.sqrt(0.5 * (rr[k, ra] ** 2 + rr[k, 4 + ra] ** 2 + rr[k, ra + 1] ** 2
                           + rr[k, 5 + ra] ** 2))
    psi_k = np.broadcast_to(psi, r.shape[:-1])[lead]
    sin, cos = np.sin(psi_k), np.cos(psi_k)
    a = atan[(*lead, ra)]
    noise = np.hypot(rr[k, ra], rr[k, 4 + ra]) < SPLIT_NOISE
    if noise.any():  # at ψ*: the ψ-derivatives K0 cos ψ − K1 sin ψ of a's arguments
        i, j = rows[noise], ra[noise]
        k0, k1 = compact["K"][0], compact["K"][1]
        d_num = k0[j, i] * cos[noise] - k1[j, i] * sin[noise]
        d_den = k0[4 + j, i] * cos[noise] - k1[4 + j, i] * sin[noise]
        a[noise] = np.where(np.hypot(d_num, d_den) < SPLIT_NOISE, 0.0,
                            np.arctan2(d_num, d_den))
    col = 4 * pair[:, None] + np.arange(4)[None, :]  # sin σ, cos σ, sin δ, cos δ
    flat, at = compact["flat"][rows], np.arange(rows.size)[:, None]
    # each _SPLIT_MAP row is ±1 times two entries: exactly the matrix product's sum
    split = [flat[at, abc, _SPLIT_COL[0][col]] * _SPLIT_SIGN[0][col]
             + flat[at, abc, _SPLIT_COL[1][col]] * _SPLIT_SIGN[1][col] for abc in range(3)]
    m = split[0] * sin[:, None] + split[1] * cos[:, None] + split[2]
    c = np.where(cos_b > 0.0, np.arctan2(m[:, 0], m[:, 1]) - a,
                 a - np.arctan2(m[:, 2], m[:, 3]))
    atan[(*lead, ra)] = a
    atan[(*lead, ra + 1)] = wrap_angle(c)
    acos[(*lead, pair)] = np.arctan2(sin_b, cos_b)


def _joint_parts(compact: dict[str, FloatArray], psi: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
    """(q1, q3, q5, q7) and (q2, q6) for ψ (N,) or (N, M), shapes (4, ...) and (2, ...)."""
    r = _entries(compact, psi)
    atan = np.arctan2(r[0:4], r[4:8])
    acos = np.arccos(_clip_unit(r[8:10]))
    if _any_aligned(acos):
        _aligned_axes(compact, psi, _first_last(r), _first_last(atan),
                      _first_last(acos))
    extra = (slice(None), slice(None)) + (None,) * (psi.ndim - 1)
    return atan, compact["acos_sign"].T[extra] * acos


def _joints_from_coefficients(coef: dict[str, FloatArray], psi: FloatArray) -> FloatArray:
    """Joint vectors for ψ of shape (N,) or (N, M) (broadcast over poses N), → (..., 7).

    ``coef`` is :func:`_compact` of :func:`arm_angle_coefficients`.
    """
    atan, acos = _joint_parts(coef, psi)
    q = np.empty((*psi.shape, 7))
    q[..., [0, 2, 4, 6]] = _first_last(atan)
    q[..., [1, 5]] = _first_last(acos)
    q[..., 3] = coef["q4"][(slice(None),) + (None,) * (psi.ndim - 1)]
    return q


def inverse_kinematics(pose: ArrayLike, psi_rad: ArrayLike, gc: tuple[int, int, int],
                       *, check_limits: bool = True,
                       coef: dict[str, FloatArray] | None = None) -> FloatArray:
    """Joint vectors reaching flange poses at arm angles ψ in global configuration GC.

    Parameters
    ----------
    pose
        Flange poses (base frame), shape (N, 4, 4) or (4, 4).
    psi_rad
        Arm angle ψ per pose (rad), shape (N,) or scalar.
    gc
        Global configuration (sign q2, sign q4, sign q6), each ±1.
    check_limits
        Raise :class:`PlanningError` when a solution leaves the joint limits.
    coef
        Optional :func:`arm_angle_coefficients` of these poses and GC (not recomputed).

    Returns
    -------
    ndarray
        Joint angles (rad), shape (N, 7).

    Raises
    ------
    PlanningError
        A pose out of reach, or (with ``check_limits``) a joint outside its limit.
    """
    t = _as_poses(pose)
    psi = np.broadcast_to(np.asarray(psi_rad, dtype=np.float64), (t.shape[0],))
    if coef is None:
        coef = arm_angle_coefficients(t, gc)
    q = _joints_from_coefficients(_compact(coef), psi)
    if check_limits:
        over = np.abs(q) > Q_LIMIT_RAD + 1e-12
        if over.any():
            i, j = np.argwhere(over)[0]
            raise PlanningError(
                f"pose {i}: arm angle {np.rad2deg(psi[i]):.1f}° in GC {gc} needs joint "
                f"{j + 1} at {np.rad2deg(q[i, j]):.1f}°, beyond its ±"
                f"{np.rad2deg(Q_LIMIT_RAD[j]):.0f}° limit")
    return q


def arm_angle(q: ArrayLike) -> FloatArray:
    """Arm angle ψ (rad) of joint vectors (N, 7): the elbow's turn from the reference plane."""
    q_ = np.atleast_2d(np.asarray(q, dtype=np.float64))
    pts = arm_points(q_)
    x_sw = pts["W"] - pts["S"]
    u = x_sw / np.linalg.norm(x_sw, axis=-1, keepdims=True)
    r_ref = reference_shoulder_rotation(x_sw, q_[:, 3])
    e_ref = D_SE_M * r_ref[:, :, 1]  # reference elbow − S (frame-3 y axis is the upper arm)
    e_act = pts["E"] - pts["S"]
    sin = np.sum(np.cross(e_ref, e_act) * u, axis=-1)
    cos = np.sum(e_ref * e_act, axis=-1) - np.sum(e_ref * u, -1) * np.sum(e_act * u, -1)
    return np.asarray(np.arctan2(sin, cos), dtype=np.float64)


def swivel_offset_rad(pose: ArrayLike, gc4: int | NDArray[np.int_],
                      coef: dict[str, FloatArray] | None = None) -> FloatArray:
    """Φ° = the swivel angle (method.md) of the reference-plane elbow, so that Φ = Φ° + ψ.

    Parameters
    ----------
    pose
        Flange poses (base frame), shape (N, 4, 4) or (4, 4).
    gc4
        Sign of q4.
    coef
        Optional :func:`arm_angle_coefficients` of these poses (with this GC4) to reuse.

    Returns
    -------
    ndarray
        Φ° (rad), shape (N,); a function of the wrist position (and GC4) only.
    """
    if coef is None:
        s, w = shoulder_wrist(pose)
        x_sw = w - s
        q4 = elbow_joint_rad(x_sw, gc4)
        r_ref = reference_shoulder_rotation(x_sw, q4)
    else:
        s, w, r_ref = coef["S"], coef["W"], coef["R_ref"]
    e_ref = s + D_SE_M * r_ref[:, :, 1]
    return swivel_angle(s, e_ref, w, UP, unwrap=False)


def arm_angle_from_swivel(phi_rad: ArrayLike, pose: ArrayLike, gc4: int | NDArray[np.int_],
                          coef: dict[str, FloatArray] | None = None) -> FloatArray:
    """ψ = Φ − Φ°(W), wrapped to (−π, π], for wanted human swivel angles Φ (N,).

    ``coef``: optional :func:`arm_angle_coefficients` of these poses (with this GC4).
    """
    psi = np.asarray(phi_rad, dtype=np.float64) - swivel_offset_rad(pose, gc4, coef)
    return wrap_angle(psi)


def swivel_from_joints(q: ArrayLike) -> FloatArray:
    """Swivel angle Φ (method.md; rad, unwrapped) of the robot triangle, joint vectors (N, 7)."""
    pos = link_frames(np.atleast_2d(np.asarray(q, dtype=np.float64)), 5)[..., :3, 3]
    return swivel_angle(pos[:, 0], pos[:, 2], pos[:, 4], UP)  # S, E, W (as arm_points)


#: |atan2(y, x)| ≤ L ⟺ |y| ≥ x·(−tan(π − L)) for π/2 < L < π: slopes of q1, q3, q5, q7.
_ATAN_SLOPE = -np.tan(np.pi - _LIMIT_ATAN)
#: arccos c ≤ L ⟺ c ≥ cos L (q2, q6); the axes are aligned where |c| > cos ``ALIGNED_RAD``.
_COS_LIMIT_ACOS, _COS_ALIGNED = np.cos(_LIMIT_ACOS), float(np.cos(ALIGNED_RAD))
#: Inside this band (relative to |x| + |y|, or absolute for c) around a limit the tests above
#: may round otherwise than atan2 and arccos (by a few ulps): there those are computed.
_BAND = 1e-9


def _feasible(coef: dict[str, FloatArray], psi: FloatArray,
              trig: tuple[FloatArray, FloatArray] | None = None) -> NDArray[np.bool_]:
    """Whether every joint at ψ (N,) or (N, M) is inside its limit; ``coef`` compact.

    The same test as on :func:`_joints_from_coefficients` (|GC · arccos c| = arccos c,
    aligned axes re-read alike, :func:`_aligned_axes`), decided without the angles where
    they are clear: |q| ≤ L of an atan2 joint ⟺ |y| ≥ −x tan(π − L), of an arccos joint ⟺
    c ≥ cos L; within ``_BAND`` of a limit (and wherever an axis pair may be aligned) the
    angles are computed and compared, so the answer is theirs.
    """
    r = _entries(coef, psi, trig)
    y, x, c = r[0:4], r[4:8], r[8:10]
    q4_ok = coef["q4_ok"][(slice(None),) + (None,) * (psi.ndim - 1)]
    per_joint = (slice(None),) + (None,) * psi.ndim  # a joint's constant over its entries
    limit_atan, limit_acos = _LIMIT_ATAN[per_joint], _LIMIT_ACOS[per_joint]
    if np.any(np.abs(c) > _COS_ALIGNED - _BAND):  # rare: read the joints as the IK does
        atan = np.arctan2(y, x)
        acos = np.arccos(_clip_unit(c))
        if _any_aligned(acos):
            _aligned_axes(coef, psi, _first_last(r), _first_last(atan),
                          _first_last(acos))
        ok = np.logical_and.reduce(np.abs(atan) <= limit_atan, axis=0)
        ok &= np.logical_and.reduce(acos <= limit_acos, axis=0)
        return np.asarray(ok & q4_ok)
    ay = np.abs(y)
    d = ay - x * _ATAN_SLOPE[per_joint]  # ≥ 0 inside the limit
    band = _BAND * (ay + np.abs(x))
    inside = d > band
    unsure = ~(inside | (d < -band))  # near the limit (or NaN)
    if unsure.any():
        limit = np.broadcast_to(limit_atan, y.shape)[unsure]
        inside[unsure] = np.abs(np.arctan2(y[unsure], x[unsure])) <= limit
    dc = c - _COS_LIMIT_ACOS[per_joint]
    inside_c = dc > _BAND
    unsure_c = ~(inside_c | (dc < -_BAND))
    if unsure_c.any():
        limit = np.broadcast_to(limit_acos, c.shape)[unsure_c]
        inside_c[unsure_c] = np.arccos(_clip_unit(c[unsure_c])) <= limit
    ok = np.logical_and.reduce(inside, axis=0) & np.logical_and.reduce(inside_c, axis=0)
    return np.asarray(ok & q4_ok)


def _grid_trig(grid: NDArray[np.floating]) -> tuple[FloatArray, FloatArray]:
    """The sines and cosines of a ψ grid (M,), shaped (1, M) to broadcast over poses."""
    return np.sin(grid)[None, :], np.cos(grid)[None, :]


def feasible_arm_angle_intervals(pose: ArrayLike, gc: tuple[int, int, int],
                                 n_grid: int = 360, n_bisect: int = 24
                                 ) -> list[FloatArray]:
    """Arm-angle intervals [ψ_lo, ψ_hi] inside which every joint respects its limits.

    Each joint is continuous in ψ inside its limits (all limits are below π, so no atan2 wrap
    lies inside a feasible set), so the feasible set is a union of intervals. They are found
    on a uniform grid of ``n_grid`` ψ values over [−π, π) and each end refined by
    ``n_bisect`` bisection steps (to 2π/n_grid/2**n_bisect rad). An interval crossing ±π is
    returned with ψ_hi > π. An interval narrower than the grid step can be missed (only near
    poses where several joints sit at their limits at once).

    Parameters
    ----------
    pose
        Flange poses (base frame), shape (N, 4, 4) or (4, 4).
    gc
        Global configuration (sign q2, sign q4, sign q6).
    n_grid, n_bisect
        Grid size and refinement steps.

    Returns
    -------
    list of ndarray
        Per pose, an array (K, 2) of intervals (rad), K = 0 when the GC cannot reach it.
    """
    t = _as_poses(pose)
    coef = _compact(arm_angle_coefficients(t, gc))
    step = 2.0 * np.pi / n_grid
    grid = -np.pi + step * np.arange(n_grid)
    ok = _feasible(coef, np.broadcast_to(grid, (t.shape[0], n_grid)), _grid_trig(grid))
    nxt = np.roll(ok, -1, axis=1)
    rise_i, rise_j = np.nonzero(~ok & nxt)  # infeasible at j, feasible at j+1: a start
    fall_i, fall_j = np.nonzero(ok & ~nxt)  # feasible at j, infeasible at j+1: an end
    # every boundary, starts then ends, refined together: a start has its feasible side up
    rising = np.concatenate([np.ones(rise_i.size, bool), np.zeros(fall_i.size, bool)])
    lo = grid[np.concatenate([rise_j, fall_j])]
    hi = lo + step
    sub = _take(coef, np.concatenate([rise_i, fall_i]))
    for _ in range(n_bisect):  # bisection steps, vectorised over every boundary
        mid = 0.5 * (lo + hi)
        inside = _feasible(sub, mid) == rising
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    starts, ends = hi[:rise_i.size], lo[rise_i.size:]
    out: list[FloatArray] = []
    for i in range(t.shape[0]):  # per pose: pair the sorted boundaries (few per pose)
        s_i, e_i = np.sort(starts[rise_i == i]), np.sort(ends[fall_i == i])
        if s_i.size == 0:
            out.append(np.array([[-np.pi, np.pi]]) if ok[i].all() else np.empty((0, 2)))
            continue
        e_i = np.where(e_i < s_i[0], e_i + 2.0 * np.pi, e_i)
        e_i = np.sort(e_i)
        out.append(np.stack([s_i, e_i], axis=1))
    return out


#: Arm angles tested per pose and call at most when :func:`_bisect` looks ahead
#: (the cost of one call is then its overhead, not its arithmetic).
BISECT_BATCH = 4096


def _bisect(coef: dict[str, FloatArray], inside: FloatArray, outside: FloatArray,
            n_steps: int) -> tuple[FloatArray, FloatArray]:
    """``n_steps`` bisection steps of [inside, outside] per pose (a feasible, an infeasible ψ).

    Each step tests mid = (inside + outside)/2 and keeps the half with a feasible and an
    infeasible end. Several steps are taken per :func:`_feasible` call: every midpoint
    the next ``depth`` steps can test (2^depth − 1, level by level, each from its own
    interval's ends as the step would compute it) is tested at once, then the path through
    them is followed: the same midpoints, tests and results as one step at a time. The
    intervals of a level are kept side by side, a node k's children at k (its inside, mid)
    and k + 2^level (mid, its outside), so the path's leaf holds the ends reached.
    ``coef``: compact coefficients of the poses.
    """
    rows = np.arange(inside.size)
    done = 0
    while done < n_steps:
        depth = min(n_steps - done, 6, max(1, int(np.log2(BISECT_BATCH / max(rows.size, 1)
                                                          + 1))))
        lo, hi = inside[:, None], outside[:, None]
        levels = []
        for _ in range(depth):
            mid = 0.5 * (lo + hi)
            levels.append(mid)
            lo, hi = np.concatenate((lo, mid), axis=1), np.concatenate((mid, hi), axis=1)
        feasible = _feasible(coef, np.concatenate(levels, axis=1))  # level by level
        node = np.zeros(rows.size, dtype=np.intp)
        for level in range(depth):  # a feasible mid: on to the (mid, outside) child
            node += feasible[rows, 2**level - 1 + node] * 2**level
        inside, outside = lo[rows, node], hi[rows, node]
        done += depth
    return inside, outside


def project_to_feasible_arm_angle(pose: ArrayLike, psi_rad: ArrayLike, gc: GcLike,
                                  margin_rad: float = 0.0, n_grid: int = 360,
                                  n_bisect: int = 16,
                                  direction: ArrayLike | None = None,
                                  coef: dict[str, FloatArray] | None = None) -> FloatArray:
    """Per pose, the nearest arm angle of the feasible set shrunk by ``margin_rad``.

    ψ itself where it lies at least ``margin_rad`` inside the feasible set; otherwise the
    point ``margin_rad`` inside the nearest feasibility boundary (the boundary itself where
    the interval is narrower than that). Moving a just-infeasible ψ and a just-feasible ψ
    both to that point makes the result a *continuous* function of the wanted ψ: a path
    that leaves and re-enters the feasible set has no jump (a margin applied to infeasible
    values only would jump by the margin where the path re-enters). Vectorised over poses.

    The nearest boundary of an infeasible ψ: the nearest feasible point of a ``n_grid`` ψ
    grid (wrapped distance), then bisection between it and its neighbour towards ψ. Of a
    feasible ψ with a joint within ``NEAR_LIMIT_RAD`` of its limit: ψ ± ``margin_rad`` are
    tested, and a boundary between ψ and an infeasible one is found by bisection (a gap
    narrower than the margin beside ψ can be missed).

    Parameters
    ----------
    pose
        Flange poses, shape (N, 4, 4).
    psi_rad
        Wanted arm angles, shape (N,).
    gc
        Global configuration, (3,) or one per pose (N, 3).
    margin_rad, n_grid, n_bisect
        Inward margin, grid size and bisection steps.
    direction
        Optional, per pose: +1 / −1 searches an infeasible ψ's boundary only upwards /
        downwards (0: the nearest either way); see :func:`project_path_to_feasible_arm_angle`.
    coef
        Optional :func:`arm_angle_coefficients` of these poses and GC (not recomputed).

    Returns
    -------
    ndarray
        Arm angles (rad), shape (N,), continuous with ``psi_rad`` (no 2π jumps); NaN where no
        arm angle is feasible.
    """
    t = _as_poses(pose)
    psi = np.broadcast_to(np.asarray(psi_rad, dtype=np.float64), (t.shape[0],)).copy()
    if coef is None:
        coef = arm_angle_coefficients(t, gc)
    return _project(_compact(coef), psi, margin_rad, n_grid, n_bisect, direction)


def near_arm_angle_boundary(pose: ArrayLike, psi_rad: ArrayLike, gc: GcLike,
                            margin_rad: float, coef: dict[str, FloatArray] | None = None
                            ) -> NDArray[np.bool_]:
    """Per pose, whether ψ is infeasible or closer than ``margin_rad`` to a boundary.

    The ψ :func:`project_to_feasible_arm_angle` would move, by its tests (a feasible ψ is
    near when a joint is within ``NEAR_LIMIT_RAD`` of its limit and exactly one of ψ ±
    ``margin_rad`` is infeasible), without the bisection. ``coef``: optional
    :func:`arm_angle_coefficients` of these poses and GC.
    """
    t = _as_poses(pose)
    psi = np.broadcast_to(np.asarray(psi_rad, dtype=np.float64), (t.shape[0],))
    compact = _compact(arm_angle_coefficients(t, gc) if coef is None else coef)
    slack = np.minimum.reduce(Q_LIMIT_RAD - np.abs(_joints_from_coefficients(compact, psi)),
                              axis=-1)
    out = slack < 0.0
    near_limit = ~out & (slack < NEAR_LIMIT_RAD)
    if margin_rad > 0.0 and near_limit.any():
        rows = np.flatnonzero(near_limit)
        sub = _take(compact, rows)
        sides = _feasible(sub, _either_side(psi[rows], margin_rad))
        out[rows] = sides[:, 0] != sides[:, 1]
    return np.asarray(out, dtype=bool)


def _either_side(psi: FloatArray, margin_rad: float) -> FloatArray:
    """ψ − margin and ψ + margin side by side, shape (N, 2), for one :func:`_feasible` call."""
    return np.stack([psi - margin_rad, psi + margin_rad], axis=1)


def coefficients_of_rows(coef: dict[str, FloatArray], rows: NDArray[np.intp]
                         ) -> dict[str, FloatArray]:
    """The :func:`arm_angle_coefficients` of some of their poses (every entry is per pose)."""
    return {key: _rows_of(key, value, rows) for key, value in coef.items()}


def _project(coef: dict[str, FloatArray], psi: FloatArray, margin_rad: float = 0.0,
             n_grid: int = 360, n_bisect: int = 16, direction: ArrayLike | None = None
             ) -> FloatArray:
    """:func:`project_to_feasible_arm_angle` from :func:`_compact` coefficients.

    ``psi`` (N,) is overwritten. Both kinds of moved ψ (near a boundary, beyond it) are
    bisected together.
    """
    slack = np.minimum.reduce(Q_LIMIT_RAD - np.abs(_joints_from_coefficients(coef, psi)),
                              axis=-1)
    ok = slack >= 0.0
    # rows to bisect: ``inside`` feasible, ``outside`` not, ``inward`` = sign(inside − outside)
    rows_list, inside_list, outside_list, inward_list = [], [], [], []
    # feasible, but closer than the margin to a boundary: only where a joint is within
    # NEAR_LIMIT_RAD of its limit (0.25° of ψ moves a joint by less, away from singularities)
    near_limit = ok & (slack < NEAR_LIMIT_RAD)
    if margin_rad > 0.0 and near_limit.any():
        good = np.flatnonzero(near_limit)
        sub = _take(coef, good)
        below, above = _feasible(sub, _either_side(psi[good], margin_rad)).T
        near = below != above  # one side infeasible (both: an interval narrower than 2 m)
        if near.any():
            rows = good[near]
            outward = np.where(above[near], -1.0, 1.0)  # towards the infeasible side
            rows_list.append(rows)
            inside_list.append(psi[rows])
            outside_list.append(psi[rows] + outward * margin_rad)
            inward_list.append(-outward)
    found = np.ones(0, dtype=bool)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        sub = _take(coef, bad)
        step = 2.0 * np.pi / n_grid
        grid = -np.pi + step * np.arange(n_grid)
        feasible = _feasible(sub, np.broadcast_to(grid, (bad.size, n_grid)), _grid_trig(grid))
        dist = wrap_angle(grid[None, :] - psi[bad, None])
        if direction is not None:  # a forced search direction: distances up or down, < 2π
            forced = np.broadcast_to(np.asarray(direction, dtype=np.float64),
                                     (psi.shape[0],))[bad, None]
            up = np.mod(grid[None, :] - psi[bad, None], 2.0 * np.pi)
            dist = np.where(forced > 0, up, np.where(forced < 0, up - 2.0 * np.pi, dist))
        dist_masked = np.where(feasible, np.abs(dist), np.inf)
        j = np.argmin(dist_masked, axis=1)
        index = np.arange(bad.size)
        d = dist[index, j]
        found = np.isfinite(dist_masked[index, j])
        inward = np.sign(d)  # from the wanted ψ towards the feasible point
        inside = psi[bad] + d  # feasible, continuous with the wanted ψ
        rows_list.append(bad)
        inside_list.append(inside)
        outside_list.append(inside - inward * np.minimum(step, np.abs(d)))
        inward_list.append(inward)
    if not rows_list:
        return psi
    rows = np.concatenate(rows_list)
    sub = _take(coef, rows)
    inside, _ = _bisect(sub, np.concatenate(inside_list),
                        np.concatenate(outside_list), n_bisect)
    moved = inside + np.concatenate(inward_list) * margin_rad  # margin inside the boundary
    result = np.where(_feasible(sub, moved), moved, inside)
    n_found = found.size
    if n_found:  # the last rows are the infeasible ψ: NaN where no grid point is feasible
        result[-n_found:] = np.where(found, result[-n_found:], np.nan)
    psi[rows] = result
    return np.asarray(psi, dtype=np.float64)


def project_path_to_feasible_arm_angle(pose: ArrayLike, psi_rad: ArrayLike, gc: GcLike,
                                       margin_rad: float = 0.0,
                                       coef: dict[str, FloatArray] | None = None,
                                       n_bisect: int = 16) -> FloatArray:
    """:func:`project_to_feasible_arm_angle` along a path, without hopping between intervals.

    Sample by sample the nearest boundary can switch from the interval the path left to the
    one across the infeasible gap (where the wanted ψ passes the gap's middle): a jump of the
    joints. Within each run of consecutive moved samples the side of the run's first sample
    (the boundary the path crossed) is kept. A path whose wanted ψ crosses a whole gap still
    jumps where it re-enters (the joint-step check refuses it).

    Parameters
    ----------
    pose
        Flange poses along the path, shape (N, 4, 4).
    psi_rad
        Wanted arm angles, shape (N,).
    gc
        Global configuration.
    margin_rad
        Inward margin.
    coef
        Optional :func:`arm_angle_coefficients` of these poses and GC (not recomputed).
    n_bisect
        Bisection steps of a boundary (to 2π/360/2**n_bisect rad).

    Returns
    -------
    ndarray
        Arm angles (rad), shape (N,); NaN where no arm angle is feasible.
    """
    psi = np.asarray(psi_rad, dtype=np.float64).ravel()
    compact = _compact(arm_angle_coefficients(pose, gc) if coef is None else coef)
    out = _project(compact, psi.copy(), margin_rad, n_bisect=n_bisect)
    side = np.sign(np.nan_to_num(out - psi))
    moved = side != 0
    if not moved.any():
        return out
    starts = np.flatnonzero(moved & ~np.concatenate([[False], moved[:-1]]))
    run = np.cumsum(np.isin(np.arange(psi.size), starts)) - 1  # run index of every sample
    wanted_side = np.where(moved, side[starts][np.maximum(run, 0)], 0.0)
    hop = moved & (side != wanted_side)
    if hop.any():
        rows = np.flatnonzero(hop)
        out[rows] = _project(_take(compact, rows), psi[rows], margin_rad,
                             n_bisect=n_bisect, direction=wanted_side[rows])
    return out
