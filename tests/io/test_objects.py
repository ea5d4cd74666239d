"""Object recordings: Motive rigid-body CSV, CSV with a time column, BVH root; bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.io.bvh import format_bvh, make_skeleton
from pipeline.io.objects import object_file, read_object_positions
from tests.shared_data import SHARED_DATA

DT = 1 / 120
KTH = SHARED_DATA / "motive-csv" / "kth-handover-sample"
BVH_DIR = SHARED_DATA / "bvh"


def write_csv(path: Path, header: str, rows: list[str]) -> Path:
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_motive_rigid_body_rows_are_frames_and_empty_cells_are_nan(tmp_path) -> None:
    path = write_csv(tmp_path / "baton_pose_saved.csv", "x,y,z,q0,q1,q2,q3",
                     ["0.1,0.2,0.3,0,0,0,1", ",,,,,,", "0.4,,0.6,0,0,0,1"])
    xyz, notes = read_object_positions(tmp_path / "baton", 3, DT, 1.0)  # the prefix
    np.testing.assert_array_equal(xyz, [[0.1, 0.2, 0.3], [np.nan] * 3, [0.4, np.nan, 0.6]])
    assert notes == ()
    assert object_file(tmp_path / "baton") == path


def test_a_shorter_recording_is_padded_and_a_longer_one_cut(tmp_path) -> None:
    path = write_csv(tmp_path / "o.csv", "x,y,z", ["1,2,3", "4,5,6"])
    padded, notes = read_object_positions(path, 4, DT, 1.0)
    np.testing.assert_array_equal(padded, [[1, 2, 3], [4, 5, 6], [np.nan] * 3, [np.nan] * 3])
    assert notes == (f"object recording {path}: 2 samples for 4 frames: the last 2 frames have "
                     "no object position",)
    cut, notes = read_object_positions(path, 1, DT, 1.0)
    np.testing.assert_array_equal(cut, [[1, 2, 3]])
    assert notes == (f"object recording {path}: 2 samples for 1 frames: the last 1 left out",)


def test_a_time_column_is_resampled_to_the_frame_times(tmp_path) -> None:
    # x = 2 t, y = 1 - t sampled every 0.05 s from t = 0.02 s to 0.47 s, the columns in
    # another order with an extra one: linear interpolation of a linear motion is exact
    t = 0.02 + 0.05 * np.arange(10)
    rows = [f"{1 - ti!r},{ti!r},7,{2 * ti!r},0.5" for ti in t.tolist()]
    path = write_csv(tmp_path / "o.csv", "y,t_s,ignored,x,z", rows)
    frames = 60  # 0 .. 0.4917 s
    xyz, notes = read_object_positions(path, frames, DT, 1.0)
    ft = np.arange(frames) * DT
    inside = (ft >= t[0]) & (ft <= t[-1])
    np.testing.assert_allclose(xyz[inside], np.column_stack(
        [2 * ft, 1 - ft, np.full(frames, 0.5)])[inside], rtol=0, atol=1e-12)
    # before 0.02 s (frames 0-2) and after 0.47 s (57-59): no object position
    np.testing.assert_array_equal(np.flatnonzero(~inside), [0, 1, 2, 57, 58, 59])
    assert np.isnan(xyz[~inside]).all() and notes == ()


def test_a_gap_in_a_timed_recording_stays_a_gap(tmp_path) -> None:
    rows = ["0.0,0,0,0", "0.1,1,1,1", "0.2,,,", "0.3,3,3,3"]
    path = write_csv(tmp_path / "o.csv", "t_s,x,y,z", rows)
    xyz, _ = read_object_positions(path, 37, 1 / 120, 1.0)  # 0 .. 0.3 s
    ft = np.arange(37) / 120
    gap = (ft > 0.1) & (ft < 0.3)  # between the NaN sample and its neighbours
    assert np.isnan(xyz[gap]).all() and np.isfinite(xyz[~gap]).all()
    np.testing.assert_allclose(xyz[ft <= 0.1, 0], 10 * ft[ft <= 0.1], atol=1e-12)


def one_joint_bvh(path: Path, positions_cm: np.ndarray, frame_time_s: float) -> Path:
    sk = make_skeleton([("mug", -1, (0, 0, 0), ("Xposition", "Yposition", "Zposition",
                                                 "Yrotation"))], {0: (0, 5, 0)})
    values = np.column_stack([positions_cm, np.linspace(0, 90, len(positions_cm))])
    path.write_text(format_bvh(sk, frame_time_s, values))
    return path


def test_a_bvh_object_is_its_root_position_in_metres(tmp_path) -> None:
    p = np.column_stack([np.arange(5.0), np.full(5, 100.0), np.arange(5.0) * -2])
    path = one_joint_bvh(tmp_path / "mug.bvh", p, DT)
    xyz, notes = read_object_positions(path, 5, DT, 0.01)
    np.testing.assert_allclose(xyz, p * 0.01, rtol=0, atol=1e-12)
    assert notes == ()
    # at 60 Hz for a 120 Hz arm: resampled, x = 1 cm per BVH frame = 0.5 cm per arm frame
    path = one_joint_bvh(tmp_path / "slow.bvh", p, 2 * DT)
    xyz, notes = read_object_positions(path, 9, DT, 0.01)
    # the file's frame time has 8 decimals (0.01666667 s): relative error 2e-7
    np.testing.assert_allclose(xyz[:, 0], 0.005 * np.arange(9), rtol=3e-7, atol=1e-15)
    assert notes == (f"object recording {path}: frame time {2 * DT:g} s resampled to the "
                     f"recording's {DT:g} s",)


@pytest.mark.skipif(not KTH.is_dir(), reason=f"Motive CSV sample not found at {KTH}")
def test_the_kth_baton_is_read_by_its_prefix() -> None:
    xyz, notes = read_object_positions(KTH / "baton", 801, DT, 1.0)
    raw = np.loadtxt(KTH / "baton_pose_saved.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(xyz, raw[:, :3])
    assert notes == ()


@pytest.mark.skipif(not BVH_DIR.is_dir(), reason=f"shared BVH samples not found at {BVH_DIR}")
def test_the_manipnet_mug_is_read_as_an_object() -> None:
    xyz, notes = read_object_positions(BVH_DIR / "manipnet" / "mug1.bvh", 4000, 0.008333334, 1)
    assert xyz.shape == (4000, 3) and np.isfinite(xyz).all() and notes == ()
    first = (BVH_DIR / "manipnet" / "mug1.bvh").read_text().split("Frame Time:")[1]
    np.testing.assert_allclose(xyz[0], [float(v) for v in first.split()[1:4]], atol=1e-12)


@pytest.mark.parametrize(("header", "rows", "message"), [
    ("a,b,c", ["1,2,3"], r"line 1: no column x, y, z: an object recording has the columns"),
    ("x,y,z,x", ["1,2,3,4"], r"line 1: repeated column x"),
    ("x,y,z", ["1,2"], r"line 2: expected 3 values, found 2"),
    ("x,y,z", ["1,2,3", "1,oops,3"], r"line 3: column 2 is not a number: 'oops'"),
    ("x,y,z,t_s", ["1,2,3,0", "1,2,3,"], r"line 3: t_s is empty or not finite"),
    ("x,y,z,t_s", ["1,2,3,0.1", "1,2,3,0.1"], r"line 3: t_s must increase from row to row"),
    ("x,y,z", [], r"no data rows"),
])
def test_a_bad_csv_is_refused_naming_the_file_and_line(tmp_path, header, rows,
                                                      message) -> None:
    path = write_csv(tmp_path / "bad.csv", header, rows)
    with pytest.raises(InputError, match=rf"^{path!s}: {message}") as info:
        read_object_positions(path, 3, DT, 1.0)
    assert info.value.path == str(path)


def test_a_missing_or_empty_file_is_refused(tmp_path) -> None:
    with pytest.raises(InputError, match=r"nothing_pose_saved\.csv: object recording not "
                                         r"found$"):
        read_object_positions(tmp_path / "nothing", 3, DT, 1.0)
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(InputError, match=r"e\.csv: empty file$"):
        read_object_positions(tmp_path / "e.csv", 3, DT, 1.0)
    with pytest.raises(InputError, match=r"none\.bvh: cannot read file"):
        read_object_positions(tmp_path / "none.bvh", 3, DT, 1.0)
