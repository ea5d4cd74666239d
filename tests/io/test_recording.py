"""read_recording on real takes: up axis from all frames, valid frames, the mirrored left arm.

The synthetic BVH files use the generator's Motive skeleton (:mod:`pipeline.synth.skeleton`):
Y up, facing +Z, right arm toward −X, symmetric about the plane x = 0 with L ↔ R swapped.
Its mirror image is therefore a file with the same skeleton: every joint takes its
counterpart's channels, Z and Y rotation channels negated (M Rz(a) M = Rz(−a),
M Rx(a) M = Rx(a), M Ry(a) M = Ry(−a) for M = diag(−1, 1, 1)), the root's Xposition negated.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.config import Config, IngestConfig
from pipeline.errors import InputError
from pipeline.io import motive_csv
from pipeline.io.bvh import BvhSkeleton, format_bvh, forward_kinematics, make_skeleton, read_bvh
from pipeline.io.recording import mirror_points, mirror_rotations, read_recording
from pipeline.kinematics.swivel import swivel_angle
from pipeline.synth.skeleton import build_skeleton, draw_body
from tests.shared_data import SHARED_DATA

M0 = np.diag([-1.0, 1.0, 1.0])  # the reflection x -> -x
UP = np.array([0.0, 1.0, 0.0])
N_FRAMES = 200
DT = 1 / 120
KTH = SHARED_DATA / "motive-csv" / "kth-handover-sample"
needs_kth = pytest.mark.skipif(not KTH.is_dir(), reason=f"Motive CSV sample not found at {KTH}")


def skeleton(legs: bool = True) -> BvhSkeleton:
    """The generator's 21-joint Motive skeleton of a 1.70 m Winter body (metres)."""
    body = draw_body(np.random.default_rng(0), (1700.0, 0.0), 0.0)
    sk = build_skeleton(body)
    if legs:
        return sk
    keep = [i for i, n in enumerate(sk.names) if not n.endswith(("Thigh", "Shin", "Foot", "Toe"))]
    rows = [(sk.names[i], int(sk.parents[i]), sk.offsets[i], sk.channels[i]) for i in keep]
    ends = {keep.index(i): tuple(v) for i, v in sk.end_sites.items() if i in keep}
    return make_skeleton(rows, ends)


def columns(sk: BvhSkeleton, joint: str) -> slice:
    """The channel columns of a joint (root: X Y Z position then Z X Y rotation)."""
    return sk.channel_slice(sk.index(joint))


def moving_arms(sk: BvhSkeleton, n: int = N_FRAMES, seed: int = 1) -> np.ndarray:
    """Channel values: pelvis 0.9 m up, both arms swinging on different smooth paths (deg)."""
    rng = np.random.default_rng(seed)
    values = np.zeros((n, sk.n_channels))
    values[:, columns(sk, "Hip").start + 1] = 0.9
    t = np.arange(n)[:, None] * DT
    for joint in ("RUArm", "RFArm", "RHand", "LUArm", "LFArm", "LHand"):
        amp, freq, phase = rng.uniform(10, 40, 3), rng.uniform(0.3, 1.5, 3), rng.uniform(0, 6, 3)
        values[:, columns(sk, joint)] = rng.uniform(-30, 30, 3) + amp * np.sin(
            2 * np.pi * freq * t + phase)
    values[:, columns(sk, "RFArm").start] -= 40  # elbows bent: Φ well defined
    values[:, columns(sk, "LFArm").start] += 40
    return values


def mirrored(sk: BvhSkeleton, values: np.ndarray) -> np.ndarray:
    """The channel values of the mirror image x -> -x (module docstring)."""
    out = np.empty_like(values)
    for j, name in enumerate(sk.names):
        twin = {"L": "R", "R": "L"}.get(name[0], "") + name[1:] if name[0] in "LR" else name
        src = values[:, columns(sk, twin)]
        sign = np.array([{"Xposition": -1, "Yposition": 1, "Zposition": 1, "Zrotation": -1,
                          "Xrotation": 1, "Yrotation": -1}[c] for c in sk.channels[j]])
        out[:, columns(sk, name)] = src * sign
    return out


def write(tmp_path: Path, name: str, sk: BvhSkeleton, values: np.ndarray) -> Path:
    path = tmp_path / name
    path.write_text(format_bvh(sk, DT, values, precision=9))
    return path


