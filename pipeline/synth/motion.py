"""Planted motion model of one reach: profiles (eq. 11–13), Φ-window placement, arm IK.

Everything here is pure NumPy, vectorised over frames (and over trials where the inputs are
per-trial arrays). Angles in radians, lengths in metres, times in seconds.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

Array = NDArray[np.float64]


def minimum_jerk_fraction(tau: ArrayLike) -> Array:
    """Position fraction of a minimum-jerk movement, 10τ³ − 15τ⁴ + 6τ⁵ (integral of eq. 13).

    τ = t/T_P is clipped to [0, 1]; the speed profile is symmetric, peak at τ = 1/2.
    Independent copy of eq. 13, the generator's oracle; do not import from pipeline.domain
    (the planted truth must not be computed by the code under test).
    """
    t = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    return np.asarray(t**3 * (10.0 - 15.0 * t + 6.0 * t**2))


def cosine_bell_fraction(x: ArrayLike) -> Array:
    """Fraction completed by a cosine-bell velocity profile (eq. 11–12), x − sin(2πx)/(2π).

    x = (t − t_on)/T is clipped to [0, 1]; the velocity (1 − cos 2πx)/T is a single bell.
    Independent copy of eq. 11–12, the generator's oracle; do not import from
    pipeline.domain (the planted truth must not be computed by the code under test).
    """
    u = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return np.asarray(u - np.sin(2.0 * np.pi * u) / (2.0 * np.pi))


def saturating_ratio(r_d: ArrayLike, r0: float, r_sat: float, r_d_sat: float) -> Array:
    """Planted R_Φ(R_d): r0 + (r_sat − r0)·min(R_d / R_d,sat, 1) (paper Fig. 6 shape)."""
    rd = np.maximum(np.asarray(r_d, dtype=np.float64), 0.0)
    return np.asarray(r0 + (r_sat - r0) * np.minimum(rd / r_d_sat, 1.0))


def step_ratio(r_d: ArrayLike, r0: float, r_sat: float, r_d_sat: float) -> Array:
    """Planted R_Φ(R_d) of Fig. 8's switch: r0 below R_d,sat, r_sat at and above it."""
    rd = np.asarray(r_d, dtype=np.float64)
    return np.asarray(np.where(rd >= r_d_sat, r_sat, r0))


def planted_ratio(r_d: ArrayLike, relation: tuple[float, float, float], form: str,
                  offset: ArrayLike, bounds: tuple[float, float]) -> Array:
    """R_Φ of one phase from its planted relation and a trial's scatter ``offset``.

    ``form`` ``"saturating"``: clip(:func:`saturating_ratio` + offset, *bounds);
    ``"step"``: clip(r0 + offset, *bounds) below r_d_sat and exactly r_sat at and above it
    (Φ lasts the phase; :func:`step_ratio` without the scatter).
    """
    rd = np.asarray(r_d, dtype=np.float64)
    scatter = np.asarray(offset, dtype=np.float64)
    if form == "saturating":
        return np.clip(saturating_ratio(rd, *relation) + scatter, *bounds)
    if form == "step":
        r0, r_sat, r_d_sat = relation
        return np.asarray(np.where(rd >= r_d_sat, r_sat, np.clip(r0 + scatter, *bounds)))
    raise ValueError(f"unknown relation form {form!r} (expected saturating or step)")


