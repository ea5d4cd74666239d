"""Per-frame values of several recordings at once, against each recording alone (bit for bit).

The reference below is the per-recording computation written out from the primitives
(paper eq. 1 through ``swivel_angle``, the quaternion of the wrist rotation, the zero-lag
low-pass of F, O and Φ over the span, the three speeds): ``arm_frame_columns_batch`` stacks
the frames of all recordings for the per-frame steps and filters spans of one length
together, so each of its results must equal the reference of that recording alone — the
same float64 bits, nothing bleeding across recordings. The quality statistics taken over a
stack of lengths must equal numpy's median and percentile of each length alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline.kinematics import quality
from pipeline.kinematics.arm_frames import ArmTrack, arm_frame_columns, arm_frame_columns_batch
from pipeline.kinematics.rotations import make_sign_continuous, quaternion_from_matrix
from pipeline.kinematics.signals import (
    angular_speed,
    fill_gaps,
    linear_speed,
    lowpass_zero_lag,
    scalar_speed,
)
from pipeline.kinematics.swivel import phi_conditioned, swivel_angle

CUTOFF_HZ, ORDER, FLEX, TILT = 6.0, 2, 5.0, 5.0


def reference(t: ArmTrack) -> dict[str, Any]:
    """The columns of one recording, step by step (docs/method.md §Filtering and speeds)."""
    n = t.shoulder.shape[0]
    first, last = t.span if t.span is not None else (0, n - 1)
    inside = slice(first, last + 1)
    q = make_sign_continuous(quaternion_from_matrix(t.wrist_rotation))
    phi = swivel_angle(t.shoulder, t.elbow, t.wrist, t.up)
    cond = phi_conditioned(t.shoulder, t.elbow, t.wrist, t.up, min_elbow_flexion_deg=FLEX,
                           min_sw_tilt_deg=TILT) & np.isfinite(phi)
    phi_in = np.where(cond[inside], phi[inside], np.nan)
    ok = np.isfinite(phi_in)
    if ok.any():
        phi_in[ok] = np.unwrap(phi_in[ok])
    parts = [t.fingertip[inside], q[inside]] + ([fill_gaps(phi_in)[:, None]] if ok.any() else [])
    f = lowpass_zero_lag(np.hstack(parts), t.frame_time_s, CUTOFF_HZ, ORDER)
    q_f = f[:, 3:7] / np.linalg.norm(f[:, 3:7], axis=1, keepdims=True)
    speeds = {"p_speed_mps": linear_speed(f[:, :3], t.frame_time_s),
              "phi_speed_radps": scalar_speed(f[:, 7] if f.shape[1] > 7 else phi_in,
                                              t.frame_time_s),
              "o_speed_radps": angular_speed(q_f, t.frame_time_s)}
    out: dict[str, Any] = {"q_w": q[:, 0], "q_z": q[:, 3], "phi_rad": phi,
                           "phi_conditioned": cond, "f_x": t.fingertip[:, 0]}
    for name, v in speeds.items():
        column = np.full(n, np.nan)
        column[inside] = v
        out[name] = column
    out["phi_speed_radps"][~cond] = np.nan
    return out


def track(rng: np.random.Generator, n: int, dt: float, up: str, span: bool) -> ArmTrack:
    """A bent arm (m) whose elbow turns about SW by up to a few turns (Φ unwrapped beyond
    ±π, from a random start), with one straight-arm frame where Φ is undefined."""
    t = np.arange(n) * dt
    s = np.zeros((n, 3)) + rng.normal(0, 0.01, 3)
    w = s + np.array([0.3, -0.3, 0.2]) + 0.02 * np.stack([np.sin(t), np.cos(t), t], axis=1)
    u = (w - s) / np.linalg.norm(w - s, axis=1, keepdims=True)
    a = np.cross(u, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = np.cross(u, a)
    theta = rng.uniform(-np.pi, np.pi) + rng.uniform(-8, 8) * np.pi * t / max(t[-1], dt)
    e = (s + w) / 2 + 0.12 * (np.cos(theta)[:, None] * a + np.sin(theta)[:, None] * b)
    if n > 6:
        e[n // 2] = (s[n // 2] + w[n // 2]) / 2  # a straight arm: Φ undefined there
    f = w + np.array([0.1, 0.0, 0.05])
    rot = Rotation.from_rotvec(np.stack([np.sin(t), np.cos(2 * t), t], axis=1)).as_matrix()
    vec = {"+y": [0.0, 1.0, 0.0], "+z": [0.0, 0.0, 1.0]}[up]
    first, last = (min(2, n - 1), max(min(2, n - 1), n - 3)) if span else (0, n - 1)
    interpolated = rng.random(n) < 0.1
    return ArmTrack(s, e, w, f, rot, dt, np.array(vec), (first, last), interpolated)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.integers(2, 60), st.sampled_from([1 / 120, 1 / 100]),
                          st.sampled_from(["+y", "+z"]), st.booleans()),
                min_size=1, max_size=6), st.integers(0, 2**32 - 1))
def test_batch_is_each_recording_alone(specs, seed) -> None:
    """Recordings of equal and different lengths, frame times, up axes and spans."""
    rng = np.random.default_rng(seed)
    tracks = [track(rng, n, dt, up, span) for n, dt, up, span in specs]
    got = arm_frame_columns_batch(tracks, cutoff_hz=CUTOFF_HZ, order=ORDER,
                                  min_elbow_flexion_deg=FLEX, min_sw_tilt_deg=TILT)
    for t, columns in zip(tracks, got, strict=True):
        assert not isinstance(columns, ValueError)
        for name, expected in reference(t).items():
            assert columns[name].tobytes() == np.asarray(expected).tobytes(), name
        single = arm_frame_columns(t.shoulder, t.elbow, t.wrist, t.fingertip, t.wrist_rotation,
                                   frame_time_s=t.frame_time_s, up=t.up, cutoff_hz=CUTOFF_HZ,
                                   order=ORDER, span=t.span, interpolated=t.interpolated,
                                   min_elbow_flexion_deg=FLEX, min_sw_tilt_deg=TILT)
        assert list(single) == list(columns)
        for name in single:
            assert single[name].tobytes() == columns[name].tobytes(), name


def test_a_bad_recording_gets_its_error_and_the_others_their_values() -> None:
    rng = np.random.default_rng(4)
    good, bad_span, slow = (track(rng, 40, 1 / 120, "+y", False),
                            track(rng, 40, 1 / 120, "+y", False),
                            track(rng, 40, 1 / 10, "+y", False))  # Nyquist 5 Hz < 6 Hz
    bad_span = ArmTrack(**{**bad_span.__dict__, "span": (10, 40)})
    got = arm_frame_columns_batch([bad_span, good, slow], cutoff_hz=CUTOFF_HZ, order=ORDER,
                                  min_elbow_flexion_deg=FLEX, min_sw_tilt_deg=TILT)
    assert isinstance(got[0], ValueError) and "span (10, 40)" in str(got[0])
    assert isinstance(got[2], ValueError) and "Nyquist" in str(got[2])
    assert not isinstance(got[1], ValueError)
    assert got[1]["p_speed_mps"].tobytes() == reference(good)["p_speed_mps"].tobytes()
    with pytest.raises(ValueError, match="Nyquist"):
        arm_frame_columns(slow.shoulder, slow.elbow, slow.wrist, slow.fingertip,
                          slow.wrist_rotation, frame_time_s=0.1, up=slow.up,
                          cutoff_hz=CUTOFF_HZ, order=ORDER)
    assert arm_frame_columns_batch([], cutoff_hz=None, order=ORDER) == []


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 40), min_size=1, max_size=3), st.integers(0, 2**32 - 1))
def test_length_statistics_are_numpys_of_each_length(sizes, seed) -> None:
    """Equal sizes go through one stacked call, others one by one; both are numpy's own."""
    rng = np.random.default_rng(seed)
    lengths = [rng.choice([0.3, 0.31, 0.29], n) + rng.normal(0, 0.01, n) for n in sizes]
    if len(sizes) > 1 and rng.random() < 0.5:  # equal sizes: the stacked path
        lengths = [rng.normal(0.3, 0.01, sizes[0]) for _ in sizes]
    for x, (median, p1, p99) in zip(lengths, quality._length_stats(lengths), strict=True):
        if not x.size:
            assert np.isnan([median, p1, p99]).all()
            continue
        a, b = np.percentile(x, [1.0, 99.0])
        assert (median, p1, p99) == (float(np.median(x)), float(a), float(b))
