"""Hostile Motive CSV bone files: one InputError per file, naming the line and column.

Bounds are the reader's documented ones: |x|, |y|, |z| ≤ 1e4 (metres in Motive's export),
finite values, rows ≤ 7 × 64 characters, files ≤ ``pipeline.io.bvh.MAX_FILE_BYTES``; a
UTF-8 byte order mark is accepted. Empty or blank cells and rows are missing values (NaN),
not errors; a row with another number of cells, or text that is not a number, still is.
"""

from pathlib import Path

import numpy as np
import pytest

from pipeline.config import Config
from pipeline.errors import InputError
from pipeline.io import bvh, motive_csv
from pipeline.io.recording import read_recording
from tests.io.test_motive_csv import _write_person

HEADER = "x,y,z,q0,q1,q2,q3\n"
ROW = "0.1,0.2,1.3,0,0,0,1\n"


def _reason(prefix: Path) -> str:
    with pytest.raises(InputError) as info:
        read_recording(prefix, "motive-csv", Config())
    return info.value.reason


def _rows(n: int = 20, **replace: str) -> str:
    """A bone file of ``n`` rows; ``replace`` maps a 1-based file line number to its text."""
    lines = [HEADER] + [ROW] * n
    for number, text in replace.items():
        lines[int(number.lstrip("_")) - 1] = text
    return "".join(lines)


@pytest.mark.parametrize(("line", "column", "value"), [
    ("nan,0,1,0,0,0,1\n", "x", "nan"), ("0,0,1,0,inf,0,1\n", "q1", "inf"),
    ("0,-inf,1,0,0,0,1\n", "y", "-inf")])
def test_non_finite_values_name_line_and_column(tmp_path, line, column, value) -> None:
    prefix = _write_person(tmp_path, RUArm=_rows(_6=line))
    assert _reason(prefix) == f"line 6: non-finite {column} = {value} (lost tracking?)"


@pytest.mark.parametrize(("line", "column", "shown"), [
    ("10000.5,0,1,0,0,0,1\n", "x", "10000.5"), ("0,-2e5,1,0,0,0,1\n", "y", "-200000"),
    ("0,0,1e300,0,0,0,1\n", "z", "1e+300")])
def test_absurd_positions_are_refused_with_line_and_column(tmp_path, line, column,
                                                           shown) -> None:
    prefix = _write_person(tmp_path, RHand=_rows(_9=line))
    assert _reason(prefix) == (f"line 9: {column} = {shown}, beyond ±10000 (metres in "
                               "Motive's export): not a tracked position")


def test_a_position_at_the_bound_is_accepted(tmp_path) -> None:
    prefix = _write_person(tmp_path, RHand=_rows(_3="10000,-10000,1,0,0,0,1\n"))
    bones = motive_csv.read_motive_bones(prefix)
    np.testing.assert_array_equal(bones.positions["RHand"][1, :2], [1e4, -1e4])


def test_a_utf8_byte_order_mark_is_accepted(tmp_path) -> None:
    prefix = _write_person(tmp_path)
    path = motive_csv.bone_path(prefix, "RFArm")
    plain = read_recording(prefix, "motive-csv", Config())
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    with_bom = read_recording(prefix, "motive-csv", Config())
    np.testing.assert_array_equal(with_bom.elbow, plain.elbow)


def test_a_header_with_control_characters_is_escaped_and_cut(tmp_path) -> None:
    bad = "\x1b[2J" + "x" * 300 + "\n" + ROW  # 304 characters, within 7 × 64
    reason = _reason(_write_person(tmp_path, head=bad))
    assert reason == ("line 1: expected header x,y,z,q0,q1,q2,q3, got "
                      + repr("\x1b[2J" + "x" * 76) + "…")
    assert reason.isprintable()


def test_a_bad_token_is_named_by_line_and_column(tmp_path) -> None:
    prefix = _write_person(tmp_path, hip=_rows(_4="0,0,1,0,\x1b[31m,0,1\n"))
    assert _reason(prefix) == r"bad data: line 4: q1 is not a number: '\x1b[31m'"


def test_a_whitespace_row_is_a_missing_frame(tmp_path) -> None:
    prefix = _write_person(tmp_path, hip=_rows(_4="   \n"))
    bones = motive_csv.read_motive_bones(prefix)
    assert np.isnan(bones.positions["hip"][2]).all() and bones.missing_rows["hip"] == 1


@pytest.mark.parametrize(("line", "found"), [("0,0,1\n", 3), (",,,,,\n", 6), (",,,,,,,\n", 8),
                                             ("0,0,1,0,0,0,1,\n", 8)])
def test_a_row_with_another_number_of_cells_is_refused(tmp_path, line, found) -> None:
    prefix = _write_person(tmp_path, hip=_rows(_4=line))
    assert _reason(prefix) == f"bad data: line 4: expected 7 values, found {found}"


def test_line_numbers_count_empty_rows(tmp_path) -> None:
    prefix = _write_person(tmp_path, RFArm=_rows(_3="\n", _4=",,,,,,\n", _7="0,0,1,0,0,0,x\n"))
    assert _reason(prefix) == "bad data: line 7: q3 is not a number: 'x'"


def test_a_written_nan_beside_an_empty_cell_is_still_refused(tmp_path) -> None:
    prefix = _write_person(tmp_path, RUArm=_rows(_5=",0,1,0,nan,0,1\n"))
    assert _reason(prefix) == "line 5: non-finite q1 = nan (lost tracking?)"


def test_a_file_of_empty_rows_is_refused(tmp_path) -> None:
    prefix = _write_person(tmp_path, RHand=HEADER + "\n" * 5 + ",,,,,,\n")
    assert _reason(prefix) == "no values: all 6 rows are empty"


def test_a_quaternion_with_a_missing_cell_skips_the_norm_check(tmp_path) -> None:
    """0.5 is no unit quaternion, but with q2 missing the frame is missing, not refused."""
    prefix = _write_person(tmp_path, LUArm=_rows(_6="0,0,1,0,0.5,,0.5\n"))
    bones = motive_csv.read_motive_bones(prefix)
    assert np.isnan(bones.quaternions_wxyz["LUArm"][4, 3])


def test_a_long_row_is_refused_before_it_is_tokenised(tmp_path) -> None:
    """7 values × 64 characters = 448: a row of 449 characters is refused."""
    prefix = _write_person(tmp_path, head=_rows(_5="0," * 224 + "1\n"))  # 449 characters
    assert _reason(prefix) == ("line 5: line of 449 characters, more than 7 values take (at "
                               "most 64 characters each)")


def test_a_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path, monkeypatch
                                                                 ) -> None:
    prefix = _write_person(tmp_path)
    path = motive_csv.bone_path(prefix, "RUArm")
    size = path.stat().st_size
    monkeypatch.setattr(bvh, "MAX_FILE_BYTES", size - 1)
    real = Path.read_bytes

    def read_small(self: Path) -> bytes:
        assert self.stat().st_size < size, f"{self} was read"
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", read_small)
    with pytest.raises(InputError) as info:
        read_recording(prefix, "motive-csv", Config())
    assert info.value.path == str(path)
    assert info.value.reason.startswith(f"file of {size} bytes, more than the {size - 1} bytes")
    # the hash ingest takes first reads no file over the limit either (read_small checks)
    assert len(motive_csv.motive_sha256(prefix)) == 64
