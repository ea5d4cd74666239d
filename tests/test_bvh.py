"""BVH reading and vectorised FK: bvhio agreement on real files, hand-derived answers."""

from pathlib import Path

import bvhio
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from shared_data import SHARED_DATA

from pipeline.io.bvh import (
    end_site_positions,
    format_bvh,
    forward_kinematics,
    make_skeleton,
    parse_bvh,
    read_bvh,
)
from pipeline.io.profiles import detect_profile, detect_unit

BVH_DIR = SHARED_DATA / "bvh"
BVH_FILES = sorted(BVH_DIR.rglob("*.bvh")) if BVH_DIR.is_dir() else []
ROT = ("Zrotation", "Xrotation", "Yrotation")
POS = ("Xposition", "Yposition", "Zposition")
FK_TOLERANCE_M = 1e-5  # SPEC §2: agreement with bvhio after unit scaling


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
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "r.bvh"
        path.write_text(text)
        rec = parse_bvh(path, path.read_bytes())
    np.testing.assert_allclose(rec.values, values, atol=5e-7)
    np.testing.assert_allclose(rec.frame_time_s, frame_time_s, rtol=1e-8)
    assert rec.skeleton.names == sk.names
    np.testing.assert_array_equal(rec.skeleton.parents, sk.parents)


@pytest.mark.skipif(not BVH_FILES, reason=f"shared BVH samples not found at {BVH_DIR}")
def test_offsets_are_float64_from_text() -> None:
    rec = read_bvh(BVH_DIR / "optitrack" / "test_optitrack_frames0000-2199.bvh")
    # "OFFSET -0.299731 0.000000 0.000000" for RightForeArm, exactly as written
    assert rec.skeleton.offsets[rec.skeleton.index("RightForeArm")][0] == -0.299731
