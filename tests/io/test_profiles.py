"""Skeleton profiles: which profile each shared file gets, units, up axis, the fingertip."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.config import Config, IngestConfig
from pipeline.errors import InputError
from pipeline.io.bvh import format_bvh, forward_kinematics, make_skeleton, read_bvh
from pipeline.io.motive_csv import ARM_BONES, bone_path
from pipeline.io.profiles import (
    PROFILES,
    UNIT_SCALES_M,
    detect_profile,
    detect_unit,
    detect_up_axis,
    up_cues,
)
from pipeline.io.recording import read_recording
from tests.shared_data import SHARED_DATA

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
@pytest.mark.parametrize("rel", sorted(EXPECTED))
def test_up_axis_of_shared_files_from_all_frames_and_the_left_arm(rel) -> None:
    """The up axis of SOURCES.md from every frame, without a note; the left arm reads too.

    Every file with foot joints has head − feet along the up axis in all its frames, even
    where head − pelvis is not (iClone 02_06 "bend over, scoop up": in 61 % of frames).
    """
    up = EXPECTED[rel][2]
    arm = read_recording(BVH_DIR / rel, "bvh", Config())
    assert arm.up_axis == up and not any("up axis" in n for n in arm.notes), arm.notes
    rec = read_bvh(BVH_DIR / rel)
    sk = rec.skeleton
    profile = PROFILES[arm.profile]
    feet = [sk.index(n) for n in profile.feet if n in sk.names]
    assert feet, "every shared skeleton has foot joints"
    pos, _ = forward_kinematics(rec, joints=[sk.index(profile.head), sk.index(profile.pelvis),
                                             *feet])
    cues = {c.name: c for c in up_cues(pos[:, 0], pos[:, 1], pos[:, 2:].mean(axis=1))}
    assert (cues["head-feet median"].label, cues["head-feet median"].share) == (up, 1.0)
    if rel.startswith("cmu/iclone"):
        assert cues["head-pelvis per frame"].share < 0.7
    left = read_recording(BVH_DIR / rel, "bvh", Config(), arm="left")
    assert (left.arm, left.up_axis, left.profile) == ("left", up, arm.profile)
    np.testing.assert_allclose(left.forward, arm.forward, atol=1e-12)  # one body frame
    np.testing.assert_allclose(  # the mirror keeps the left arm's segment lengths
        np.linalg.norm(left.elbow - left.shoulder, axis=1),
        np.linalg.norm(pos_of(rec, profile.left_elbow) - pos_of(rec, profile.left_shoulder),
                       axis=1) * arm.unit_scale_m, rtol=1e-9)


def pos_of(rec, name: str) -> np.ndarray:
    return forward_kinematics(rec, joints=[rec.skeleton.index(name)])[0][:, 0]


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


# Winter (2009) Fig. 4.1 fractions of stature H: upper arm, forearm, chin - hip height
WINTER = {"upper_arm": 0.186, "forearm": 0.146, "head_pelvis": 0.870 - 0.530}
INCH, CMU = 0.0254, 0.0254 / 0.45  # metres per inch; the CMU unit is (1/0.45) inch


def _body(stature_m: float, unit_m: float, factors=(1.0, 1.0, 1.0)) -> dict[str, float]:
    """Winter segment lengths of a body of this stature, in file units of ``unit_m`` metres."""
    return {k: r * f * stature_m / unit_m for (k, r), f in zip(WINTER.items(), factors,
                                                              strict=True)}


def _detect(lengths: dict[str, float], unit: str = "auto") -> tuple[str, float]:
    return detect_unit("f.bvh", lengths["upper_arm"], unit, forearm=lengths.get("forearm"),
                       head_pelvis=lengths.get("head_pelvis"))


def test_long_upper_arm_in_inches_is_inches() -> None:
    # 20 in = 0.51 m upper arm (|SE| alone, closest to 0.30 m in log ratio, reads as cm);
    # 15 in forearm, 30 in head-pelvis. Stature estimates 2.73, 2.61, 2.24 m: geometric
    # mean 2.52 m, within 1.08-2.67 m; read as cm it is 0.99 m (below), as cmu 5.6 m.
    assert _detect({"upper_arm": 20.0, "forearm": 15.0, "head_pelvis": 30.0}) == ("in", INCH)


def test_long_upper_arm_in_cmu_units_is_cmu() -> None:
    # 8 CMU units = 0.45 m upper arm (alone it reads as inches); 6 forearm, 12 head-pelvis:
    # stature estimates 2.43, 2.32, 1.99 m, mean 2.24 m; read as inches 1.01 m (below 1.08).
    assert _detect({"upper_arm": 8.0, "forearm": 6.0, "head_pelvis": 12.0}) == ("cmu", CMU)


@pytest.mark.parametrize("unit", sorted(UNIT_SCALES_M))
@pytest.mark.parametrize("stature_m", [1.50, 1.70, 1.95])
def test_typical_body_in_every_unit(unit, stature_m) -> None:
    lengths = _body(stature_m, UNIT_SCALES_M[unit])
    assert _detect(lengths) == (unit, UNIT_SCALES_M[unit])
    arm_only = {k: lengths[k] for k in ("upper_arm", "forearm")}
    assert _detect(arm_only) == (unit, UNIT_SCALES_M[unit])


@pytest.mark.parametrize(("length", "unit"), [(0.30, "m"), (30.0, "cm"), (300.0, "mm"),
                                              (11.5, "in"), (5.3, "cmu"), (0.25, "m"),
                                              (24.0, "cm")])
def test_unit_from_upper_arm_alone(length, unit) -> None:
    # 0.24-0.32 m once scaled: stature 1.29-1.72 m, every other unit outside 1.08-2.67 m
    assert detect_unit("f", length) == (unit, UNIT_SCALES_M[unit])


@pytest.mark.parametrize("length", [0.0, 2.0, 1e4, float("nan")])
def test_implausible_upper_arm_needs_a_declared_unit(length) -> None:
    with pytest.raises(InputError, match="unit"):
        detect_unit("f", length)


def test_two_plausible_units_are_refused_naming_both() -> None:
    # a 1.15 m person in inches is, read in CMU units, a 2.56 m one: both in 1.08-2.67 m
    lengths = _body(1.15, INCH)
    with pytest.raises(InputError, match=r"^f\.bvh: ambiguous unit: .* in \(stature 1\.15 m\)"
                       r" or cmu \(stature 2\.56 m\) are both plausible; set \[ingest\] unit$"):
        _detect(lengths)
    assert _detect(lengths, "in") == ("in", INCH)  # a declared unit always wins
    assert _detect(lengths, "cmu") == ("cmu", CMU)


@pytest.mark.parametrize(("stature_m", "unit", "nearest"), [
    (0.6, "m", ("m", "cmu")),  # 0.6 m or 0.034 m: no adult
    (4.0, "cm", ("cm", "mm")),  # 4 m or 0.4 m
    (2.731, "in", ("in", "cm")),  # Winter proportions of a 20 in upper arm: 2.73 m or 1.08 m
])
def test_no_plausible_unit_is_refused(stature_m, unit, nearest) -> None:
    with pytest.raises(InputError, match=r"^f\.bvh: cannot detect the unit: no unit gives a "
                       r"plausible adult .*; set \[ingest\] unit$") as info:
        _detect(_body(stature_m, UNIT_SCALES_M[unit]))
    named = {u for u in UNIT_SCALES_M if f" {u} (stature" in str(info.value)}
    assert named == set(nearest)


def test_segments_that_are_not_one_body_are_refused() -> None:
    # forearm / upper arm = 0.3: the stature estimates differ by 0.785 / 0.3 = 2.6 > 2
    with pytest.raises(InputError, match=r"forearm/upper arm 0\.30, typical 0\.78\).*not fit"):
        _detect({"upper_arm": 30.0, "forearm": 9.0})
    # three segments, no two agreeing (stature estimates 161, 62 and 588 file units)
    with pytest.raises(InputError, match="do not fit one body"):
        _detect({"upper_arm": 30.0, "forearm": 9.0, "head_pelvis": 200.0})


def test_one_odd_segment_of_three_leaves_the_unit_to_the_other_two() -> None:
    """Upper arm 30 and forearm 24 cm agree (stature 30/0.186 = 161 and 24/0.146 = 164 cm);
    head − pelvis 200 (588 cm) does not: the unit comes from the arm, and the odd segment is
    left to the data-quality checks. Likewise a forearm that is another bone's track."""
    assert _detect({"upper_arm": 30.0, "forearm": 24.0, "head_pelvis": 200.0})[0] == "cm"
    # the copied right hand of a Motive take: forearm 0.55 m on a 0.25 m upper arm, trunk 0.55
    assert _detect({"upper_arm": 0.25, "forearm": 0.55, "head_pelvis": 0.55})[0] == "m"
    with pytest.raises(InputError, match="zero-length or non-finite forearm"):
        _detect({"upper_arm": 30.0, "forearm": 0.0})


