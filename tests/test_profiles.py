"""Skeleton profiles: which profile each shared file gets, units, up axis, the fingertip."""


import numpy as np
import pytest
from shared_data import SHARED_DATA

from pipeline.config import Config, IngestConfig
from pipeline.errors import InputError
from pipeline.io.profiles import (
    PROFILES,
    UNIT_SCALES_M,
    detect_profile,
    unit_scale_from_upper_arm,
    up_axis_from_points,
)
from pipeline.stages.ingest import read_recording

BVH_DIR = SHARED_DATA / "bvh"
needs_shared = pytest.mark.skipif(not BVH_DIR.is_dir(),
                                  reason=f"shared BVH samples not found at {BVH_DIR}")

# file -> (profile, metres per unit, up axis, how F is found); read off SOURCES.md
EXPECTED = {
    "optitrack/test_optitrack_frames0000-2199.bvh": ("fbx", 1.0, "+y", "end_site"),
    **{f"bandai/dataset-1_{m}_normal_001.bvh": ("bandai", 0.01, "+y", "end_site")
       for m in ("call", "guide", "respond")},
    # dataset-2 Hand_R End Sites are 0 0 0: F = W, reported
    **{f"bandai/dataset-2_raise-up-right-hand_normal_{k:03d}.bvh": ("bandai", 0.01, "+y", "wrist")
       for k in range(1, 11)},
    "bandai/dataset-2_wave-right-hand_normal_001.bvh": ("bandai", 0.01, "+y", "wrist"),
    "cmu/cmu_12_01_walk.bvh": ("cmu-mb", UNIT_SCALES_M["cmu"], "+y", "finger_chain"),
    "cmu/131_01.bvh": ("cmu-max", UNIT_SCALES_M["cmu"], "+y", "finger_chain"),
    "cmu/scaled_131_01.bvh": ("cmu-max", 1.0, "+y", "finger_chain"),
    "cmu/iclone_cc_002_06_frames0000-0599.bvh": ("iclone-cc", 0.01, "+y", "finger_joint"),
    "mixamo/test_freebvh.bvh": ("mixamo", 0.01, "+y", "finger_chain"),
    "mocapbank/test_mocapbank.bvh": ("mocapbank", 0.01, "+y", "end_site"),
    "classic/example.bvh": ("classic", 0.0254, "+y", "end_site"),
    "pybvh/bvh_test1.bvh": ("fbx", 0.0254, "+z", "end_site"),
    "pybvh/bvh_test2.bvh": ("mocapbank", 0.01, "+y", "end_site"),
    "pybvh/bvh_test3.bvh": ("fbx", 0.0254, "+z", "finger_chain"),
    "pybvh/standard_skeleton.bvh": ("fbx", 0.0254, "+z", "end_site"),
    "pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh": ("fbx", 0.0254, "+y", "finger_joint"),
}
NO_ARM = ["manipnet/mug1.bvh", "pybvh/full_precision_frame_time.bvh",
          "pybvh/rotation_first_root.bvh"]


@needs_shared
@pytest.mark.parametrize("rel", sorted(EXPECTED))
def test_profile_unit_up_and_tip_of_shared_files(rel) -> None:
    profile, scale, up, tip = EXPECTED[rel]
    arm = read_recording(BVH_DIR / rel, "bvh", Config())
    assert (arm.profile, arm.up_axis, arm.tip_source) == (profile, up, tip)
    np.testing.assert_allclose(arm.unit_scale_m, scale, rtol=1e-12)
    upper_arm_m = np.linalg.norm(arm.elbow - arm.shoulder, axis=1)
    assert 0.2 < upper_arm_m.mean() < 0.4  # adult upper arm once scaled
    up_index = "xyz".index(up[1])
    assert abs(arm.forward[up_index]) < 1e-12  # forward is horizontal
    np.testing.assert_allclose(np.linalg.norm(arm.forward), 1.0, atol=1e-12)
    if tip == "wrist":
        np.testing.assert_array_equal(arm.fingertip, arm.wrist)
        assert any("zero length" in n for n in arm.notes)
    else:
        hand_m = np.linalg.norm(arm.fingertip - arm.wrist, axis=1)
        assert 0.02 < hand_m.mean() < 0.25


