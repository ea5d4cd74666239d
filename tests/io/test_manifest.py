"""Manifest optional columns: t_start_s, t_end_s, object_path, arm, up_axis."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from pipeline.errors import InputError
from pipeline.io.manifest import (
    OPTIONAL_COLUMNS,
    RecordingEntry,
    confine,
    discover_recordings,
    read_manifest,
)

REQUIRED = "path,participant,task,start_id,target_id,repetition,target_width_m"


def dataset(root: Path, header: str, rows: list[str]) -> Path:
    """A root with a.bvh, b.bvh, baton_pose_saved.csv, cup.csv, mug.bvh and a manifest."""
    root.mkdir(parents=True, exist_ok=True)
    for name in ("a.bvh", "b.bvh", "obj/baton_pose_saved.csv", "obj/cup.csv", "obj/mug.bvh"):
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text("x", encoding="utf-8")
    (root / "manifest.csv").write_text(header + "\n" + "\n".join(rows) + "\n",
                                       encoding="utf-8")
    return root / "manifest.csv"


def test_the_optional_columns_are_read_in_any_order(tmp_path) -> None:
    header = f"up_axis,{REQUIRED},object_path,arm,t_end_s,t_start_s"
    manifest = dataset(tmp_path, header, [
        "+z,a.bvh,P1,pickup,s,t,1,,obj/baton,left,2.5,0.5",
        "-y,b.bvh,P1,delivery,s,t,2,,./obj//cup.csv,right,,0",
    ])
    a, b = read_manifest(manifest)
    assert (a.error, b.error) == (None, None)
    assert (a.up_axis, a.object_path, a.arm, a.t_start_s, a.t_end_s) == \
        ("+z", "obj/baton_pose_saved.csv", "left", 0.5, 2.5)
    assert (b.up_axis, b.object_path, b.arm, b.t_start_s, b.t_end_s) == \
        ("-y", "obj/cup.csv", "right", 0.0, None)


def test_without_optional_columns_the_defaults_hold(tmp_path) -> None:
    (entry,) = read_manifest(dataset(tmp_path, REQUIRED, ["a.bvh,P1,pickup,s,t,1,"]))
    assert (entry.arm, entry.up_axis, entry.object_path, entry.t_start_s, entry.t_end_s) == \
        ("right", None, None, None, None)
    (empty,) = read_manifest(dataset(tmp_path, REQUIRED + "," + ",".join(OPTIONAL_COLUMNS),
                                     ["a.bvh,P1,pickup,s,t,1,,,,,,"]))
    assert empty == entry


@pytest.mark.parametrize(("column", "value", "message"), [
    ("t_start_s", "-1", "t_start_s must be a finite number of seconds >= 0, got '-1'"),
    ("t_start_s", "nan", "t_start_s must be a finite number of seconds >= 0, got 'nan'"),
    ("t_end_s", "inf", "t_end_s must be a finite number of seconds >= 0, got 'inf'"),
    ("t_end_s", "2s", "t_end_s must be a number of seconds, got '2s'"),
    ("t_end_s", "0.5", "t_end_s must be greater than t_start_s (1), got '0.5'"),
    ("t_end_s", "1", "t_end_s must be greater than t_start_s (1), got '1'"),
    ("arm", "Left", "arm must be one of right, left, got 'Left'"),
    ("arm", "both", "arm must be one of right, left, got 'both'"),
    ("up_axis", "y", "up_axis must be one of +x, +y, +z, -x, -y, -z, got 'y'"),
    ("up_axis", "+w", "up_axis must be one of +x, +y, +z, -x, -y, -z, got '+w'"),
    ("object_path", "obj/none", "object_path: file not found: obj/none_pose_saved.csv"),
    ("object_path", "obj", "object_path: file not found: obj_pose_saved.csv"),
    ("object_path", "obj/sub.csv/x.bvh", "object_path: file not found: obj/sub.csv/x.bvh"),
])
def test_a_bad_optional_value_skips_that_row_naming_line_column_value(tmp_path, column, value,
                                                                       message) -> None:
    header = f"{REQUIRED},t_start_s,t_end_s,arm,up_axis,object_path"
    good = "1,2,left,+y,obj/mug.bvh"
    cells = dict(zip(("t_start_s", "t_end_s", "arm", "up_axis", "object_path"),
                     good.split(","), strict=True))
    cells[column] = value
    manifest = dataset(tmp_path, header, ["a.bvh,P1,pickup,s,t,1,," + good,
                                          "b.bvh,P1,pickup,s,t,1,," + ",".join(cells.values())])
    a, b = read_manifest(manifest)
    assert a.error is None and a.object_path == "obj/mug.bvh"
    assert b.error == f"manifest.csv line 3: {message}"


def test_several_problems_of_a_row_are_all_named(tmp_path) -> None:
    header = f"{REQUIRED},t_start_s,arm"
    (entry,) = read_manifest(dataset(tmp_path, header, ["a.bvh,P1,fly,s,t,1,,-3,up"]))
    assert entry.error == ("manifest.csv line 2: task must be one of pickup, delivery, got "
                           "'fly'; t_start_s must be a finite number of seconds >= 0, got "
                           "'-3'; arm must be one of right, left, got 'up'")


@pytest.mark.parametrize(("header", "message"), [
    (f"{REQUIRED},arms", "line 1: bad header: unknown columns ['arms']"),
    (f"{REQUIRED},arm,arm", "line 1: bad header: repeated columns ['arm']"),
    ("path,participant,arm", "line 1: bad header: missing columns ['task', 'start_id', "
                             "'target_id', 'repetition', 'target_width_m']"),
])
def test_an_unknown_or_repeated_column_refuses_the_manifest(tmp_path, header, message) -> None:
    manifest = dataset(tmp_path, header, [])
    with pytest.raises(InputError, match="^" + str(manifest).replace(".", r"\.")
                       + ": " + message.replace("[", r"\[").replace("]", r"\]")):
        read_manifest(manifest)
    with pytest.raises(InputError, match=r"then optionally any of t_start_s,t_end_s,"
                                         r"object_path,arm,up_axis\)$"):
        read_manifest(manifest)


def test_a_row_with_a_missing_field_counts_the_header(tmp_path) -> None:
    (entry,) = read_manifest(dataset(tmp_path, f"{REQUIRED},arm", ["a.bvh,P1,pickup,s,t,1,"]))
    assert entry.error == "manifest.csv line 2: expected 8 fields"


def test_object_path_outside_the_root_is_refused(tmp_path) -> None:
    root = tmp_path / "raw"
    root.mkdir()
    outside = tmp_path / "secret_pose_saved.csv"
    outside.write_text("x,y,z\n1,2,3\n")
    (root / "link.csv").symlink_to(outside)
    (root / "c.bvh").write_text("x")
    manifest = dataset(root, f"{REQUIRED},object_path", [
        "a.bvh,P,pickup,s,t,1,,../secret", f"b.bvh,P,pickup,s,t,1,,{outside}",
        "c.bvh,P,pickup,s,t,1,,link.csv"])
    a, b, c = read_manifest(manifest)
    hint = "not read (--allow-outside-raw reads it)"
    assert a.error == (f"manifest.csv line 2: object_path ../secret is outside the raw "
                       f"folder {root}; {hint}")
    assert b.error == (f"manifest.csv line 3: object_path {outside} is outside the raw "
                       f"folder {root}; {hint}")
    assert c.error == (f"manifest.csv line 4: object_path link.csv resolves to {outside}, "
                       f"outside the raw folder {root}; {hint}")
    allowed = read_manifest(manifest, allow_outside=True)
    assert [e.error for e in allowed] == [None, None, None]
    assert [e.object_path for e in allowed] == ["../secret_pose_saved.csv", str(outside),
                                                "link.csv"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_an_object_path_outside_is_not_stat_ed_nor_opened(tmp_path, monkeypatch) -> None:
    root = tmp_path / "raw"
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    manifest = dataset(root, f"{REQUIRED},object_path", [f"a.bvh,P,pickup,s,t,1,,{fifo}"])
    seen: list[str] = []
    real_stat = os.stat

    def stat(path: Any, *args: Any, **kwargs: Any) -> os.stat_result:
        seen.append(str(path))
        return real_stat(path, *args, **kwargs)

    monkeypatch.setattr(os, "stat", stat)
    (entry,) = read_manifest(manifest)
    assert entry.error is not None and "outside the raw folder" in entry.error
    assert str(fifo) not in seen


def test_confine_checks_a_given_entrys_object_path(tmp_path) -> None:
    root = tmp_path / "raw"
    dataset(root, REQUIRED, [])
    inside = confine(root, RecordingEntry("a.bvh", "bvh", object_path="obj/./baton"))
    assert (inside.error, inside.object_path) == (None, "obj/baton_pose_saved.csv")
    outside = confine(root, RecordingEntry("a.bvh", "bvh", object_path="../x.csv"))
    assert outside.error is not None and "object_path ../x.csv is outside" in outside.error


def test_discovered_recordings_have_the_defaults(tmp_path) -> None:
    (tmp_path / "a.bvh").write_text("x")
    (entry,), named = discover_recordings(tmp_path)
    assert not named and (entry.arm, entry.up_axis, entry.object_path) == ("right", None, None)