@settings(max_examples=300, deadline=None)
@given(stature_m=st.floats(1.45, 2.0), unit=st.sampled_from(sorted(UNIT_SCALES_M)),
       factors=st.tuples(*[st.floats(0.85, 1.15)] * 3), with_trunk=st.booleans())
def test_plausible_adult_in_any_unit_is_detected(stature_m, unit, factors, with_trunk) -> None:
    # segment ratios within ±15 % of Winter's: the documented rule guarantees one unit
    lengths = _body(stature_m, UNIT_SCALES_M[unit], factors)
    if not with_trunk:
        del lengths["head_pelvis"]
    assert _detect(lengths) == (unit, UNIT_SCALES_M[unit])


def _motive_named_bvh(upper_arm: float, forearm: float, head_pelvis: float) -> str:
    """A two-frame BVH with Motive joint names, T-pose, lengths in file units."""
    rot = ("Zrotation", "Xrotation", "Yrotation")
    pos = ("Xposition", "Yposition", "Zposition")
    u, h = upper_arm, head_pelvis
    rows = [("Hip", -1, (0, 3 * h, 0), pos + rot), ("Ab", 0, (0, 0.2 * h, 0), rot),
            ("Chest", 1, (0, 0.3 * h, 0), rot), ("Neck", 2, (0, 0.3 * h, 0), rot),
            ("Head", 3, (0, 0.2 * h, 0), rot),
            ("RShoulder", 2, (-0.1 * u, 0.5 * u, 0), rot), ("RUArm", 5, (-0.5 * u, 0, 0), rot),
            ("RFArm", 6, (-u, 0, 0), rot), ("RHand", 7, (-forearm, 0, 0), rot),
            ("LShoulder", 2, (0.1 * u, 0.5 * u, 0), rot), ("LUArm", 9, (0.5 * u, 0, 0), rot)]
    sk = make_skeleton(rows, {4: (0, 0.5 * u, 0), 8: (-0.5 * forearm, 0, 0),
                              10: (u, 0, 0)})
    return format_bvh(sk, 1 / 120, np.zeros((2, sk.n_channels)))


