"""The atomic file writer: permissions from the umask, no partial file, no temp file left.

Expected modes are the documented rule, ``0o666 & ~umask`` (what ``open(path, "w")``
gives): 0644 under umask 022, 0600 under 077, 0640 under 027.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.config import Config, config_to_dict
from pipeline.export import build_model
from pipeline.io.files import write_atomic
from pipeline.model.io import load_model, write_model
from pipeline.synth.dataset import generate_dataset
from pipeline.synth.presets import apply_overrides, preset
from tests.test_export import _analysis_tables

EXPECTED_MODE = {0o022: 0o644, 0o077: 0o600, 0o027: 0o640}
TINY = ["pickup.n_participants=1", "delivery.n_participants=1", "pickup.target_ids=1,20",
        "delivery.start_ids=1", "delivery.target_ids=3"]
TEMP_NAME = re.compile(r"^\.(?P<name>.+)\.[0-9a-f]{12}\.tmp$")


@pytest.fixture(params=sorted(EXPECTED_MODE), ids=lambda mask: f"umask{mask:03o}")
def umask(request: pytest.FixtureRequest) -> Any:
    """The process umask set to the parameter for the test, restored afterwards."""
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _model() -> dict[str, Any]:
    return build_model(_analysis_tables(), config_to_dict(Config()))


def test_model_file_mode_follows_the_umask(tmp_path: Path, umask: int) -> None:
    path = tmp_path / "out" / "model.json"
    write_model(_model(), path)
    assert _mode(path) == EXPECTED_MODE[umask]
    load_model(path)  # and it is a valid model file


def test_generated_bvh_and_manifest_modes_follow_the_umask(tmp_path: Path, umask: int) -> None:
    out = tmp_path / "set"
    generate_dataset(out, apply_overrides(preset("demo"), TINY), seed=2, preset_name="demo",
                     workers=1, heldout=False)
    bvhs = sorted(out.rglob("*.bvh"))
    assert bvhs
    for path in [*bvhs, out / "manifest.csv", out / "ground_truth.json"]:
        assert _mode(path) == EXPECTED_MODE[umask], path


def test_replacing_a_file_takes_the_umask_mode_not_the_old_one(tmp_path: Path) -> None:
    path = tmp_path / "f.txt"
    path.write_text("old")
    path.chmod(0o600)
    old = os.umask(0o022)
    try:
        write_atomic(path, "new")
    finally:
        os.umask(old)
    assert _mode(path) == 0o644 and path.read_text() == "new"


def _fail_at(monkeypatch: pytest.MonkeyPatch, step: str) -> list[Path]:
    """Make ``os.<step>`` raise; return the temp files seen (by their open or rename)."""
    seen: list[Path] = []
    real_open, real_replace = os.open, os.replace

    def spy_open(file: Any, flags: int, mode: int = 0o777, *a: Any, **k: Any) -> int:
        seen.append(Path(file))
        return real_open(file, flags, mode, *a, **k)

    def fail(*a: Any, **k: Any) -> None:
        raise OSError(28, "No space left on device (planted)")

    monkeypatch.setattr(os, "open", spy_open)
    monkeypatch.setattr(os, "replace", fail if step == "replace" else real_replace)
    if step == "fsync":
        monkeypatch.setattr(os, "fsync", fail)
    return seen


@pytest.mark.parametrize("step", ["fsync", "replace"])
def test_a_failed_write_keeps_the_old_file_and_leaves_no_temp(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, step: str) -> None:
    path = tmp_path / "model.json"
    write_model(_model(), path)
    before = path.read_bytes()
    seen = _fail_at(monkeypatch, step)
    model = _model()
    model["provenance"]["n_trials"] += 1  # a different content
    with pytest.raises(OSError, match="planted"):
        write_model(model, path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert len(seen) == 1 and seen[0].parent == tmp_path
    assert TEMP_NAME.match(seen[0].name) and TEMP_NAME.match(seen[0].name)["name"] == path.name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.json"]


def test_a_failed_first_write_leaves_nothing(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    _fail_at(monkeypatch, "replace")
    with pytest.raises(OSError, match="planted"):
        write_atomic(tmp_path / "a.bvh", "HIERARCHY\n")
    assert list(tmp_path.iterdir()) == []


@settings(max_examples=50, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.one_of(st.binary(max_size=2000), st.text(max_size=500)))
def test_written_bytes_are_the_data(tmp_path: Path, data: bytes | str) -> None:
    path = tmp_path / "x.dat"
    write_atomic(path, data)
    expected = data.encode("utf-8") if isinstance(data, str) else data  # "\n" stays one byte
    assert path.read_bytes() == expected
    assert [p.name for p in tmp_path.iterdir()] == ["x.dat"]


def test_the_model_file_is_fsynced_before_the_rename(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(os, "replace",
                        lambda a, b: (events.append("replace"), real_replace(a, b))[1])
    write_model(_model(), tmp_path / "model.json")
    write_atomic(tmp_path / "cheap.bvh", "x", fsync=False)
    assert events == ["fsync", "replace", "replace"]
