"""BVH writer and the generator's skeleton: known answers, bvhio round trip, the real file."""

from __future__ import annotations

import os
from pathlib import Path

import bvhio
import numpy as np
import pytest
from shared_data import SHARED_DATA

from pipeline.synth.bvh_writer import (
    ROOT_CHANNELS,
    BvhJoint,
    channel_slices,
    format_bvh,
    write_bvh,
)
from pipeline.synth.skeleton import (
    MOTIVE_TO_FBX,
    WINTER_RATIOS,
    build_skeleton,
    draw_body,
    forward_kinematics,
)

OPTITRACK = SHARED_DATA / "bvh" / "optitrack" / "test_optitrack_frames0000-2199.bvh"

CHAIN = [
    BvhJoint("Root", -1, (0.0, 0.0, 0.0), ROOT_CHANNELS),
    BvhJoint("Upper", 0, (0.0, 1.0, 0.0)),
    BvhJoint("Lower", 1, (-0.5, 0.0, 0.0), end_site=(-0.25, 0.0, 0.0)),
]


def _read_positions(path: Path, names: list[str]) -> np.ndarray:
    root = bvhio.readAsHierarchy(str(path))
    joints = {j.Name: j for j, _, _ in root.layout()}
    out = []
    for frame in range(len(root.Keyframes)):
        root.loadPose(frame)
        out.append([np.array(joints[n].PositionWorld) for n in names])
    return np.array(out)


def test_forward_kinematics_known_answer_zxy_order():
    # frame 0: rest; frame 1: root moved 1 m in x, Upper turned +90° about z (−x arm -> −y)
    motion = np.array([[0.0] * 12, [1.0, 0, 0, 0, 0, 0, 90.0, 0, 0, 0, 0, 0]])
    pos, _rot, ends = forward_kinematics(CHAIN, motion)
    np.testing.assert_allclose(pos[0], [[0, 0, 0], [0, 1, 0], [-0.5, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(pos[1], [[1, 0, 0], [1, 1, 0], [1, 0.5, 0]], atol=1e-12)
    np.testing.assert_allclose(ends[1, 2], [1, 0.25, 0], atol=1e-12)


def test_write_bvh_round_trips_through_bvhio(tmp_path):
    rng = np.random.default_rng(3)
    motion = np.hstack([rng.normal(0, 0.1, (5, 3)), rng.uniform(-80, 80, (5, 9))])
    path = tmp_path / "chain.bvh"
    write_bvh(path, CHAIN, motion, 1 / 120)
    assert [p.name for p in tmp_path.iterdir()] == ["chain.bvh"]  # no temporary left behind
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # as open() would, not mkstemp's 0600
    got = _read_positions(path, ["Root", "Upper", "Lower"])
    pos, _, _ = forward_kinematics(CHAIN, np.round(motion, 6))
    np.testing.assert_allclose(got, pos, atol=1e-5)  # bvhio computes in float32
    text = path.read_text()
    assert "Frame Time: 0.00833333\n" in text and "CHANNELS 6 Xposition Yposition Zposition " \
        "Zrotation Xrotation Yrotation" in text and "End Site" in text


def test_format_bvh_rejects_wrong_column_count_and_negative_zero_is_plain():
    with pytest.raises(ValueError, match="12 columns"):
        format_bvh(CHAIN, np.zeros((2, 9)), 1 / 120)
    text = format_bvh(CHAIN, np.full((1, 12), -0.0), 1 / 120)
    assert "-0.000000" not in text
    assert channel_slices(CHAIN) == {"Root": slice(0, 6), "Upper": slice(6, 9),
                                     "Lower": slice(9, 12)}


def _body():
    return draw_body(np.random.default_rng(0), (1678.0, 58.0), 0.03)


def test_skeleton_has_motive_21_joints_and_winter_proportions():
    body = _body()
    joints = build_skeleton(body)
    assert [j.name for j in joints] == list(MOTIVE_TO_FBX)
    assert len(joints) == 21 and joints[0].channels == ROOT_CHANNELS
    assert all(j.channels == ("Zrotation", "Xrotation", "Yrotation") for j in joints[1:])
    assert sum(j.end_site is not None for j in joints) == 5  # head, hands, toes
    by = {j.name: j for j in joints}
    # right arm toward −X in the rest pose, lengths ~ Winter ratio × stature (3 % CV, 4 sd)
    for key, ratio in (("RFArm", "upper_arm"), ("RHand", "forearm")):
        x = by[key].offset[0]
        assert x < 0 and abs(-x / body.stature_m / WINTER_RATIOS[ratio] - 1) < 0.12
    assert by["LHand"].offset[0] > 0
    # rest-pose FK: shoulders at ±0.259 H / 2, height 0.818 H (Winter); root at 0.530 H
    motion = np.zeros((1, 3 + 3 * 21))
    motion[0, 1] = body.hip_height_m
    pos, _, _ = forward_kinematics(joints, motion)
    names = [j.name for j in joints]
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
    assert [j.name for j in cm] == list(MOTIVE_TO_FBX.values())
    np.testing.assert_allclose([j.offset for j in cm], np.array([j.offset for j in metres]) * 100,
                               atol=1e-4)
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
    assert [(j.name, j.channels) for j in ours] == real_joints
    assert abs(real.FrameTime - 1 / 120) < 1e-6
