"""The generator's skeleton: Motive's 21 joints, Winter's proportions, the real Motive export.

The skeleton is the package's one BVH skeleton type (:class:`pipeline.io.bvh.BvhSkeleton`);
the writer and the forward kinematics it is written and checked with are tested in
``test_bvh.py``.
"""

from __future__ import annotations

from pathlib import Path

import bvhio
import numpy as np
import pytest

from pipeline.io.bvh import JOINT_CHANNELS, ROOT_CHANNELS, BvhRecording, forward_kinematics
from pipeline.synth.skeleton import (
    MOTIVE_TO_FBX,
    WINTER_RATIOS,
    build_skeleton,
    draw_body,
    joint_index,
)
from tests.shared_data import SHARED_DATA

OPTITRACK = SHARED_DATA / "bvh" / "optitrack" / "test_optitrack_frames0000-2199.bvh"


def _body():
    return draw_body(np.random.default_rng(0), (1678.0, 58.0), 0.03)


def test_skeleton_has_motive_21_joints_and_winter_proportions():
    body = _body()
    joints = build_skeleton(body)
    assert joints.names == tuple(MOTIVE_TO_FBX)
    assert len(joints.names) == 21 and joints.channels[0] == ROOT_CHANNELS
    assert all(c == JOINT_CHANNELS == ("Zrotation", "Xrotation", "Yrotation")
               for c in joints.channels[1:])
    assert sorted(joints.names[j] for j in joints.end_sites) == [
        "Head", "LHand", "LToe", "RHand", "RToe"]
    # right arm toward −X in the rest pose, lengths ~ Winter ratio × stature (3 % CV, 4 sd)
    for key, ratio in (("RFArm", "upper_arm"), ("RHand", "forearm")):
        x = joints.offsets[joint_index(joints, key)][0]
        assert x < 0 and abs(-x / body.stature_m / WINTER_RATIOS[ratio] - 1) < 0.12
    assert joints.offsets[joint_index(joints, "LHand")][0] > 0
    # rest-pose FK: shoulders at ±0.259 H / 2, height 0.818 H (Winter); root at 0.530 H
    motion = np.zeros((1, 3 + 3 * 21))
    motion[0, 1] = body.hip_height_m
    pos, _ = forward_kinematics(BvhRecording("rest", joints, 1 / 120, motion))
    names = list(joints.names)
    right, left = pos[0, names.index("RUArm")], pos[0, names.index("LUArm")]
    np.testing.assert_allclose(right, [-body.shoulder_half_width_m, body.shoulder_height_m, 0.0],
                               atol=1e-6)
    np.testing.assert_allclose(left, right * [-1, 1, 1], atol=1e-6)
    forward = np.cross(left - right, [0.0, 1.0, 0.0])  # docs/architecture.md "Frames"
    np.testing.assert_allclose(forward / np.linalg.norm(forward), [0.0, 0.0, 1.0], atol=1e-12)
    assert pos[0, names.index("RToe")][1] > 0 and pos[0, names.index("Head")][1] < body.stature_m


def test_fbx_and_centimetre_options():
    body = _body()
    metres = build_skeleton(body)
    cm = build_skeleton(body, naming="fbx", unit="cm")
    assert cm.names == tuple(MOTIVE_TO_FBX.values())
    assert joint_index(cm, "RHand") == joint_index(metres, "RHand") == cm.index("RightHand")
    np.testing.assert_allclose(cm.offsets, metres.offsets * 100, atol=1e-4)
    with pytest.raises(KeyError, match="RElbow"):
        joint_index(cm, "RElbow")
    with pytest.raises(ValueError, match="naming"):
        build_skeleton(body, naming="cmu")


@pytest.fixture(scope="module")
def optitrack_file() -> Path:
    if not OPTITRACK.exists():
        pytest.skip(f"shared data not available at {OPTITRACK}")
    return OPTITRACK


def test_fbx_skeleton_matches_the_real_optitrack_export(optitrack_file):
    real = bvhio.readAsBvh(str(optitrack_file))
    real_joints = [(j.Name, tuple(j.Channels)) for j, _, _ in real.Root.layout()]
    ours = build_skeleton(_body(), naming="fbx")
    assert list(zip(ours.names, ours.channels, strict=True)) == real_joints
    assert abs(real.FrameTime - 1 / 120) < 1e-6
