"""Motive CSV rows tokenised by polars against today's reader (numpy.loadtxt).

The reference is the reader with polars switched off (``POLARS_MIN_BYTES`` beyond any file).
Every bone file below is large enough for polars (~130 KB); each must give today's values
bit for bit and today's missing cells, or today's error (file, line and column).
"""

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.io import bvh, motive_csv
from tests.shared_data import SHARED_DATA

KTH = SHARED_DATA / "motive-csv" / "kth-handover-sample"
HEADER = "x,y,z,q0,q1,q2,q3"
N_ROWS = 1500


def rows(n: int = N_ROWS, seed: int = 0) -> list[str]:
    """``n`` rows of a moving bone: positions (m) and unit quaternions, 12 decimals."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = rng.uniform(-2, 2, size=(n, 3))
    return [",".join(f"{v:.12f}" for v in r) for r in np.hstack([p, q])]


def _edit(k: int, text: str):
    def variant(lines: list[str]) -> list[str]:
        lines[k] = text
        return lines
    return variant


def _cell(k: int, col: int, token: str):
    def variant(lines: list[str]) -> list[str]:
        cells = lines[k].split(",")
        cells[col] = token
        lines[k] = ",".join(cells)
        return lines
    return variant


VARIANTS: dict[str, Any] = {  # name: list of data rows -> list of data rows
    "clean": lambda ls: ls,
    "empty cells": lambda ls: [_cell(k, k % 7, "")(ls)[k] if k % 97 == 3 else ln
                               for k, ln in enumerate(ls)],
    "empty rows": _edit(40, ""),
    "comma rows": _edit(41, ",,,,,,"),
    "blank row with spaces": _edit(42, "   "),
    "blank cell with a space": _cell(43, 2, " "),
    "spaces around a cell": _cell(44, 2, " 0.5 "),
    "short row": _edit(45, "0.1,0.2,0.3,0,0,0"),
    "short row with an empty cell": _edit(45, "0.1,,0.3,0,0,0"),
    "long row": _edit(46, "0.1,0.2,0.3,0,0,0,1,1"),
    "trailing comma": lambda ls: [*ls[:47], ls[47] + ",", *ls[48:]],
    "text cell": _cell(48, 2, "abc"),
    "bad number": _cell(48, 2, "1.2.3"),
    "written nan": _cell(49, 1, "nan"),
    "written inf": _cell(49, 1, "-inf"),
    "overflow": _cell(49, 1, "1e400"),
    "position beyond": _cell(50, 0, "2e4"),
    "non-unit quaternion": _cell(51, 6, "3"),
    "first row empty": _edit(0, ""),
    "all rows empty": lambda ls: [",,,,,,"] * len(ls),
}


def _texts() -> dict[str, str]:
    out = {name: HEADER + "\n" + "\n".join(edit(rows())) + "\n" for name, edit in
           VARIANTS.items()}
    clean = out["clean"]
    out["CRLF"] = clean.replace("\n", "\r\n")
    out["no final LF"] = clean.rstrip("\n")
    out["blank lines at the end"] = clean + "\n\n  \n"
    out["byte order mark"] = "\ufeff" + clean
    out["non-ASCII cell"] = clean.replace(",", ",\u00a0", 1)
    return out


def _read(path: Path) -> Any:
    try:
        return motive_csv._read_bone(path)
    except InputError as exc:
        return exc


def assert_same(got: Any, expected: Any) -> None:
    if isinstance(expected, InputError):
        assert isinstance(got, InputError), f"expected {expected.reason!r}"
        assert (got.path, got.reason) == (expected.path, expected.reason)
        return
    assert not isinstance(got, InputError), f"unexpected error {got}"
    (values, data), (ref, ref_data) = got, expected
    assert data == ref_data
    assert values.dtype == ref.dtype and values.shape == ref.shape
    assert values.flags.c_contiguous and values.flags.writeable
    np.testing.assert_array_equal(np.isnan(values), np.isnan(ref))
    finite = ~np.isnan(ref)
    assert values[finite].tobytes() == ref[finite].tobytes()  # bit for bit


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    out = {}
    for k, (name, text) in enumerate(_texts().items()):
        path = tmp_path / f"b{k}_RHand_pose_saved.csv"
        path.write_bytes(text.encode("utf-8"))
        out[name] = path
    return out


def test_polars_rows_equal_numpy_rows(files, monkeypatch) -> None:
    calls: list[bool] = []
    real = motive_csv._polars_rows

    def spy(*args: Any) -> Any:
        result = real(*args)
        calls.append(result is not None)
        return result
    with monkeypatch.context() as m:
        m.setattr(bvh, "POLARS_MIN_BYTES", 2**62)
        expected = {name: _read(path) for name, path in files.items()}
    monkeypatch.setattr(motive_csv, "_polars_rows", spy)
    for name, path in files.items():
        assert_same(_read(path), expected[name])
    assert sum(calls) >= 10  # polars read the ordinary files and those with gaps
    # the reference says what the variants are
    assert not isinstance(expected["empty cells"], InputError)
    assert np.isnan(expected["empty rows"][0][40]).all()
    assert "line 47: expected 7 values, found 6" in expected["short row"].reason
    assert "line 50: z is not a number: 'abc'" in expected["text cell"].reason
    assert "line 51: non-finite y = nan" in expected["written nan"].reason
    assert "no values" in expected["all rows empty"].reason


@pytest.mark.skipif(not KTH.is_dir(), reason=f"Motive CSV sample not found at {KTH}")
def test_polars_reads_the_kth_sample_as_numpy(monkeypatch) -> None:
    bones = motive_csv.RECORDING_BONES
    got = motive_csv.read_motive_bones(KTH / "giver", bones)
    with monkeypatch.context() as m:
        m.setattr(bvh, "POLARS_MIN_BYTES", 2**62)
        expected = motive_csv.read_motive_bones(KTH / "giver", bones)
    assert got.sha256 == expected.sha256 and got.notes == expected.notes
    for bone in bones:
        assert got.positions[bone].tobytes() == expected.positions[bone].tobytes()
        assert got.quaternions_wxyz[bone].tobytes() == expected.quaternions_wxyz[bone].tobytes()
