"""``write_bvh``: six decimals by default and the ``fsync`` flag it passes to
:func:`pipeline.io.files.write_atomic` (flushed to the disk unless told otherwise)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.io import files
from pipeline.io.bvh import make_skeleton, parse_bvh, write_bvh

SKELETON = make_skeleton([("Hips", -1, (0.0, 0.0, 0.0), ("Xposition", "Yposition", "Zposition")),
                          ("Chest", 0, (0.0, 1.25, 0.0), ("Zrotation",))], {1: (0.0, 2.0, 0.0)})
VALUES = np.array([[0.123456789, -2.5, 1.0, 10.0]])


def test_values_are_written_with_six_decimals_by_default(tmp_path: Path) -> None:
    """0.123456789 rounds to 0.123457 at six decimals (by hand); read back within
    0.5e-6 of the value given."""
    path = write_bvh(tmp_path / "a.bvh", SKELETON, 1 / 120, VALUES)
    motion = path.read_text().splitlines()[-1].split()
    assert motion == ["0.123457", "-2.500000", "1.000000", "10.000000"]
    back = parse_bvh(path, path.read_bytes())
    np.testing.assert_allclose(back.values, VALUES, rtol=0, atol=0.5e-6)


@pytest.mark.parametrize(("kwargs", "calls"), [({}, 1), ({"fsync": True}, 1),
                                               ({"fsync": False}, 0)])
def test_the_file_is_flushed_to_disk_unless_fsync_is_false(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kwargs: dict[str, bool],
        calls: int) -> None:
    seen: list[int] = []
    real_fsync = files.os.fsync

    def counted(fd: int) -> None:
        seen.append(fd)
        real_fsync(fd)

    monkeypatch.setattr(files.os, "fsync", counted)
    path = write_bvh(tmp_path / "b.bvh", SKELETON, 1 / 120, VALUES, **kwargs)
    assert len(seen) == calls
    assert path.read_text().startswith("HIERARCHY\nROOT Hips\n")