def given(value: np.ndarray | None) -> np.ndarray:
    """An optional field that the test expects to be there."""
    assert value is not None
    return value


def reflect_about(points: np.ndarray, point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Reflection about the plane (point, unit normal), written out here for the test."""
    d = (points - point) @ normal
    return points - 2 * d[..., None] * normal


# ------------------------------------------------------------------ left arm: the mirror


@pytest.mark.parametrize(("yaw_deg", "root_x"), [(0.0, 0.0), (30.0, 0.4)])
def test_left_arm_of_the_mirror_image_is_the_right_arm(tmp_path, yaw_deg, root_x) -> None:
    """arm="left" on the mirror image = arm="right" on the original, up to the mirrors.

    The original stands at (root_x, 0.9, 0.2) turned by ``yaw`` about Y: its sagittal plane
    passes through the root with normal n_o = Ry(yaw) x̂. Its mirror image (file values
    mirrored about x = 0) read as a left arm and mirrored back about its own sagittal
    plane gives M0 · Refl_o(p) for every point p of the original (two reflections: a
    rotation Q = M0 M_o about Y, the identity when the plane is x = 0) and Q R Qᵀ for every
    wrist rotation R (R' = M R M twice).
    """
    sk = skeleton()
    values = moving_arms(sk)
    root = columns(sk, "Hip")
    values[:, root.start] = root_x
    values[:, root.start + 2] = 0.2
    values[:, root.start + 5] = yaw_deg  # Yrotation
    values[:, columns(sk, "Ab").start + 1] = 8.0  # a forward lean (Xrotation): symmetric
    original = read_recording(write(tmp_path, "o.bvh", sk, values), "bvh", Config())
    image = read_recording(write(tmp_path, "m.bvh", sk, mirrored(sk, values)), "bvh",
                           Config(), arm="left")

    yaw = np.radians(yaw_deg)
    n_o = np.array([np.cos(yaw), 0.0, -np.sin(yaw)])  # Ry(yaw) applied to +x
    r0 = np.array([root_x, 0.9, 0.2])
    m_o = np.eye(3) - 2 * np.outer(n_o, n_o)
    q = M0 @ m_o
    for name in ("shoulder", "elbow", "wrist", "fingertip", "other_wrist"):
        expected = reflect_about(getattr(original, name), r0, n_o) @ M0.T
        np.testing.assert_allclose(getattr(image, name), expected, rtol=0, atol=1e-9,
                                   err_msg=name)
    np.testing.assert_allclose(image.wrist_rotation,
                               q @ original.wrist_rotation @ q.T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        swivel_angle(image.shoulder, image.elbow, image.wrist, UP),
        swivel_angle(original.shoulder, original.elbow, original.wrist, UP), rtol=0, atol=1e-9)
    if yaw_deg == 0 and root_x == 0:  # the plane is x = 0: the mirrors cancel
        np.testing.assert_allclose(image.wrist, original.wrist, rtol=0, atol=1e-9)
    assert (image.arm, original.arm, image.up_axis) == ("left", "right", "+y")
    np.testing.assert_allclose(image.forward, M0 @ original.forward, atol=1e-12)
    # forward stays forward, and the mirrored left shoulder is on the body's right
    lateral = np.cross(UP, image.forward)  # the body's left
    assert np.all((image.shoulder - M0 @ r0) @ lateral < -0.1)


def test_mirror_keeps_forward_and_up_and_is_an_involution() -> None:
    rng = np.random.default_rng(4)
    c, n = rng.normal(size=3), np.array([0.6, 0.0, 0.8])
    p = rng.normal(size=(50, 3))
    np.testing.assert_allclose(mirror_points(mirror_points(p, c, n), c, n), p, atol=1e-12)
    np.testing.assert_allclose(mirror_points(p, c, n), reflect_about(p, c, n), atol=1e-12)
    fwd = np.cross(n, UP)  # in the plane
    np.testing.assert_allclose(mirror_points(c + fwd, c, n), c + fwd, atol=1e-12)
    r = Rotation.random(20, random_state=5).as_matrix()
    mr = mirror_rotations(r, n)
    np.testing.assert_allclose(np.linalg.det(mr), 1.0, atol=1e-12)  # proper rotations
    np.testing.assert_allclose(mirror_rotations(mr, n), r, atol=1e-12)


def test_a_profile_without_a_left_arm_is_refused(tmp_path) -> None:
    rows = [("RobotBase", -1, (0, 0, 0), ("Zrotation",)),
            ("RobotShoulder", 0, (0, 0, 0.3), ("Zrotation",)),
            ("RobotElbow", 1, (0, 0, 0.4), ("Zrotation",)),
            ("RobotWrist", 2, (0, 0, 0.4), ("Zrotation",))]
    path = tmp_path / "robot.bvh"
    path.write_text(format_bvh(make_skeleton(rows, {3: (0, 0, 0.1)}), DT, np.zeros((3, 4))))
    assert read_recording(path, "bvh", Config()).profile == "hamp-robot"
    with pytest.raises(InputError, match=r"robot\.bvh: no left arm in profile 'hamp-robot'$"):
        read_recording(path, "bvh", Config(), arm="left")
    with pytest.raises(InputError, match="arm must be 'right' or 'left', got 'both'"):
        read_recording(path, "bvh", Config(), arm="both")


def test_a_skeleton_missing_its_left_arm_joints_is_refused(tmp_path) -> None:
    sk = skeleton()
    keep = [i for i, n in enumerate(sk.names) if n not in ("LFArm", "LHand")]
    rows = [(sk.names[i], keep.index(int(sk.parents[i])) if sk.parents[i] >= 0 else -1,
             sk.offsets[i], sk.channels[i]) for i in keep]
    one_armed = make_skeleton(rows)
    path = write(tmp_path, "one.bvh", one_armed, np.zeros((3, one_armed.n_channels)) + 1)
    with pytest.raises(InputError, match=r"no left arm in profile 'motive': missing joints "
                                         r"\['LFArm', 'LHand'\]"):
        read_recording(path, "bvh", Config(), arm="left")


# ------------------------------------------------------------------ up axis, unit, forward


def bent_over(sk: BvhSkeleton, share: float) -> np.ndarray:
    """Moving arms; the trunk bent 90° forward at the Ab joint for the first ``share``."""
    values = moving_arms(sk)
    values[: int(share * len(values)), columns(sk, "Ab").start + 1] = 90.0  # Xrotation
    return values


@pytest.mark.parametrize("legs", [True, False])
def test_a_subject_bent_over_at_the_start_gets_the_right_up_axis(tmp_path, legs) -> None:
    sk = skeleton(legs)
    path = write(tmp_path, "bent.bvh", sk, bent_over(sk, 0.3))
    arm = read_recording(path, "bvh", Config())
    # frame 0 alone (the old rule) says +z: head - pelvis points forward there
    head, hip = sk.index("Head"), sk.index("Hip")
    pose, _ = forward_kinematics(read_bvh(path), joints=[head, hip], frames=slice(0, 1))
    trunk = pose[0, 0] - pose[0, 1]
    assert np.argmax(np.abs(trunk)) == 2 and abs(trunk[1]) < 0.2 * np.linalg.norm(trunk)
    # all three cues agree on +y (head - feet in every frame, head - pelvis in 70 %): no note
    assert arm.up_axis == "+y"
    assert not any("up axis" in n for n in arm.notes), arm.notes
    np.testing.assert_allclose(arm.forward, [0, 0, 1], atol=1e-9)
    assert arm.unit_scale_m == 1.0


def test_bent_over_for_most_frames_the_feet_decide_and_a_note_says_so(tmp_path) -> None:
    sk = skeleton(legs=True)
    arm = read_recording(write(tmp_path, "bent.bvh", sk, bent_over(sk, 0.6)), "bvh", Config())
    assert arm.up_axis == "+y"
    (note,) = [n for n in arm.notes if "up axis" in n]
    assert note.startswith("up axis +y from the head-feet median cue; head-pelvis median +z")
    assert "head-feet median +y (100 % of frames)" in note
    assert "head-pelvis per frame +z (60 % of frames)" in note


def test_bent_over_for_most_frames_without_feet_is_a_noted_guess(tmp_path) -> None:
    """No foot joints to overrule head - pelvis: the forward axis wins, with a note."""
    sk = skeleton(legs=False)
    arm = read_recording(write(tmp_path, "bent.bvh", sk, bent_over(sk, 0.6)), "bvh", Config())
    assert arm.up_axis == "+z"
    (note,) = [n for n in arm.notes if "up axis" in n]
    assert note == ("up axis +z from the head-pelvis median cue; head-pelvis median +z (60 % "
                    "of frames), head-pelvis per frame +z (60 % of frames)")
    assert read_recording(tmp_path / "bent.bvh", "bvh", Config(), up_axis="+y").up_axis == "+y"


def test_a_rest_pose_in_frame_0_changes_neither_unit_nor_up_nor_forward(tmp_path) -> None:
    sk = skeleton()
    values = moving_arms(sk)
    take = read_recording(write(tmp_path, "take.bvh", sk, values[1:]), "bvh", Config())
    values[0] = 0.0  # a T-pose, lying tilted and turned (Z X Y rotations of the root)
    values[0, columns(sk, "Hip").start + 3:columns(sk, "Hip").start + 6] = (45, -60, 50)
    path = write(tmp_path, "rest.bvh", sk, values)
    with_rest = read_recording(path, "bvh", Config())
    # frame 0 alone (the old rule) points head - pelvis along z and turns forward by > 20°
    joints = [sk.index(n) for n in ("Head", "Hip", "LUArm", "RUArm")]
    head, hip, left, right = forward_kinematics(read_bvh(path), joints=joints,
                                                frames=slice(0, 1))[0][0]
    assert np.argmax(np.abs(head - hip)) != 1
    fwd0 = np.cross(left - right, UP)
    assert fwd0 @ take.forward < np.cos(np.radians(20)) * np.linalg.norm(fwd0)
    assert (with_rest.unit_scale_m, with_rest.up_axis) == (take.unit_scale_m, take.up_axis)
    assert with_rest.up_axis == "+y"
    # the trunk is still from frame 1 on: the medians are those of the take
    np.testing.assert_allclose(with_rest.forward, take.forward, rtol=0, atol=1e-12)
    assert with_rest.valid is not None and with_rest.valid.all()


@pytest.mark.parametrize(("joint", "channel", "value"), [
    ("RFArm", 1, 3.4e38),  # a float32-max angle: a solver glitch
    ("LHand", 0, -2e6),  # beyond max_abs_angle_deg = 1e6
    ("Hip", 0, 2e4),  # root Xposition 20 km: beyond max_abs_position_m = 1e4
])
def test_an_absurd_channel_value_makes_that_frame_invalid(tmp_path, joint, channel,
                                                          value) -> None:
    sk = skeleton()
    values = moving_arms(sk)
    clean = read_recording(write(tmp_path, "clean.bvh", sk, values), "bvh", Config())
    glitch = [5, 6, 120]
    values[glitch, columns(sk, joint).start + channel] = value
    arm = read_recording(write(tmp_path, "glitch.bvh", sk, values), "bvh", Config())
    assert arm.valid is not None
    np.testing.assert_array_equal(np.flatnonzero(~arm.valid), glitch)
    assert (arm.unit_scale_m, arm.up_axis) == (clean.unit_scale_m, clean.up_axis)
    np.testing.assert_allclose(arm.forward, clean.forward, atol=1e-12)
    assert f"3 of {N_FRAMES} frames invalid (non-finite or absurd source values)" in arm.notes
    ok = np.ones(N_FRAMES, dtype=bool)
    ok[glitch] = False
    np.testing.assert_allclose(arm.wrist[ok], clean.wrist[ok], atol=1e-12)


def test_the_bounds_of_a_valid_frame_come_from_the_config(tmp_path) -> None:
    sk = skeleton()
    values = moving_arms(sk)
    values[7, columns(sk, "RHand").start] = 500.0  # 500 degrees: a legal BVH angle
    path = write(tmp_path, "big.bvh", sk, values)
    assert given(read_recording(path, "bvh", Config()).valid).all()
    strict = Config(ingest=IngestConfig(max_abs_angle_deg=360.0))
    np.testing.assert_array_equal(
        np.flatnonzero(~given(read_recording(path, "bvh", strict).valid)), [7])


def test_every_frame_absurd_is_refused(tmp_path) -> None:
    sk = skeleton()
    values = moving_arms(sk)
    values[:, columns(sk, "RHand").start] = 3.4e38
    with pytest.raises(InputError, match="no valid frame"):
        read_recording(write(tmp_path, "bad.bvh", sk, values), "bvh", Config())


def test_a_declared_up_axis_wins_and_a_disagreement_is_noted(tmp_path) -> None:
    sk = skeleton()
    path = write(tmp_path, "take.bvh", sk, moving_arms(sk))
    arm = read_recording(path, "bvh", Config(), up_axis="+z")
    assert arm.up_axis == "+z"
    (note,) = [n for n in arm.notes if "up axis" in n]
    assert note.startswith("declared up axis +z disagrees with the recording: head-pelvis "
                           "median +y (100 % of frames)")
    # the manifest's label wins over [ingest] up_axis; agreeing declarations say nothing
    agreed = read_recording(path, "bvh", Config(ingest=IngestConfig(up_axis="+z")),
                            up_axis="+y")
    assert agreed.up_axis == "+y" and not any("up axis" in n for n in agreed.notes)
    assert read_recording(path, "bvh", Config(ingest=IngestConfig(up_axis="-y"))).up_axis == "-y"
    with pytest.raises(InputError, match="up axis must be one of"):
        read_recording(path, "bvh", Config(), up_axis="up")


def test_the_object_recording_is_read_and_mirrored_with_the_arm(tmp_path) -> None:
    sk = skeleton()
    values = moving_arms(sk)
    obj = tmp_path / "cup.csv"
    xyz = np.column_stack([np.linspace(0.1, 0.3, N_FRAMES), np.full(N_FRAMES, 1.0),
                           np.full(N_FRAMES, 0.4)])
    obj.write_text("x,y,z\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in xyz))
    right = read_recording(write(tmp_path, "o.bvh", sk, values), "bvh", Config(),
                           object_path=obj)
    np.testing.assert_allclose(given(right.object_position), xyz, rtol=0, atol=0)
    left = read_recording(write(tmp_path, "o.bvh", sk, values), "bvh", Config(), arm="left",
                          object_path=obj)
    np.testing.assert_allclose(given(left.object_position), xyz @ M0, atol=1e-12)  # x = 0
    assert read_recording(tmp_path / "o.bvh", "bvh", Config()).object_position is None


# ------------------------------------------------------------------ Motive CSV


def write_motive(folder: Path, person: str, positions: dict[str, np.ndarray],
                 rotations: dict[str, np.ndarray]) -> None:
    """Bone files x, y, z, q0..q3 (= x, y, z, w) of (N, 3) positions and (N, 3, 3) rotations."""
    for bone, p in positions.items():
        xyzw = Rotation.from_matrix(rotations[bone]).as_quat()
        rows = np.hstack([p, xyzw])
        (folder / f"{person}_{bone}{motive_csv.SUFFIX}").write_text(
            "x,y,z,q0,q1,q2,q3\n" + "\n".join(",".join(repr(float(v)) for v in r)
                                              for r in rows) + "\n")


@needs_kth
def test_motive_left_arm_of_the_mirror_image_is_the_right_arm(tmp_path) -> None:
    """The giver mirrored about x = 0 (bones L ↔ R; local axes: right −x, left +x along the
    segment), read as a left arm: a rigid motion (rotation Q about up, here +z) of the
    original right arm; Φ per frame equal; hand rotations relative to frame 0 conjugated by Q.
    """
    bones = ("RUArm", "RFArm", "RHand", "LUArm", "LFArm", "LHand", "head", "hip")
    raw = motive_csv.read_motive_bones(KTH / "giver", bones)
    pos = raw.positions
    rot = {b: Rotation.from_quat(np.roll(q, -1, axis=1)).as_matrix()
           for b, q in raw.quaternions_wxyz.items()}
    local = np.diag([-1.0, 1.0, 1.0])  # right bone local axes -> left bone local axes
    twin = {"R": "L", "L": "R"}
    new_pos, new_rot = {}, {}
    for bone in bones:
        other = twin[bone[0]] + bone[1:] if bone[0] in twin else bone
        new_pos[bone] = pos[other] @ M0
        new_rot[bone] = M0 @ rot[other] @ (local if bone[0] in twin else M0)
    write_motive(tmp_path, "giver", new_pos, new_rot)
    original = read_recording(KTH / "giver", "motive-csv", Config())
    image = read_recording(tmp_path / "giver", "motive-csv", Config(), arm="left")
    assert image.up_axis == original.up_axis == "+z"
    up = np.array([0.0, 0.0, 1.0])
    # Kabsch fit of image = Q original + t over S, E, W, F: residual ~ 0, Q fixes up
    a = np.concatenate([original.shoulder, original.elbow, original.wrist, original.fingertip])
    b = np.concatenate([image.shoulder, image.elbow, image.wrist, image.fingertip])
    ac, bc = a - a.mean(0), b - b.mean(0)
    u, _, vt = np.linalg.svd(ac.T @ bc)
    q = (u @ np.diag([1, 1, np.linalg.det(u @ vt)]) @ vt).T
    assert np.linalg.det(q) > 0
    np.testing.assert_allclose(ac @ q.T, bc, rtol=0, atol=1e-9)
    np.testing.assert_allclose(q @ up, up, atol=1e-9)
    np.testing.assert_allclose(swivel_angle(image.shoulder, image.elbow, image.wrist, up),
                               swivel_angle(original.shoulder, original.elbow, original.wrist,
                                            up), rtol=0, atol=1e-9)
    rel_o = original.wrist_rotation @ original.wrist_rotation[0].T
    rel_i = image.wrist_rotation @ image.wrist_rotation[0].T
    np.testing.assert_allclose(rel_i, q @ rel_o @ q.T, rtol=0, atol=1e-9)
    assert "F = W + 0.08 m along the LHand bone's local +x axis" in image.notes


@needs_kth
def test_motive_left_arm_is_the_reflected_left_bones(tmp_path) -> None:
    left = read_recording(KTH / "giver", "motive-csv", Config(), arm="left")
    right = read_recording(KTH / "giver", "motive-csv", Config())
    raw = motive_csv.read_motive_bones(KTH / "giver", ("LUArm", "LFArm", "LHand", "RHand"))
    np.testing.assert_allclose(left.forward, right.forward, atol=1e-12)  # one body frame
    up = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(  # one reflection turns Φ's sign
        swivel_angle(left.shoulder, left.elbow, left.wrist, up),
        -swivel_angle(raw.positions["LUArm"], raw.positions["LFArm"],
                      raw.positions["LHand"], up), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(left.elbow - left.shoulder, axis=1),
                               np.linalg.norm(raw.positions["LFArm"] - raw.positions["LUArm"],
                                              axis=1), atol=1e-12)
    lateral = np.cross(up, left.forward)  # the body's left
    mid = np.median((raw.positions["LUArm"] + right.shoulder) / 2, axis=0)  # on the plane
    assert np.all((right.shoulder - mid) @ lateral < -0.05)
    assert np.all((left.shoulder - mid) @ lateral < -0.05)  # the mirrored S is on the right
    # the other wrist of the left arm is the mirrored right wrist: |W - other| is preserved
    np.testing.assert_allclose(np.linalg.norm(left.wrist - given(left.other_wrist), axis=1),
                               np.linalg.norm(raw.positions["LHand"] - raw.positions["RHand"],
                                              axis=1), atol=1e-12)
    assert right.other_wrist is not None and right.valid is not None and right.valid.all()


def motive_person(folder: Path, n: int = 60) -> dict[str, np.ndarray]:
    """Bone positions of a person facing +x (Z up), the right hand moving along +x."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(n) * DT
    still = {"hip": (0, 0, 1.0), "head": (0, 0, 1.6), "RUArm": (0, -0.2, 1.4),
             "RFArm": (0.05, -0.25, 1.13), "LUArm": (0, 0.2, 1.4), "LFArm": (0, 0.25, 1.13),
             "LHand": (0.0, 0.25, 0.88)}
    tracks = {b: np.tile(np.asarray(p, dtype=float), (n, 1)) for b, p in still.items()}
    tracks["RHand"] = np.stack([0.25 + 0.3 * t, np.full(n, -0.25), np.full(n, 1.13)], axis=1)
    return tracks


def test_motive_frame_0_with_a_bone_at_the_origin_changes_nothing(tmp_path) -> None:
    """An unsolved bone written at (0, 0, 0) in frame 0: |S E| = 1.4 m there.

    The frame-0 lengths (upper arm 1.40 m, forearm 0.25 m) do not fit one body; the
    medians over the frames (0.27 m, 0.20 m) are those of the take.
    """
    tracks = motive_person(tmp_path / "a")
    eye = np.tile(np.eye(3), (len(tracks["hip"]), 1, 1))
    write_motive(tmp_path / "a", "p", tracks, dict.fromkeys(tracks, eye))
    take = read_recording(tmp_path / "a" / "p", "motive-csv", Config())
    tracks["RFArm"][0] = 0.0
    (tmp_path / "b").mkdir()
    write_motive(tmp_path / "b", "p", tracks, dict.fromkeys(tracks, eye))
    arm = read_recording(tmp_path / "b" / "p", "motive-csv", Config())
    assert (arm.unit_scale_m, arm.up_axis) == (take.unit_scale_m, take.up_axis) == (1.0, "+z")
    np.testing.assert_allclose(arm.forward, take.forward, atol=1e-12)
    np.testing.assert_allclose(arm.forward, [1, 0, 0], atol=1e-12)


def test_motive_gaps_read_as_nan_are_invalid_frames(tmp_path, monkeypatch) -> None:
    """Rows that the Motive reader gives as NaN (lost tracking) are invalid frames and stay
    out of the unit, up axis and forward; the frames around them are read as they are."""
    tracks = motive_person(tmp_path)
    eye = np.tile(np.eye(3), (len(tracks["hip"]), 1, 1))
    write_motive(tmp_path, "p", tracks, dict.fromkeys(tracks, eye))
    take = read_recording(tmp_path / "p", "motive-csv", Config())
    real = motive_csv.read_motive_bones
    gap = [10, 11, 12, 40]

    def with_gaps(prefix: str | Path, bones: tuple[str, ...] = motive_csv.ARM_BONES
                  ) -> motive_csv.MotiveBones:
        read = real(prefix, bones)
        for bone in ("RFArm", "head"):
            if bone in read.positions:
                read.positions[bone][gap] = np.nan
        if "RHand" in read.quaternions_wxyz:
            read.quaternions_wxyz["RHand"][gap[-1]] = np.nan
        return read

    monkeypatch.setattr(motive_csv, "read_motive_bones", with_gaps)
    arm = read_recording(tmp_path / "p", "motive-csv", Config())
    np.testing.assert_array_equal(np.flatnonzero(~given(arm.valid)), gap)
    assert (arm.unit_scale_m, arm.up_axis) == (1.0, "+z")
    np.testing.assert_allclose(arm.forward, take.forward, atol=1e-12)
    assert np.isnan(arm.wrist_rotation[gap[-1]]).all() and np.isnan(arm.elbow[gap]).all()
    ok = given(arm.valid)
    np.testing.assert_allclose(arm.fingertip[ok], take.fingertip[ok], atol=1e-12)


# ------------------------------------------------------------------ an already parsed file


@pytest.mark.parametrize("arm", ["right", "left"])
def test_an_already_parsed_bvh_reads_as_the_file(tmp_path, monkeypatch, arm) -> None:
    """``parsed=`` (a batch parse of the file) gives the arm reading the file gives, field
    for field and bit for bit, without reading the file again."""
    from dataclasses import fields

    from pipeline.io.bvh import parse_bvh_batch

    sk = skeleton()
    path = write(tmp_path, "a.bvh", sk, moving_arms(sk))
    expected = read_recording(path, "bvh", Config(), arm=arm)
    parsed = parse_bvh_batch([(str(path), path.read_bytes())])[0]
    assert not isinstance(parsed, InputError)

    def no_read(self: Path) -> bytes:
        raise AssertionError(f"{self} read again")
    monkeypatch.setattr(Path, "read_bytes", no_read)
    got = read_recording(path, "bvh", Config(), arm=arm, parsed=parsed)
    for f in fields(expected):
        a, b = getattr(got, f.name), getattr(expected, f.name)
        if isinstance(b, np.ndarray):
            assert a.tobytes() == b.tobytes(), f.name
        else:
            assert a == b, f.name


def test_parsed_is_for_bvh_only(tmp_path) -> None:
    sk = skeleton()
    path = write(tmp_path, "a.bvh", sk, moving_arms(sk, n=5))
    with pytest.raises(ValueError, match="parsed= is a BVH recording"):
        read_recording(tmp_path / "giver", "motive-csv", Config(), parsed=read_bvh(path))