def test_bvh_unit_from_the_whole_body(tmp_path: Path) -> None:
    # 21 in upper arm, 17 in forearm, 28 in head-pelvis: statures 2.87, 2.96, 2.09 m, mean
    # 2.61 m (cm: 1.03 m). The arm alone (2.91 m or, in cm, 1.15 m) would read as cm.
    path = tmp_path / "long_arm.bvh"
    path.write_text(_motive_named_bvh(21.0, 17.0, 28.0))
    arm = read_recording(path, "bvh", Config())
    assert (arm.profile, arm.unit_scale_m) == ("motive", INCH)
    np.testing.assert_allclose(np.linalg.norm(arm.elbow - arm.shoulder, axis=1), 21 * INCH,
                               rtol=1e-6)  # 6 decimals written


def test_bvh_with_ambiguous_unit_is_refused_unless_declared(tmp_path: Path) -> None:
    lengths = _body(1.15, INCH)
    path = tmp_path / "small.bvh"
    path.write_text(_motive_named_bvh(*lengths.values()))
    with pytest.raises(InputError, match=r"small\.bvh: ambiguous unit.* in .* or cmu"):
        read_recording(path, "bvh", Config())
    arm = read_recording(path, "bvh", Config(ingest=IngestConfig(unit="in")))
    assert arm.unit_scale_m == INCH