def solve_phase_ratios(
    r_d: ArrayLike,
    relation_1: tuple[float, float, float],
    relation_2: tuple[float, float, float],
    offset_1: ArrayLike,
    offset_2: ArrayLike,
    bounds: tuple[float, float] = (0.2, 1.0),
    fixed_1: ArrayLike | None = None,
    iterations: int = 60,
    fixed_2: ArrayLike | None = None,
    forms: tuple[str, str] = ("saturating", "saturating"),
    root_draw: ArrayLike | None = None,
) -> tuple[Array, Array, Array]:
    """Per-phase Φ ratios consistent with the R_d they produce (vectorised bisection).

    With one cosine-bell Φ window starting at t0 + (1 − R_Φ1)·T1 and ending at
    t0 + T1 + R_Φ2·T2, and T1 = T2 (minimum-jerk P), the share of ΔΦ done in phase 1 is
    g(x) = x − sin(2πx)/(2π) with x = R_Φ1/(R_Φ1 + R_Φ2); ΔP1 = ΔP/2, so (eq. 7)
    R_d1 = 2·g(x)·R_d and R_d2 = 2·R_d − R_d1. The planted relations are
    R_Φi = clip(relation_i(R_di) + offset_i, *bounds) (:func:`planted_ratio`). This solves
    h(R_d1) = R_d1 − 2·R_d·g(x(R_d1)) = 0 on [0, 2·R_d], where h changes sign.

    A step relation (Fig. 8's switch) makes h jump down where R_d1 reaches its R_d,sat
    (R_Φ1 jumps up) or R_d2 = 2·R_d − R_d1 falls below its own (R_Φ2 jumps down). Between
    those breaks h is continuous, so each piece (a, b) with h(a⁺) ≤ 0 < h(b⁻) holds a root —
    at least one piece does (h(0) < 0 < h(2·R_d), only downward jumps), and two or three do
    when the movement can lie on either side of a switch (Φ lasting phase 1 moves ΔΦ into
    it and so raises R_d1 itself). ``root_draw`` u picks the ⌊u·k⌋-th of the k consistent
    roots in ascending order, so that both sides of the switch are populated.

    Parameters
    ----------
    r_d
        Whole-movement R_d per trial, shape (n,).
    relation_1, relation_2
        (r0, r_sat, r_d_sat) of :func:`saturating_ratio` for phases 1 and 2.
    offset_1, offset_2
        Individual scatter (participant + trial) added to the relation, shape (n,).
    bounds
        Clip range of R_Φ1 and R_Φ2.
    fixed_1
        Optional R_Φ1 per trial that replaces relation 1 where finite (NaN elsewhere), e.g.
        a Φ window that starts together with a late hand rotation.
    iterations
        Bisection steps.
    fixed_2
        The same for R_Φ2, e.g. 1 for a Φ window that lasts to the end of the movement.
    forms
        :func:`planted_ratio` form of relations 1 and 2 (``"saturating"`` or ``"step"``).
    root_draw
        Uniform [0, 1) per trial choosing among consistent roots (step forms only; None:
        the smallest).

    Returns
    -------
    r_phi1, r_phi2, r_d1
        Shape (n,) each; R_d2 = 2·R_d − R_d1.
    """
    rd = np.asarray(r_d, dtype=np.float64)
    o1 = np.broadcast_to(np.asarray(offset_1, dtype=np.float64), rd.shape)
    o2 = np.broadcast_to(np.asarray(offset_2, dtype=np.float64), rd.shape)
    fixed, fixed2 = (np.full(rd.shape, np.nan) if f is None
                     else np.broadcast_to(np.asarray(f, dtype=np.float64), rd.shape)
                     for f in (fixed_1, fixed_2))

    def ratios(rd1: Array) -> tuple[Array, Array]:
        r1 = planted_ratio(rd1, relation_1, forms[0], o1, bounds)
        r1 = np.where(np.isfinite(fixed), fixed, r1)
        r2 = planted_ratio(2.0 * rd - rd1, relation_2, forms[1], o2, bounds)
        r2 = np.where(np.isfinite(fixed2), fixed2, r2)
        return r1, r2

    def h_of(rd1: Array) -> Array:
        r1, r2 = ratios(rd1)
        return np.asarray(rd1 - 2.0 * rd * cosine_bell_fraction(r1 / (r1 + r2)))

    def bisect(lo: Array, hi: Array) -> Array:
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            positive = h_of(mid) > 0.0
            hi = np.where(positive, mid, hi)
            lo = np.where(positive, lo, mid)
        return np.asarray(0.5 * (lo + hi))

    top = 2.0 * rd
    if forms == ("saturating", "saturating"):
        rd1 = bisect(np.zeros_like(rd), top)
    else:
        breaks = [np.full(rd.shape, relation_1[2])] if forms[0] == "step" else []
        breaks += [top - relation_2[2]] if forms[1] == "step" else []
        edges = np.sort(np.stack([np.zeros_like(rd), *(np.clip(b, 0.0, top) for b in breaks),
                                  top]), axis=0)  # (pieces + 1, n)
        # just inside each piece: R_Φ1 switches at R_d1 = R_d,sat (>=), R_Φ2 at
        # R_d1 = 2·R_d − R_d,sat (R_d2 >=), so an end belongs to one piece or the other
        inset = 1e-12 * np.maximum(top, 1.0)
        start, end = edges[:-1] + inset, edges[1:] - inset
        consistent = (end > start) & (h_of(start) <= 0.0) & (h_of(end) > 0.0)
        roots = bisect(start, end)
        u = np.zeros(rd.shape) if root_draw is None else np.asarray(root_draw, np.float64)
        k = consistent.sum(axis=0)
        rank = np.minimum(np.floor(u * k), np.maximum(k - 1, 0))
        pick = np.argmax(consistent & (np.cumsum(consistent, axis=0) == rank + 1), axis=0)
        rd1 = np.where(k > 0, np.take_along_axis(roots, pick[None], axis=0)[0], 0.0)
    r1, r2 = ratios(rd1)
    # report the R_d1 the final ratios realise exactly (differs from rd1 by < 2^-60 · R_d)
    rd1 = 2.0 * rd * cosine_bell_fraction(r1 / (r1 + r2))
    return r1, r2, rd1


