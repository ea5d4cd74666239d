"""Forward kinematics and arm reading of several recordings at once, against one at a time.

``forward_kinematics_batch`` stacks the frames of recordings of one skeleton: each
recording's world poses must be the joint-by-joint reference of
``tests/io/test_bvh_fk_levels.py`` of that recording alone, bit for bit (every step is per
frame). ``read_bvh_recordings`` must give what ``read_recording`` gives for each file — the
same arrays bit for bit, the same notes, the same error for a file it refuses.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.config import Config
from pipeline.errors import InputError
from pipeline.io import bvh
from pipeline.io.bvh import (
    BvhRecording,
    forward_kinematics,
    forward_kinematics_batch,
    make_skeleton,
    parse_bvh,
)
from pipeline.io.recording import BvhRequest, read_bvh_recordings, read_recording
from tests.io.test_bvh_fk_levels import CHANNELS, fk_joint_by_joint
from tests.io.test_recording import mirrored, moving_arms, skeleton, write


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 1), CHANNELS), min_size=1, max_size=8),
       st.lists(st.integers(1, 25), min_size=1, max_size=5), st.integers(1, 9),
       st.integers(0, 2**32 - 1))
def test_batched_fk_is_each_recordings_own_fk(joints, lengths, block, seed) -> None:
    """Random trees and channel layouts, recordings of different lengths, frame blocks
    (of the stacked frames) that straddle the recordings."""
    rng = np.random.default_rng(seed)
    rows = [(f"j{i}", -1 if i == 0 else min(int(where * i), i - 1), tuple(rng.uniform(-1, 1, 3)),
             chans) for i, (where, chans) in enumerate(joints)]
    sk = make_skeleton(rows)
    recs = [BvhRecording(f"t{k}.bvh", sk, 1 / 120, rng.uniform(-180, 180, (n, sk.n_channels)))
            for k, n in enumerate(lengths)]
    wanted = [len(rows) - 1, 0]
    old = bvh.FK_BLOCK_FRAMES
    try:
        bvh.FK_BLOCK_FRAMES = block
        poses = forward_kinematics_batch(recs, wanted)
        root_turns = forward_kinematics_batch(recs, wanted, rotation_joints=[0])
    finally:
        bvh.FK_BLOCK_FRAMES = old
    assert len(poses) == len(recs) == len(root_turns)
    for rec, (p, r), (p0, r0) in zip(recs, poses, root_turns, strict=True):
        ep, er = fk_joint_by_joint(rec, wanted)
        assert p.shape == ep.shape and r.shape == er.shape
        assert p.tobytes() == ep.tobytes() and r.tobytes() == er.tobytes()
        # only the root's rotations (joint 0 is wanted[1]); the positions unchanged
        assert r0.shape == (rec.n_frames, 1, 3, 3) and r0.tobytes() == er[:, 1:].tobytes()
        assert p0.tobytes() == ep.tobytes()


def test_recordings_of_another_skeleton_are_refused() -> None:
    a = make_skeleton([("a", -1, (0, 1, 0), bvh.ROOT_CHANNELS)])
    b = make_skeleton([("a", -1, (0, 2, 0), bvh.ROOT_CHANNELS)])  # another OFFSET
    values = np.zeros((3, 6))
    with pytest.raises(ValueError, match="another skeleton"):
        forward_kinematics_batch([BvhRecording("a.bvh", a, 0.01, values),
                                  BvhRecording("b.bvh", b, 0.01, values)], [0])
    assert forward_kinematics_batch([], [0]) == []
    with pytest.raises(ValueError, match=r"rotation joints \[1\] are not among"):
        forward_kinematics(BvhRecording("c.bvh", make_skeleton(
            [("a", -1, (0, 1, 0), bvh.ROOT_CHANNELS), ("b", 0, (1, 0, 0), bvh.JOINT_CHANNELS)]),
            0.01, np.zeros((2, 9))), [0], rotation_joints=[1])


def same_arm(a, b) -> None:
    """Every field equal; arrays bit for bit."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert x is not None and y is not None, f.name
            assert x.shape == y.shape and x.dtype == y.dtype, f.name
            assert x.tobytes() == y.tobytes(), f.name
        else:
            assert x == y, f.name


def test_batched_read_is_read_recording_of_each(tmp_path: Path) -> None:
    """Right and left arms, different lengths, a declared up axis, a file without a right
    arm (refused with the same message) and a file of another skeleton (legs removed)."""
    sk, sk_short = skeleton(), skeleton(legs=False)
    files = [write(tmp_path, "a.bvh", sk, moving_arms(sk, 120, seed=1)),
             write(tmp_path, "b.bvh", sk, mirrored(sk, moving_arms(sk, 90, seed=2))),
             write(tmp_path, "c.bvh", sk_short, moving_arms(sk_short, 60, seed=3)),
             write(tmp_path, "d.bvh", sk, moving_arms(sk, 75, seed=4))]
    other = make_skeleton([("Hips", -1, (0, 1, 0), bvh.ROOT_CHANNELS),
                           ("Head", 0, (0, 0.5, 0), bvh.JOINT_CHANNELS)])
    files.append(write(tmp_path, "e.bvh", other, np.zeros((10, other.n_channels))))
    options = [("right", None), ("left", None), ("right", None), ("right", "+z"),
               ("right", None)]
    config = Config()
    requests = [BvhRequest(str(p), parse_bvh(p, p.read_bytes()), arm=arm, up_axis=up)
                for p, (arm, up) in zip(files, options, strict=True)]
    got = read_bvh_recordings(requests, config)
    assert len(got) == len(files)
    for p, (arm, up), result in zip(files, options, got, strict=True):
        try:
            expected = read_recording(p, "bvh", config, arm=arm, up_axis=up)
        except InputError as exc:
            assert isinstance(result, InputError)
            assert str(result) == str(exc)
            continue
        assert not isinstance(result, InputError)
        same_arm(result, expected)
    assert isinstance(got[-1], InputError) and "no right arm" in str(got[-1])