MOTIVE_DIR = SHARED_DATA / "motive-csv" / "kth-handover-sample"


@pytest.mark.skipif(not MOTIVE_DIR.is_dir(), reason=f"Motive sample not found at {MOTIVE_DIR}")
def test_motive_csv_in_millimetres_is_detected(tmp_path: Path) -> None:
    # the giver's bones with x, y, z × 1000: the same arm, read as mm
    for bone in ARM_BONES:
        text = bone_path(MOTIVE_DIR / "giver", bone).read_text().splitlines()
        rows = [text[0]] + [",".join([*(repr(1000 * float(v)) for v in line.split(",")[:3]),
                                      *line.split(",")[3:]]) for line in text[1:]]
        bone_path(tmp_path / "giver", bone).write_text("\n".join(rows) + "\n")
    metres = read_recording(MOTIVE_DIR / "giver", "motive-csv", Config())
    mm = read_recording(tmp_path / "giver", "motive-csv", Config())
    assert (metres.unit_scale_m, mm.unit_scale_m) == (1.0, 0.001)
    np.testing.assert_allclose(mm.wrist, metres.wrist, rtol=0, atol=1e-12)


@pytest.mark.skipif(not MOTIVE_DIR.is_dir(), reason=f"Motive sample not found at {MOTIVE_DIR}")
@pytest.mark.parametrize("person", ["giver", "taker"])
def test_motive_csv_sample_is_z_up_from_all_frames(person) -> None:
    arm = read_recording(MOTIVE_DIR / person, "motive-csv", Config())  # SOURCES.md: Z up
    assert arm.up_axis == "+z" and not any("up axis" in n for n in arm.notes)


def test_up_axis_from_head_and_pelvis() -> None:
    # one frame each: the dominant signed component of head - pelvis
    assert detect_up_axis("f", np.array([[0.1, 0.2, 1.6]]), np.zeros((1, 3))) == ("+z", ())
    assert detect_up_axis("f", np.array([[0, -1.6, 0.1]]), np.array([[0, -1.0, 0]]))[0] == "-y"
    with pytest.raises(InputError, match="up axis"):
        detect_up_axis("f", np.zeros((3, 3)), np.zeros((3, 3)))  # head on the pelvis


def test_detection_is_exact_name_not_substring() -> None:
    names = ("Hips", "Spine", "RightShoulderX", "RightArmX", "RightForeArmX", "RightHandX")
    with pytest.raises(InputError, match="no right arm"):
        detect_profile("f", names, np.array([-1, 0, 1, 2, 3, 4]))


def test_robot_profile_declares_everything() -> None:
    robot = PROFILES["hamp-robot"]
    assert (robot.unit, robot.up_axis, robot.forward_axis) == ("m", "+z", "+x")
    names = ("RobotBase", "RobotShoulder", "RobotElbow", "RobotWrist")
    assert detect_profile("f", names, np.array([-1, 0, 1, 2])).name == "hamp-robot"


def test_up_cues_count_the_frames() -> None:
    # 7 frames upright (+y), 3 bent forward (+z): the median and the majority say +y in 70 %
    trunk = np.array([[0, 0.5, 0.05]] * 7 + [[0, 0.1, 0.5]] * 3)
    feet = np.array([[0, -0.9, 0.0]] * 10)  # head - feet stays +y in every frame
    cues = up_cues(trunk, np.zeros((10, 3)), feet)
    assert [(c.name, c.label, c.share) for c in cues] == [
        ("head-pelvis median", "+y", 0.7), ("head-feet median", "+y", 1.0),
        ("head-pelvis per frame", "+y", 0.7)]
    assert detect_up_axis("f", trunk, np.zeros((10, 3)), feet) == ("+y", ())
    # bent for 6 of 10 frames: the head - pelvis cues say +z, the feet +y in every frame
    bent = np.array([[0, 0.5, 0.05]] * 4 + [[0, 0.1, 0.5]] * 6)
    up, (note,) = detect_up_axis("f", bent, np.zeros((10, 3)), feet)
    assert up == "+y" and note == (
        "up axis +y from the head-feet median cue; head-pelvis median +z (60 % of frames), "
        "head-feet median +y (100 % of frames), head-pelvis per frame +z (60 % of frames)")
    up, (note,) = detect_up_axis("f", bent, np.zeros((10, 3)), feet, declared="+z")
    assert up == "+z" and note.startswith("declared up axis +z disagrees with the recording")