def hamp_from_windows(t_start: float, t_end: float, windows: dict[str, tuple[float, float]],
                      min_segment_s: float) -> str:
    """The HAMP an ideal observer sees in [t_start, t_end] given element windows.

    ``windows`` maps ``"Φ"``, ``"P"``, ``"O"`` to (on, off) times. The frame types are the
    active sets in the order Φ, P, O; adjacent equal types merge; then, while a segment is
    shorter than ``min_segment_s`` and there is more than one, the shortest such segment is
    merged into its longer neighbour (and equal neighbours merge again).

    Independent copy of the HAMP labelling of eq. 1 (types in the order Φ, P, O, adjacent
    equal types merged, joined by ``-``), the generator's oracle; do not import from
    pipeline.domain (the planted truth must not be computed by the code under test).
    """
    edges = {t_start, t_end}
    for on, off in windows.values():
        edges.update(t for t in (on, off) if t_start < t < t_end)
    cuts = sorted(edges)
    kinds: list[str] = []
    durations: list[float] = []
    for a, b in itertools.pairwise(cuts):
        mid = 0.5 * (a + b)
        kinds.append("".join(k for k in ("Φ", "P", "O") if windows[k][0] <= mid < windows[k][1]))
        durations.append(b - a)
    kinds, durations = _merge_equal(kinds, durations)
    while len(kinds) > 1 and min(durations) < min_segment_s:
        i = int(np.argmin(durations))
        left = durations[i - 1] if i > 0 else -1.0
        right = durations[i + 1] if i + 1 < len(kinds) else -1.0
        durations[i - 1 if left >= right else i + 1] += durations[i]
        del kinds[i], durations[i]
        kinds, durations = _merge_equal(kinds, durations)
    return "-".join(k for k in kinds if k)


def _merge_equal(kinds: list[str], durations: list[float]) -> tuple[list[str], list[float]]:
    """Adjacent equal types merged, their durations summed (the oracle's own merge, eq. 1)."""
    out_k: list[str] = []
    out_d: list[float] = []
    for k, d in zip(kinds, durations, strict=True):
        if out_k and out_k[-1] == k:
            out_d[-1] += d
        else:
            out_k.append(k)
            out_d.append(d)
    return out_k, out_d


