"""BVH reading, writing and vectorised FK: bvhio agreement on real files, hand-derived answers,
read → write → read round trips."""

import os
import tempfile
from pathlib import Path

import bvhio
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pipeline.io.bvh import (
    CHANNEL_NAMES,
    JOINT_CHANNELS,
    ROOT_CHANNELS,
    BvhRecording,
    end_site_positions,
    format_bvh,
    forward_kinematics,
    make_skeleton,
    parse_bvh,
    read_bvh,
    write_bvh,
)
from pipeline.io.profiles import detect_profile, detect_unit
from tests.shared_data import SHARED_DATA

BVH_DIR = SHARED_DATA / "bvh"
BVH_FILES = sorted(BVH_DIR.rglob("*.bvh")) if BVH_DIR.is_dir() else []
ROT = ("Zrotation", "Xrotation", "Yrotation")
POS = ("Xposition", "Yposition", "Zposition")
FK_TOLERANCE_M = 1e-5  # docs/method.md §Swivel angle: agreement with bvhio after unit scaling


def _unit_scale(path: Path) -> float:
    """Metres per file unit via the profile, or 1 for files without an arm (strictest)."""
    rec = read_bvh(path)
    sk = rec.skeleton
    try:
        profile = detect_profile(str(path), sk.names, sk.parents)
    except Exception:
        return 1.0
    pos, _ = forward_kinematics(rec, [sk.index(profile.shoulder), sk.index(profile.elbow)],
                                frames=slice(0, 1))
    return detect_unit(str(path), float(np.linalg.norm(pos[0, 1] - pos[0, 0])), profile.unit)[1]