@pytest.mark.parametrize(("n_up", "noted"), [(4, True), (6, True), (7, False)])
def test_an_axis_holding_in_under_two_thirds_of_the_frames_is_noted(n_up, noted) -> None:
    # n_up frames +y, the others split between +z and +x: +y wins with n_up / 10
    rest = 10 - n_up
    trunk = np.array([[0, 1.0, 0]] * n_up + [[0, 0, 1.0]] * (rest - rest // 2)
                     + [[1.0, 0, 0]] * (rest // 2))
    up, notes = detect_up_axis("f", trunk, np.zeros((10, 3)))
    assert up == "+y" and bool(notes) == noted
    if noted:
        assert f"head-pelvis per frame +y ({10 * n_up} % of frames)" in notes[0]


AXIS_MAPS = [np.array(m) for m in (  # proper rotations mapping coordinate axes to axes
    [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[1, 0, 0], [0, 0, -1], [0, 1, 0]],
    [[0, -1, 0], [1, 0, 0], [0, 0, 1]], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]],
    [[-1, 0, 0], [0, -1, 0], [0, 0, 1]], [[1, 0, 0], [0, 0, 1], [0, -1, 0]])]


@settings(max_examples=100, deadline=None)
@given(m=st.sampled_from(AXIS_MAPS), seed=st.integers(0, 2**31 - 1),
       bent=st.floats(0.0, 0.45))
def test_the_detected_up_axis_turns_with_the_recording(m, seed, bent) -> None:
    """A recording Y up, bent over for up to 45 % of its frames, turned by an axis map M:
    the detected up axis is M ŷ."""
    rng = np.random.default_rng(seed)
    n = 200
    trunk = np.tile([0.0, 0.5, 0.0], (n, 1))
    trunk[: int(bent * n)] = [0.0, 0.1, 0.45]
    trunk += rng.normal(0, 0.05, trunk.shape)
    feet = np.tile([0.0, -0.9, 0.1], (n, 1)) + rng.normal(0, 0.05, (n, 3))
    up, _ = detect_up_axis("f", trunk @ m.T, np.zeros((n, 3)), feet @ m.T)
    image = m @ np.array([0, 1, 0])
    k = int(np.argmax(np.abs(image)))
    assert up == ("+" if image[k] > 0 else "-") + "xyz"[k]


def test_motionbuilder_and_mixamo_joint_names() -> None:
    """The MotionBuilder (HumanIK) arm names S = RightArm, E = RightForeArm, W = RightHand
    (LeftArm ... for the other side), Head, Hips, the feet; Mixamo prefixes each with
    ``mixamorig:``. The profile table is built from these at import, where the mutation run
    cannot see a change, so the builder is called here too."""
    from pipeline.io.profiles import SkeletonProfile, _mb

    names = {"shoulder": "RightArm", "elbow": "RightForeArm", "wrist": "RightHand",
             "left_shoulder": "LeftArm", "left_elbow": "LeftForeArm", "left_wrist": "LeftHand",
             "head": "Head", "pelvis": "Hips", "feet": ("LeftFoot", "RightFoot")}
    assert _mb() == names
    assert _mb("mixamorig:") == {
        k: (tuple(f"mixamorig:{x}" for x in v) if isinstance(v, tuple) else f"mixamorig:{v}")
        for k, v in names.items()}
    assert SkeletonProfile(name="x", signature=(), **_mb()).required == (
        "RightArm", "RightForeArm", "RightHand")
    for profile in ("fbx", "cmu-mb"):
        assert (PROFILES[profile].shoulder, PROFILES[profile].wrist) == ("RightArm", "RightHand")
    assert PROFILES["mixamo"].elbow == "mixamorig:RightForeArm"
