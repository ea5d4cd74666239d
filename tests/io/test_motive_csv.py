"""Motive bone-pose CSV: the quaternion order read off the data, arm tables, bad files."""

import hashlib
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import Config, IngestConfig
from pipeline.errors import InputError
from pipeline.io import motive_csv
from pipeline.io.recording import read_recording
from pipeline.kinematics.rotations import matrix_from_quaternion
from tests.arm_frames_of import arm_frames_of
from tests.assertions import assert_same_rotation
from tests.shared_data import SHARED_DATA

KTH = SHARED_DATA / "motive-csv" / "kth-handover-sample"
needs_kth = pytest.mark.skipif(not KTH.is_dir(), reason=f"Motive CSV sample not found at {KTH}")


@needs_kth
@pytest.mark.parametrize("person", ["giver", "taker"])
@pytest.mark.parametrize(("bone", "child"), [("RUArm", "RFArm"), ("RFArm", "RHand"),
                                             ("RShoulder", "RUArm")])
def test_q0_is_x_bone_local_minus_x_along_segment(person, bone, child) -> None:
    bones = motive_csv.read_motive_bones(KTH / person, bones=(bone, child))
    seg = bones.positions[child] - bones.positions[bone]
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    # the reader's w, x, y, z (q0..q3 = x, y, z, w): the segment is the bone's local -x
    local = np.einsum("nji,nj->ni", matrix_from_quaternion(bones.quaternions_wxyz[bone]), seg)
    np.testing.assert_allclose(local, np.tile([-1.0, 0, 0], (len(local), 1)), atol=1e-3)
    # the other reading (q0 = w) does not keep the segment fixed in the bone frame
    raw = np.loadtxt(motive_csv.bone_path(KTH / person, bone), delimiter=",", skiprows=1)
    wrong = np.einsum("nji,nj->ni", matrix_from_quaternion(raw[:, 3:]), seg)
    assert wrong.std(axis=0).max() > 0.05


@needs_kth
def test_giver_arm_matches_the_documented_recording() -> None:
    arm = read_recording(KTH / "giver", "motive-csv", Config())
    assert (arm.profile, arm.up_axis, arm.n_frames, arm.tip_source) == \
        ("motive", "+z", 801, "hand_length")
    np.testing.assert_allclose(np.linalg.norm(arm.elbow - arm.shoulder, axis=1), 0.252,
                               atol=5e-4)
    np.testing.assert_allclose(arm.shoulder[0, 2], 1.27, atol=0.01)
    np.testing.assert_allclose(np.linalg.norm(arm.fingertip - arm.wrist, axis=1), 0.08,
                               atol=1e-9)
    frames = arm_frames_of(arm, Config(), "giver")
    w = frames[["w_x", "w_y", "w_z"]].to_numpy()
    assert 0.84 < w[0, 2] < 0.88 and w[:, 2].max() > 1.08  # wrist 0.86 m -> 1.10 m
    # the fast reach near frame 496 (SOURCES.md); 6 Hz low-passed fingertip peak ~1.6 m/s
    peak = int(np.nanargmax(frames["p_speed_mps"].to_numpy()))  # frames from 0
    assert abs(peak - 496) < 30
    assert 1.2 < frames["p_speed_mps"].max() < 3.0


@needs_kth
def test_giver_and_taker_face_each_other() -> None:
    giver = read_recording(KTH / "giver", "motive-csv", Config())
    taker = read_recording(KTH / "taker", "motive-csv", Config())
    assert giver.forward @ taker.forward < -0.9


@needs_kth
def test_hand_length_is_configurable() -> None:
    arm = read_recording(KTH / "taker", "motive-csv",
                         Config(ingest=IngestConfig(motive_hand_length_m=0.0)))
    np.testing.assert_array_equal(arm.fingertip, arm.wrist)


