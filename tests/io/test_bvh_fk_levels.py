"""Forward kinematics by depth levels against the same maths joint by joint (bit for bit).

The reference below is forward kinematics written out one joint at a time, each rotation
channel applied to the parent's world rotation as a column mix ``R ← R @ R_axis(θ)`` and
``p = p_parent + R_parent @ t_local`` (docs/method.md §Swivel angle; the reader's maths
before it evaluated all joints of a level together). The level-wise function must give the
same float64 bits: the same operations on every element, only grouped differently.
"""

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.io import bvh
from pipeline.io.bvh import BvhRecording, forward_kinematics, make_skeleton, read_bvh
from tests.shared_data import SHARED_DATA

BVH_DIR = SHARED_DATA / "bvh"
BVH_FILES = sorted(BVH_DIR.rglob("*.bvh")) if BVH_DIR.is_dir() else []
AXIS = {"X": 0, "Y": 1, "Z": 2}


def fk_joint_by_joint(rec: BvhRecording, joints: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """World positions (N, K, 3) and rotations (N, K, 3, 3), one joint after another."""
    sk, values = rec.skeleton, rec.values
    n = values.shape[0]
    needed: set[int] = set()
    for j in joints:
        while j >= 0 and j not in needed:
            needed.add(j)
            j = int(sk.parents[j])
    world_p: dict[int, np.ndarray] = {}
    world_r: dict[int, np.ndarray] = {}
    for j in sorted(needed):
        start = int(sk.channel_start[j])
        t: list[Any] = [float(v) for v in sk.offsets[j]]
        for i, c in enumerate(sk.channels[j]):
            if c.endswith("position"):
                t[AXIS[c[0]]] = values[:, start + i]
        parent = int(sk.parents[j])
        if parent < 0:
            p = np.empty((3, n))
            for axis in range(3):
                p[axis] = t[axis]
            r = np.repeat(np.eye(3)[:, :, None], n, axis=2)
        else:
            rp = world_r[parent]
            p = world_p[parent] + (rp[:, 0] * t[0] + rp[:, 1] * t[1] + rp[:, 2] * t[2])
            r = rp.copy()
        for i, c in enumerate(sk.channels[j]):
            if c.endswith("rotation"):
                theta = np.radians(values[:, start + i])
                cos, sin = np.cos(theta), np.sin(theta)
                a, b = (AXIS[c[0]] + 1) % 3, (AXIS[c[0]] + 2) % 3
                col_a = r[:, a] * cos
                col_a += r[:, b] * sin
                r[:, b] *= cos
                r[:, b] -= r[:, a] * sin
                r[:, a] = col_a
        world_p[j], world_r[j] = p, r
    return (np.stack([world_p[j].T for j in joints], axis=1),
            np.stack([np.moveaxis(world_r[j], 2, 0) for j in joints], axis=1))


def assert_bits(rec: BvhRecording, joints: list[int]) -> None:
    p, r = forward_kinematics(rec, joints)
    ep, er = fk_joint_by_joint(rec, joints)
    assert p.shape == ep.shape and r.shape == er.shape
    assert p.flags.c_contiguous and r.flags.c_contiguous
    assert p.tobytes() == ep.tobytes() and r.tobytes() == er.tobytes()


@pytest.mark.skipif(not BVH_FILES, reason=f"shared BVH samples not found at {BVH_DIR}")
@pytest.mark.parametrize("path", BVH_FILES, ids=lambda p: p.relative_to(BVH_DIR).as_posix())
def test_level_fk_is_joint_by_joint_fk_on_shared_files(path: Path) -> None:
    rec = read_bvh(path)
    n_joints = len(rec.skeleton.names)
    assert_bits(rec, list(range(n_joints)))
    rng = np.random.default_rng(0)
    assert_bits(rec, [int(j) for j in rng.choice(n_joints, size=min(5, n_joints))])


CHANNELS = st.lists(st.sampled_from(bvh.CHANNEL_NAMES), max_size=6, unique=True)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 1), CHANNELS), min_size=1, max_size=9),
       st.integers(1, 30), st.integers(1, 7), st.integers(0, 2**32 - 1))
def test_level_fk_is_joint_by_joint_fk_on_any_tree(joints, n_frames, block, seed) -> None:
    """Random trees, channel layouts (positions on any joint, any order, no channel at all),
    frame counts and frame blocks."""
    rng = np.random.default_rng(seed)
    rows = [(f"j{i}", -1 if i == 0 else min(int(where * i), i - 1), tuple(rng.uniform(-1, 1, 3)),
             chans)
            for i, (where, chans) in enumerate(joints)]
    sk = make_skeleton(rows)
    values = rng.uniform(-180, 180, size=(n_frames, sk.n_channels))
    rec = BvhRecording("t.bvh", sk, 1 / 120, values)
    old = bvh.FK_BLOCK_FRAMES
    try:
        bvh.FK_BLOCK_FRAMES = block
        assert_bits(rec, list(range(len(rows))))
        assert_bits(rec, [len(rows) - 1, 0])
    finally:
        bvh.FK_BLOCK_FRAMES = old


def test_a_frame_slice_and_no_frames() -> None:
    sk = make_skeleton([("a", -1, (0, 1, 0), bvh.ROOT_CHANNELS),
                        ("b", 0, (1, 0, 0), bvh.JOINT_CHANNELS),
                        ("c", 0, (0, 0, 1), bvh.JOINT_CHANNELS)])
    values = np.random.default_rng(3).uniform(-90, 90, size=(20, sk.n_channels))
    rec = BvhRecording("t.bvh", sk, 1 / 120, values)
    p, r = forward_kinematics(rec, [1, 2], frames=slice(5, 15))
    full_p, full_r = fk_joint_by_joint(rec, [1, 2])
    assert p.tobytes() == full_p[5:15].tobytes() and r.tobytes() == full_r[5:15].tobytes()
    p, r = forward_kinematics(BvhRecording("t.bvh", sk, 1 / 120, values[:0]), [2])
    assert p.shape == (0, 1, 3) and r.shape == (0, 1, 3, 3)