@pytest.mark.skipif(not BVH_FILES, reason=f"shared BVH samples not found at {BVH_DIR}")
@pytest.mark.parametrize("path", BVH_FILES, ids=lambda p: p.relative_to(BVH_DIR).as_posix())
def test_fk_matches_bvhio_on_every_joint(path: Path) -> None:
    rec = read_bvh(path)
    positions, _ = forward_kinematics(rec)
    scale = _unit_scale(path)
    root = bvhio.readAsHierarchy(str(path))
    joints = [j for j, _, _ in root.layout()]
    assert [j.Name for j in joints] == list(rec.skeleton.names)
    for frame in sorted({0, rec.n_frames // 2, rec.n_frames - 1}):
        root.loadPose(frame)
        reference = np.array([list(j.PositionWorld) for j in joints], dtype=np.float64)
        np.testing.assert_allclose(positions[frame] * scale, reference * scale, rtol=0,
                                   atol=FK_TOLERANCE_M, err_msg=f"frame {frame}")


def _arm_skeleton(channels=ROT, end=(-0.25, 0.0, 0.0)):
    return make_skeleton(
        [("Hip", -1, (0.0, 0.0, 0.0), POS + ROT),
         ("RUArm", 0, (-0.2, 0.0, 0.0), channels),
         ("RFArm", 1, (-0.3, 0.0, 0.0), channels)],
        {2: end})


def _parse(tmp_path: Path, text: str, name: str = "t.bvh"):
    path = tmp_path / name
    path.write_text(text)
    return read_bvh(path)


def test_known_answer_elbow_bend(tmp_path: Path) -> None:
    # root at (1, 2, 3); shoulder turned +90° about Z: the upper arm (-x) points to -y;
    # elbow bent +90° about its Z: the forearm then points along +x in the world.
    values = np.array([[1.0, 2.0, 3.0, 0, 0, 0, 90.0, 0, 0, 90.0, 0, 0]])
    rec = _parse(tmp_path, format_bvh(_arm_skeleton(), 1 / 120, values))
    pos, rot = forward_kinematics(rec)
    np.testing.assert_allclose(pos[0, 1], [0.8, 2.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(pos[0, 2], [0.8, 1.7, 3.0], atol=1e-12)
    tip = end_site_positions(rec, 2, pos[:, 2], rot[:, 2])
    np.testing.assert_allclose(tip[0], [1.05, 1.7, 3.0], atol=1e-12)


def test_channel_order_is_intrinsic_in_file_order(tmp_path: Path) -> None:
    # RFArm turns Z then X (intrinsic): R = Rz(90) Rx(90) maps its local +y to
    # Rz(90) z = +z (the extrinsic reading Rx(90) Rz(90) would give -x).
    rec_zx = _parse(tmp_path, format_bvh(
        _arm_skeleton(channels=("Zrotation", "Xrotation"), end=(0.0, 0.1, 0.0)),
        1 / 120, np.array([[0, 0, 0, 0, 0, 0, 0, 0, 90.0, 90.0]])), "zx.bvh")
    pos, rot = forward_kinematics(rec_zx)
    tip = end_site_positions(rec_zx, 2, pos[:, 2], rot[:, 2])
    np.testing.assert_allclose(pos[0, 2], [-0.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(tip[0] - pos[0, 2], [0.0, 0.0, 0.1], atol=1e-12)


def test_position_channels_replace_offset(tmp_path: Path) -> None:
    sk = make_skeleton([("Hip", -1, (5.0, 5.0, 5.0), POS + ROT),
                        ("Spine", 0, (0.0, 1.0, 0.0), ("Yposition", *ROT))])
    values = np.array([[1.0, 2.0, 3.0, 0, 0, 0, 0.5, 0, 0, 0]])
    pos, _ = forward_kinematics(_parse(tmp_path, format_bvh(sk, 0.01, values)))
    np.testing.assert_allclose(pos[0], [[1.0, 2.0, 3.0], [1.0, 2.5, 3.0]], atol=1e-12)


def test_subset_of_joints_equals_full_fk(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    values = rng.uniform(-90, 90, size=(50, 12))
    rec = _parse(tmp_path, format_bvh(_arm_skeleton(), 1 / 120, values))
    full, full_r = forward_kinematics(rec)
    part, part_r = forward_kinematics(rec, joints=[2, 1], frames=slice(10, 20))
    np.testing.assert_allclose(part, full[10:20][:, [2, 1]], atol=1e-12)
    np.testing.assert_allclose(part_r, full_r[10:20][:, [2, 1]], atol=1e-12)


def test_mixed_line_endings_and_blank_lines(tmp_path: Path) -> None:
    values = np.array([[0, 0, 0, 0, 0, 0, 10, 20, 30, 40, 50, 60.0]] * 3)
    text = format_bvh(_arm_skeleton(), 1 / 120, values)
    lines = text.split("\n")
    weird = "\r\n".join(lines[:5]) + "\n\n" + "\r".join(lines[5:12]) + "\n" + "\n".join(lines[12:])
    a = _parse(tmp_path, text, "a.bvh")
    b = _parse(tmp_path, weird, "b.bvh")
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.skeleton.offsets, b.skeleton.offsets)


FRAME_LAYOUTS = [  # (name, how a frame line is rewritten): all read as the same values
    ("single spaces", lambda line: line),
    ("tabs", lambda line: line.replace(" ", "\t")),
    ("double spaces", lambda line: line.replace(" ", "  ")),
    ("trailing space", lambda line: line + " "),
    ("leading blanks", lambda line: " \t" + line),
    ("exponent notation", lambda line: " ".join(f"{float(v):.9e}" for v in line.split())),
]


@pytest.mark.parametrize(("layout", "rewrite"), FRAME_LAYOUTS, ids=[c[0] for c in FRAME_LAYOUTS])
@pytest.mark.parametrize("only_some_lines", [False, True])
def test_frame_line_layouts_read_the_same(tmp_path: Path, layout, rewrite,
                                          only_some_lines: bool) -> None:
    """The single-space fast path and the any-whitespace path give bit-identical values."""
    rng = np.random.default_rng(5)
    values = np.round(rng.uniform(-180, 180, size=(9, 12)), 6)
    text = format_bvh(_arm_skeleton(), 1 / 120, values)
    start = text.index("\n", text.index("Frame Time:")) + 1
    lines = text[start:].rstrip("\n").split("\n")
    assert len(lines) == 9
    picked = range(5, 9) if only_some_lines else range(len(lines))  # late lines: fallback
    lines = [rewrite(ln) if k in picked else ln for k, ln in enumerate(lines)]
    other = text[:start] + "\n".join(lines) + "\n"
    expected = _parse(tmp_path, text, "a.bvh").values
    np.testing.assert_array_equal(_parse(tmp_path, other, "b.bvh").values, expected)
    np.testing.assert_allclose(expected, values, rtol=0, atol=5e-7)


@settings(max_examples=25, deadline=None)
@given(arrays(np.float64, (4, 12), elements=st.floats(-179, 179)),
       st.floats(0.001, 0.1))
def test_format_parse_round_trip(values, frame_time_s) -> None:
    sk = _arm_skeleton()
    text = format_bvh(sk, frame_time_s, values, precision=6)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "r.bvh"
        path.write_text(text)
        rec = parse_bvh(path, path.read_bytes())
    np.testing.assert_allclose(rec.values, values, atol=5e-7)  # half the 6th decimal
    np.testing.assert_allclose(rec.frame_time_s, frame_time_s, atol=5e-9)  # 8 decimals
    assert rec.skeleton.names == sk.names
    np.testing.assert_array_equal(rec.skeleton.parents, sk.parents)


@pytest.mark.skipif(not BVH_FILES, reason=f"shared BVH samples not found at {BVH_DIR}")
def test_offsets_are_float64_from_text() -> None:
    rec = read_bvh(BVH_DIR / "optitrack" / "test_optitrack_frames0000-2199.bvh")
    # "OFFSET -0.299731 0.000000 0.000000" for RightForeArm, exactly as written
    assert rec.skeleton.offsets[rec.skeleton.index("RightForeArm")][0] == -0.299731


CHAIN = make_skeleton([("Root", -1, (0.0, 0.0, 0.0), ROOT_CHANNELS),
                       ("Upper", 0, (0.0, 1.0, 0.0), JOINT_CHANNELS),
                       ("Lower", 1, (-0.5, 0.0, 0.0), JOINT_CHANNELS)], {2: (-0.25, 0.0, 0.0)})


def test_motive_channel_order_known_answer() -> None:
    # frame 0: rest; frame 1: root moved 1 m in x, Upper turned +90° about z (−x arm -> −y)
    values = np.array([[0.0] * 12, [1.0, 0, 0, 0, 0, 0, 90.0, 0, 0, 0, 0, 0]])
    rec = BvhRecording("chain", CHAIN, 1 / 120, values)
    pos, rot = forward_kinematics(rec)
    np.testing.assert_allclose(pos[0], [[0, 0, 0], [0, 1, 0], [-0.5, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(pos[1], [[1, 0, 0], [1, 1, 0], [1, 0.5, 0]], atol=1e-12)
    np.testing.assert_allclose(end_site_positions(rec, 2, pos[:, 2], rot[:, 2])[1],
                               [1, 0.25, 0], atol=1e-12)


def test_write_bvh_is_atomic_and_bvhio_reads_it(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    values = np.hstack([rng.normal(0, 0.1, (5, 3)), rng.uniform(-80, 80, (5, 9))])
    path = tmp_path / "chain.bvh"
    assert write_bvh(path, CHAIN, 1 / 120, values) == path
    assert [p.name for p in tmp_path.iterdir()] == ["chain.bvh"]  # no temporary left behind
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # as open() would, not mkstemp's 0600
    root = bvhio.readAsHierarchy(str(path))
    joints = {j.Name: j for j, _, _ in root.layout()}
    got = []
    for frame in range(len(root.Keyframes)):
        root.loadPose(frame)
        got.append([list(joints[n].PositionWorld) for n in CHAIN.names])
    pos, _ = forward_kinematics(BvhRecording("chain", CHAIN, 1 / 120, np.round(values, 6)))
    np.testing.assert_allclose(np.array(got), pos, atol=1e-5)  # bvhio computes in float32
    text = path.read_text()
    assert "Frame Time: 0.00833333\n" in text and "\tCHANNELS 6 Xposition Yposition " \
        "Zposition Zrotation Xrotation Yrotation\n" in text and "End Site" in text


def test_format_bvh_rejects_wrong_column_count_and_writes_negative_zero_plain() -> None:
    with pytest.raises(ValueError, match="12 columns"):
        format_bvh(CHAIN, 1 / 120, np.zeros((2, 9)))
    text = format_bvh(CHAIN, 1 / 120, np.full((1, 12), -0.0))
    assert "-0.000000" not in text
    assert [CHAIN.channel_slice(j) for j in range(3)] == [slice(0, 6), slice(6, 9),
                                                           slice(9, 12)]


def test_skeleton_rejects_a_child_before_its_parent() -> None:
    with pytest.raises(ValueError, match="root"):
        make_skeleton([("A", 0, (0, 0, 0), ROT)])
    with pytest.raises(ValueError, match="'B': parent index 2 must precede it"):
        make_skeleton([("A", -1, (0, 0, 0), ROT), ("B", 2, (0, 0, 0), ROT),
                       ("C", 1, (0, 0, 0), ROT)])


def _read_text(text: str) -> BvhRecording:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "r.bvh"
        path.write_text(text)
        return read_bvh(path)


def _assert_same_recording(a: BvhRecording, b: BvhRecording, decimals: int, metres: float,
                           frame_time_decimals: int = 8) -> None:
    """Same tree, channels and frame time; numbers within half the last written decimal;
    FK positions of every joint within 1e-9 m (``metres`` per file unit)."""
    half = 0.5 * 10.0 ** -decimals
    assert b.skeleton.names == a.skeleton.names
    np.testing.assert_array_equal(b.skeleton.parents, a.skeleton.parents)
    assert b.skeleton.channels == a.skeleton.channels
    np.testing.assert_array_equal(b.skeleton.channel_start, a.skeleton.channel_start)
    np.testing.assert_allclose(b.skeleton.offsets, a.skeleton.offsets, rtol=0, atol=half)
    assert b.skeleton.end_sites.keys() == a.skeleton.end_sites.keys()
    for j, end in a.skeleton.end_sites.items():
        np.testing.assert_allclose(b.skeleton.end_sites[j], end, rtol=0, atol=half)
    assert abs(b.frame_time_s - a.frame_time_s) <= 0.5 * 10.0 ** -frame_time_decimals
    np.testing.assert_allclose(b.values, a.values, rtol=0, atol=half)
    pos_a, _ = forward_kinematics(a)
    pos_b, _ = forward_kinematics(b)
    np.testing.assert_allclose(pos_b * metres, pos_a * metres, rtol=0, atol=1e-9)


@st.composite
def skeletons_and_values(draw):
    """A random tree (parents first), channel subsets in any order, End Sites on the leaves;
    every number already has at most 6 decimals, so writing it loses nothing."""
    n = draw(st.integers(1, 6))
    parents = [-1] + [draw(st.integers(0, i - 1)) for i in range(1, n)]
    rows = []
    for i, parent in enumerate(parents):
        chans = draw(st.permutations(CHANNEL_NAMES))[:draw(st.integers(1 if i == 0 else 0, 6))]
        offset = [draw(st.integers(-999_999, 999_999)) / 1e6 for _ in range(3)]
        rows.append((f"J{i}", parent, offset, tuple(chans)))
    leaves = [i for i in range(n) if i not in parents]
    sk = make_skeleton(rows, {i: [draw(st.integers(-999_999, 999_999)) / 1e6
                                  for _ in range(3)] for i in leaves})
    frames = draw(st.integers(1, 4))
    values = np.array([[draw(st.integers(-179_999_999, 179_999_999)) / 1e6
                        for _ in range(sk.n_channels)] for _ in range(frames)])
    return sk, values, draw(st.sampled_from([1 / 120, 1 / 30, 0.04, 0.0083333]))


@settings(max_examples=30, deadline=None)
@given(skeletons_and_values())
def test_read_write_read_synthetic(case) -> None:
    """A file the test builds → read → written by the writer → read: the same recording."""
    sk, values, frame_time_s = case
    first = _read_text(format_bvh(sk, frame_time_s, values))
    text = format_bvh(first.skeleton, first.frame_time_s, first.values)
    second = _read_text(text)
    _assert_same_recording(first, second, 6, metres=1.0)
    assert format_bvh(second.skeleton, second.frame_time_s, second.values) == text


@pytest.mark.skipif(not BVH_FILES, reason=f"shared BVH samples not found at {BVH_DIR}")
@pytest.mark.parametrize("path", BVH_FILES, ids=lambda p: p.relative_to(BVH_DIR).as_posix())
def test_read_write_read_shared_files(path: Path, tmp_path: Path) -> None:
    """Every shared file read, written with 12 decimals (frame time 15), read again.

    The files' numbers have at most 9 decimals (13 in a frame time) but for a few tiny values
    in exponent notation (e.g. 5.93834e-08), which lose what lies below the 12th decimal:
    numbers within half the last written decimal, FK positions within 1e-9 m.
    """
    first = read_bvh(path)
    out = write_bvh(tmp_path / path.name, first.skeleton, first.frame_time_s, first.values,
                    precision=12, frame_time_decimals=15)
    _assert_same_recording(first, read_bvh(out), 12, metres=_unit_scale(path),
                           frame_time_decimals=15)