def _write_person(tmp_path: Path, n=20, quaternions_xyzw: dict[str, np.ndarray] | None = None,
                  **override: str) -> Path:
    """Motive bone files of a standing person at ``tmp_path/p``.

    Each bone's quaternion column q0..q3 (x, y, z, w) is near the identity unless
    ``quaternions_xyzw`` gives it, (n, 4); ``override`` replaces a bone file's whole text.
    """
    rng = np.random.default_rng(1)
    positions = {"hip": (0, 0, 1.0), "head": (0, 0, 1.6), "RUArm": (0, -0.2, 1.4),
                 "RFArm": (0, -0.2, 1.12), "RHand": (0.25, -0.2, 1.12), "LUArm": (0, 0.2, 1.4)}
    for bone, p in positions.items():
        q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)) + rng.normal(0, 1e-4, (n, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        if quaternions_xyzw is not None and bone in quaternions_xyzw:
            q = quaternions_xyzw[bone]
        rows = np.hstack([np.tile(p, (n, 1)), q])
        text = "x,y,z,q0,q1,q2,q3\n" + "\n".join(",".join(f"{v:.12f}" for v in r) for r in rows)
        path = motive_csv.bone_path(tmp_path / "p", bone)
        path.write_text(override.get(bone, text) if bone in override else text + "\n")
    return tmp_path / "p"


def test_synthetic_person_reads(tmp_path) -> None:
    arm = read_recording(_write_person(tmp_path), "motive-csv", Config())
    assert arm.up_axis == "+z"
    np.testing.assert_allclose(arm.forward, [1, 0, 0], atol=1e-12)  # (L-R) x up = +y x +z


@pytest.mark.parametrize(("bone", "content", "message"), [
    ("RHand", "", "empty file"),
    ("RFArm", "x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n", "expected header"),
    ("RUArm", "x,y,z,q0,q1,q2,q3\n0,0,0,0,0,0,1\n0,0,1.2.3,0,0,0,1\n", "bad data"),
    ("RUArm", "x,y,z,q0,q1,q2,q3\n0,0,0,0,0,0,1\n0,0,nan,0,0,0,1\n", "line 3: non-finite"),
    ("LUArm", "x,y,z,q0,q1,q2,q3\n0,0,0,0,0,0,2\n", "quaternion norm 2"),
    ("hip", "x,y,z,q0,q1,q2,q3\n" + "0,0,1,0,0,0,1\n" * 5, "different numbers of frames"),
    ("hip", "x,y,z,q0,q1,q2,q3\n" + ",,,,,,\n" * 20, "no values: all 20 rows are empty"),
    ("head", "x,y,z,q0,q1,q2,q3\n", "zero frames"),
])
def test_bad_motive_files(tmp_path, bone, content, message) -> None:
    prefix = _write_person(tmp_path, **{bone: content})
    with pytest.raises(InputError, match=message):
        read_recording(prefix, "motive-csv", Config())


def test_missing_bone_file(tmp_path) -> None:
    prefix = _write_person(tmp_path)
    motive_csv.bone_path(prefix, "RFArm").unlink()
    with pytest.raises(InputError, match="bone file missing"):
        read_recording(prefix, "motive-csv", Config())


def test_prefix_of_rhand_file() -> None:
    assert motive_csv.prefix_of("a/giver_RHand_pose_saved.csv") == Path("a/giver")
    assert motive_csv.prefix_of("a/giver_RUArm_pose_saved.csv") is None
    assert motive_csv.prefix_of("a/_RHand_pose_saved.csv") is None


def _rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """R = I + sin θ K + (1 − cos θ) K² for a unit axis and angles θ (N,) rad, (N, 3, 3)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def test_hand_rotation_and_fingertip_of_a_synthetic_recording(tmp_path) -> None:
    """The RHand bone turning 0 → 90° about a = (0, 0.6, 0.8), written as q0..q3 = x, y, z, w.

    The reader's w, x, y, z must be ±(cos θ/2, sin θ/2 a) (q ≡ −q: every other frame is
    written negated), the wrist rotation the Rodrigues matrix of (a, θ), and the fingertip
    the configured hand length along the rotated local −x axis. Tolerance 1e-9 (values
    written with 12 decimals).
    """
    n, hand_length = 31, 0.11
    axis = np.array([0.0, 0.6, 0.8])
    theta = np.linspace(0.0, np.pi / 2, n)
    wxyz = np.column_stack([np.cos(theta / 2), np.sin(theta / 2)[:, None] * axis])
    wxyz[1::2] *= -1.0
    prefix = _write_person(tmp_path, n, quaternions_xyzw={"RHand": np.roll(wxyz, -1, axis=1)})

    read = motive_csv.read_motive_bones(prefix).quaternions_wxyz["RHand"]
    assert_same_rotation(read, wxyz, atol=1e-9)
    np.testing.assert_allclose(np.abs(read), np.abs(wxyz), atol=1e-9)

    arm = read_recording(prefix, "motive-csv",
                         Config(ingest=IngestConfig(motive_hand_length_m=hand_length)))
    rot = _rodrigues(axis, theta)
    np.testing.assert_allclose(arm.wrist_rotation, rot, atol=1e-9)
    tip = arm.fingertip - arm.wrist
    np.testing.assert_allclose(tip, hand_length * rot[:, :, 0] * -1.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(tip, axis=1), hand_length, atol=1e-9)
    # by hand: θ = 0 keeps −x; θ = 90° turns −x into a × (−x) + a (a·(−x)) = (0, −0.8, 0.6)
    np.testing.assert_allclose(tip[0], [-hand_length, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(tip[-1], hand_length * np.array([0.0, -0.8, 0.6]), atol=1e-9)


# --- occlusion gaps: empty cells and rows are missing values, short files padded ----------

HEADER = "x,y,z,q0,q1,q2,q3\n"
ROW = "0.1,0.2,1.3,0,0,0,1"


def _bone_text(n: int = 20, **replace: str) -> str:
    """``n`` rows of ROW; ``replace`` maps a 1-based file line number (``_5``) to its text."""
    lines = [HEADER.rstrip("\n")] + [ROW] * n
    for number, text in replace.items():
        lines[int(number.lstrip("_")) - 1] = text
    return "\n".join(lines) + "\n"


def test_empty_cells_are_missing_values(tmp_path) -> None:
    prefix = _write_person(tmp_path, RHand=_bone_text(_4="0.1,,1.3,0,0,0,1",
                                                       _9="0.1,0.2, ,0,0,,1"))
    bones = motive_csv.read_motive_bones(prefix)
    pos, quat = bones.positions["RHand"], bones.quaternions_wxyz["RHand"]
    assert pos.shape == (20, 3)
    np.testing.assert_array_equal(pos[2], [0.1, np.nan, 1.3])   # file line 4 = frame 2
    np.testing.assert_array_equal(pos[7], [0.1, 0.2, np.nan])   # line 9: a blank cell too
    np.testing.assert_array_equal(quat[7], [1.0, 0.0, 0.0, np.nan])  # q2 (z) missing
    assert np.isfinite(np.delete(pos, [2, 7], axis=0)).all()
    assert bones.missing_rows == {"RUArm": 0, "RFArm": 0, "RHand": 2, "LUArm": 0, "head": 0,
                                  "hip": 0}
    assert bones.notes == ("RHand: 2 frames with missing values (empty cells or rows) read "
                           "as NaN",)


@pytest.mark.parametrize("row", [",,,,,,", "", "   ", " , ,\t, , , , "])
def test_an_empty_row_is_a_missing_frame(tmp_path, row) -> None:
    prefix = _write_person(tmp_path, RFArm=_bone_text(_6=row, _7=row))
    bones = motive_csv.read_motive_bones(prefix)
    assert bones.n_frames == 20
    assert np.isnan(bones.positions["RFArm"][4:6]).all()
    assert np.isnan(bones.quaternions_wxyz["RFArm"][4:6]).all()
    np.testing.assert_array_equal(bones.positions["RFArm"][6], [0.1, 0.2, 1.3])
    assert bones.missing_rows["RFArm"] == 2


def test_blank_lines_at_the_end_are_no_frames_but_empty_rows_are(tmp_path) -> None:
    prefix = _write_person(tmp_path, head=_bone_text() + "\n\n  \n",
                           hip=_bone_text(18) + ",,,,,,\n,,,,,,\n")
    bones = motive_csv.read_motive_bones(prefix)
    assert bones.n_frames == 20
    assert bones.missing_rows["head"] == 0 and bones.missing_rows["hip"] == 2


@pytest.mark.parametrize("short", [1, 2])  # 2 of 20 = 10 %: still padded
def test_a_bone_file_with_fewer_rows_is_padded(tmp_path, short) -> None:
    prefix = _write_person(tmp_path, RHand=_bone_text(20 - short))
    bones = motive_csv.read_motive_bones(prefix)
    assert bones.n_frames == 20
    assert all(p.shape == (20, 3) for p in bones.positions.values())
    assert np.isnan(bones.positions["RHand"][-short:]).all()
    assert np.isnan(bones.quaternions_wxyz["RHand"][-short:]).all()
    np.testing.assert_array_equal(bones.positions["RHand"][:-short],
                                  np.tile([0.1, 0.2, 1.3], (20 - short, 1)))
    assert bones.missing_rows["RHand"] == short
    assert bones.notes == (f"RHand: {short} rows fewer than RUArm (20): padded with missing "
                           "frames at the end",)


def test_a_bone_file_more_than_10_percent_short_is_refused_by_name(tmp_path) -> None:
    prefix = _write_person(tmp_path, RFArm=_bone_text(17))  # 3 of 20 = 15 %
    with pytest.raises(InputError) as info:
        motive_csv.read_motive_bones(prefix)
    assert info.value.path == str(motive_csv.bone_path(prefix, "RFArm"))
    assert info.value.reason == ("bone files have different numbers of frames: 17 here, 20 in "
                                 "RUArm (more than 10% fewer)")


def test_text_in_a_cell_is_still_an_error_with_its_line(tmp_path) -> None:
    prefix = _write_person(tmp_path, RHand=_bone_text(_3=",,,,,,", _5="0.1,,abc,0,0,0,1"))
    with pytest.raises(InputError, match=r"bad data: line 5: z is not a number: 'abc'"):
        motive_csv.read_motive_bones(prefix)


def test_the_sha256_covers_the_bytes_read_with_gaps_too(tmp_path) -> None:
    prefix = _write_person(tmp_path, RHand=_bone_text(19, _4=",,,,,,"))
    bones = motive_csv.read_motive_bones(prefix)
    digest = hashlib.sha256()
    for bone in motive_csv.ARM_BONES:
        digest.update(motive_csv.bone_path(prefix, bone).read_bytes())
    assert bones.sha256 == digest.hexdigest() == motive_csv.motive_sha256(prefix)