def elbow_position(s: ArrayLike, w: ArrayLike, phi_rad: ArrayLike, upper_arm_m: float,
                   forearm_m: float, up: ArrayLike) -> Array:
    """Elbow E from S, W and the swivel angle Φ, inverse of ``swivel_angle``.

    E lies on the circle of the arm triangle about SW: centre C = S + c·u with
    c = (L1² − L2² + d²)/(2d), radius √(L1² − c²); E = C + r·(cos Φ·r_ref + sin Φ·(u × r_ref)),
    r_ref the downward vertical projected on the plane ⟂ u.

    Parameters
    ----------
    s, w
        Shoulder and wrist, shape (N, 3) (or broadcastable), metres.
    phi_rad
        Swivel angle, shape (N,).
    upper_arm_m, forearm_m
        L1 = |SE| and L2 = |EW|.
    up
        Up direction, shape (3,).

    Raises
    ------
    ValueError
        When a wrist is out of reach (|SW| ≥ L1 + L2 or ≤ |L1 − L2|) or SW is vertical.
    """
    s_ = np.asarray(s, dtype=np.float64)
    w_ = np.asarray(w, dtype=np.float64)
    phi = np.asarray(phi_rad, dtype=np.float64)
    up_ = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    sw = w_ - s_
    d = np.linalg.norm(sw, axis=-1)
    if np.any(d >= upper_arm_m + forearm_m) or np.any(d <= abs(upper_arm_m - forearm_m)):
        raise ValueError(f"wrist out of reach: |SW| in [{d.min():.4f}, {d.max():.4f}] m, "
                         f"arm {upper_arm_m:.4f} + {forearm_m:.4f} m")
    u = sw / d[..., None]
    down = -up_
    r_ref = down - np.sum(down * u, axis=-1, keepdims=True) * u
    norm = np.linalg.norm(r_ref, axis=-1)
    if np.any(norm < 1e-6):
        raise ValueError("shoulder–wrist line vertical: swivel reference undefined")
    r_ref = r_ref / norm[..., None]
    c = (upper_arm_m**2 - forearm_m**2 + d**2) / (2.0 * d)
    radius = np.sqrt(upper_arm_m**2 - c**2)
    r_e = np.cos(phi)[..., None] * r_ref + np.sin(phi)[..., None] * np.cross(u, r_ref)
    return np.asarray(s_ + c[..., None] * u + radius[..., None] * r_e)


def hinge_frames(s: ArrayLike, e: ArrayLike, w: ArrayLike) -> tuple[Rotation, Rotation]:
    """World rotations of the upper arm and forearm with the elbow as a pure hinge.

    Each segment's local −x axis points along the bone (the Motive rest pose: right arm
    toward −X), its local y axis is the hinge axis n = (E − S) × (W − E) normalised, and
    z = x × y. The forearm's rotation relative to the upper arm is then a rotation about
    local y only (the elbow flexion).
    """
    s_, e_, w_ = (np.asarray(x, dtype=np.float64) for x in (s, e, w))
    a = e_ - s_
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    b = w_ - e_
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    n = np.cross(a, b)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)

    def frame(x_axis: Array) -> Rotation:
        z_axis = np.cross(x_axis, n)
        return Rotation.from_matrix(np.stack([x_axis, n, z_axis], axis=-1))

    return frame(-a), frame(-b)


def hand_rotation(direction: ArrayLike, hinge_axis: ArrayLike, roll_rad: ArrayLike) -> Rotation:
    """Hand orientation O whose local −x axis is ``direction`` (wrist → fingertip).

    Local y is the hinge axis projected ⟂ direction, then turned by ``roll_rad`` about the
    direction (pronation / supination relative to the forearm).
    """
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    n = np.asarray(hinge_axis, dtype=np.float64)
    y0 = n - np.sum(n * d, axis=-1, keepdims=True) * d
    y0 /= np.linalg.norm(y0, axis=-1, keepdims=True)
    x_axis = -d
    z0 = np.cross(x_axis, y0)
    roll = np.asarray(roll_rad, dtype=np.float64)[..., None]
    y_axis = np.cos(roll) * y0 + np.sin(roll) * z0
    z_axis = np.cross(x_axis, y_axis)
    return Rotation.from_matrix(np.stack([x_axis, y_axis, z_axis], axis=-1))