@needs_shared
def test_every_shared_file_is_covered() -> None:
    files = {p.relative_to(BVH_DIR).as_posix() for p in BVH_DIR.rglob("*.bvh")}
    assert files == set(EXPECTED) | set(NO_ARM)


@needs_shared
@pytest.mark.parametrize("rel", NO_ARM)
def test_files_without_an_arm_are_reported(rel) -> None:
    with pytest.raises(InputError, match="no right arm"):
        read_recording(BVH_DIR / rel, "bvh", Config())


@needs_shared
def test_right_shoulder_is_clavicle_or_shoulder_by_profile() -> None:
    mb = read_recording(BVH_DIR / "cmu/cmu_12_01_walk.bvh", "bvh", Config())
    mx = read_recording(BVH_DIR / "cmu/131_01.bvh", "bvh", Config())
    assert PROFILES[mb.profile].shoulder == "RightArm"
    assert PROFILES[mx.profile].shoulder == "RightShoulder"


@needs_shared
def test_requested_profile_is_checked() -> None:
    path = BVH_DIR / "mocapbank/test_mocapbank.bvh"
    with pytest.raises(InputError, match="profile 'bandai' does not fit: missing joints"):
        read_recording(path, "bvh", Config(ingest=IngestConfig(profile="bandai")))
    arm = read_recording(path, "bvh", Config(ingest=IngestConfig(profile="mocapbank")))
    assert arm.profile == "mocapbank"


@needs_shared
def test_declared_unit_and_up_override_detection() -> None:
    cfg = Config(ingest=IngestConfig(unit="m", up_axis="+z"))
    arm = read_recording(BVH_DIR / "mocapbank/test_mocapbank.bvh", "bvh", cfg)
    assert (arm.unit_scale_m, arm.up_axis) == (1.0, "+z")


@pytest.mark.parametrize(("length", "unit"), [(0.30, "m"), (30.0, "cm"), (300.0, "mm"),
                                              (11.5, "in"), (5.3, "cmu"), (0.25, "m"),
                                              (24.0, "cm")])
def test_unit_from_upper_arm(length, unit) -> None:
    assert unit_scale_from_upper_arm("f", length) == (unit, UNIT_SCALES_M[unit])


@pytest.mark.parametrize("length", [0.0, 2.0, 1e4, float("nan")])
def test_implausible_upper_arm_needs_a_declared_unit(length) -> None:
    with pytest.raises(InputError, match="unit"):
        unit_scale_from_upper_arm("f", length)


def test_up_axis_from_head_and_pelvis() -> None:
    assert up_axis_from_points("f", [0.1, 0.2, 1.6], [0, 0, 1.0]) == "+z"
    assert up_axis_from_points("f", [0, -1.6, 0.1], [0, -1.0, 0]) == "-y"
    with pytest.raises(InputError, match="up axis"):
        up_axis_from_points("f", [0.5, 0.5, 0.3], [0, 0, 0])


def test_detection_is_exact_name_not_substring() -> None:
    names = ("Hips", "Spine", "RightShoulderX", "RightArmX", "RightForeArmX", "RightHandX")
    with pytest.raises(InputError, match="no right arm"):
        detect_profile("f", names, np.array([-1, 0, 1, 2, 3, 4]))


def test_robot_profile_declares_everything() -> None:
    robot = PROFILES["hamp-robot"]
    assert (robot.unit, robot.up_axis, robot.forward_axis) == ("m", "+z", "+x")
    names = ("RobotBase", "RobotShoulder", "RobotElbow", "RobotWrist")
    assert detect_profile("f", names, np.array([-1, 0, 1, 2])).name == "hamp-robot"
