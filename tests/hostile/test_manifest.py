"""Hostile raw folders and manifests: refused per row or as a whole, never guessed at.

The rules are those of the :mod:`pipeline.io.manifest` docstring and ``hamp run --help``:

- a path must resolve inside ``--raw`` (``../x``, an absolute path elsewhere, a link to a
  file elsewhere are skipped trials whose error names the line and the path; the file is
  neither opened nor hashed) unless ``--allow-outside-raw``;
- one file spelled two ways is one trial (both rows refused as duplicates);
- ``target_width_m`` within 1 mm – 1 m, ``repetition`` within 0 – 2³¹ − 1;
- a raw folder that is empty (no manifest and no recordings, or a manifest without rows),
  that cannot be listed, or that would remove more than ``--max-removed-share`` (0.5) of
  the stored trials is refused with exit 2, one line, and nothing changed, unless
  ``--prune``; a model with tasks is not replaced by one without unless ``--force``;
  ``--model`` never overwrites a file that is not a model.

"Nothing changed" is checked on every table, every column (run timestamps included), and
on the model file's bytes. Each case runs on a copy of the session's small analysed set
(``analysed_set``: 82 trials of 4 participants), its recordings hard-linked (not linked
symbolically, which the rules refuse).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import posixpath
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import duckdb
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import store
from pipeline.cli import main
from pipeline.errors import InputError
from pipeline.io.manifest import discover_recordings, normalise_path, read_manifest
from pipeline.stages.ingest import trial_id_of

HEADER = "path,participant,task,start_id,target_id,repetition,target_width_m\n"
ROOT = Path(__file__).resolve().parents[2]


def table_digests(db: Path) -> dict[str, str]:
    """sha256 of every table's rows (all columns, sorted), by table name."""
    with duckdb.connect(str(db), read_only=True) as con:
        names = [n for (n,) in con.execute(
            "SELECT table_name FROM information_schema.tables ORDER BY table_name").fetchall()]
        out = {}
        for name in names:
            rows = sorted(repr(r) for r in con.execute(f'SELECT * FROM "{name}"').fetchall())
            out[name] = hashlib.sha256("\n".join(rows).encode()).hexdigest()
    return out


def sha256_of(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def copy_set(analysed_set: dict[str, Path], tmp_path: Path) -> dict[str, Any]:
    """A private copy of the analysed set: raw (hard links), database, model, digests."""
    raw = tmp_path / "raw"
    shutil.copytree(analysed_set["raw"], raw, copy_function=os.link)
    (raw / "manifest.csv").unlink()  # its own file, so that a test can rewrite it
    shutil.copyfile(analysed_set["raw"] / "manifest.csv", raw / "manifest.csv")
    db, model = tmp_path / "hamp.duckdb", tmp_path / "model.json"
    store.copy_database(analysed_set["db"], db)
    shutil.copyfile(analysed_set["model"], model)
    rows = (raw / "manifest.csv").read_text(encoding="utf-8").splitlines()[1:]
    return {"raw": raw, "db": db, "model": model, "rows": rows, "tmp": tmp_path,
            "tables": table_digests(db), "model_sha": sha256_of(model)}


@pytest.fixture
def work(analysed_set, tmp_path) -> dict[str, Any]:
    """:func:`copy_set` in the test's own folder."""
    return copy_set(analysed_set, tmp_path)


def hamp_run(work: dict[str, Any], *extra: str, raw: Path | None = None) -> int:
    return main(["run", "--raw", str(raw or work["raw"]), "--db", str(work["db"]),
                 "--model", str(work["model"]), "--workers", "1", "--no-progress", *extra])


def write_manifest(raw: Path, rows: list[str]) -> None:
    (raw / "manifest.csv").write_text(HEADER + "".join(r + "\n" for r in rows),
                                      encoding="utf-8")


def assert_unchanged(work: dict[str, Any]) -> None:
    assert table_digests(work["db"]) == work["tables"]
    assert sha256_of(work["model"]) == work["model_sha"]


def one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def trial_row(db: Path, path: str) -> dict[str, Any]:
    with duckdb.connect(str(db), read_only=True) as con:
        rows = con.execute("SELECT * FROM trials WHERE trial_id = ?", [trial_id_of(path)]).df()
    assert len(rows) == 1, path
    return {str(k): v for k, v in rows.iloc[0].to_dict().items()}


def model_tasks(path: Path) -> dict[str, Any]:
    return dict(json.loads(path.read_text(encoding="utf-8"))["tasks"])


# ------------------------------------------- one run, one hostile row per per-row case

OUTSIDE = ("dotdot", "absolute", "link", "link_dir", "passwd")
SPELLINGS = {
    "dot": lambda p: f"./{p}", "dotdot": lambda p: f"P01/../{p}",
    "double-dot-slash": lambda p: f".//{p}", "backslashes": lambda p: p.replace("/", "\\"),
    "double-slashes": lambda p: p.replace("/", "//")}
NUMBERS = [  # (column, value, what the error says)
    ("target_width_m", "1e-300", "target_width_m must be between 0.001 and 1 m (1 mm to 1 m), "
                                 "got '1e-300'"),
    ("target_width_m", "0.0009", "target_width_m must be between 0.001 and 1 m (1 mm to 1 m), "
                                 "got '0.0009'"),
    ("target_width_m", "1.5", "target_width_m must be between 0.001 and 1 m (1 mm to 1 m), "
                              "got '1.5'"),
    ("target_width_m", "nan", "target_width_m must be > 0, got 'nan'"),
    ("repetition", "99999999999999", "repetition must be between 0 and 2147483647, got "
                                     "'99999999999999'"),
    ("repetition", "2147483648", "repetition must be between 0 and 2147483647, got "
                                 "'2147483648'"),
    ("repetition", "-1", "repetition must be between 0 and 2147483647, got '-1'"),
]
HOSTILE_NAMES = ["P01/evil\x1b[2J\nname.bvh", "P01/" + "n" * 300 + ".bvh",
                 "P01/\u202egnp.bvh"]


def _outside_bvh(work: dict[str, Any], name: str) -> tuple[Path, str]:
    """A valid recording outside the raw folder and its sha256 (not one of the set's)."""
    first = work["raw"] / work["rows"][0].split(",")[0]
    outside = work["tmp"] / "elsewhere" / name / "x.bvh"
    outside.parent.mkdir(parents=True)
    outside.write_bytes(first.read_bytes() + b"\n" * len(name))  # same motion, other bytes
    return outside, sha256_of(outside)


def _outside_path(work: dict[str, Any], spelling: str) -> tuple[str, str]:
    """(manifest path, sha256 of the file it reaches) of one way to point outside --raw."""
    outside, sha = _outside_bvh(work, spelling)
    raw = work["raw"]
    if spelling == "dotdot":
        return f"../elsewhere/{spelling}/x.bvh", sha
    if spelling == "absolute":
        return str(outside), sha
    if spelling == "link":
        (raw / "x.bvh").symlink_to(outside)
        return "x.bvh", sha
    if spelling == "link_dir":
        (raw / "linked").symlink_to(outside.parent)
        return "linked/x.bvh", sha
    return "/etc/passwd", sha256_of(Path("/etc/passwd"))


@pytest.fixture(scope="module")
def hostile(analysed_set, tmp_path_factory) -> dict[str, Any]:
    """``hamp run`` once on the set plus a manifest holding every per-row case.

    Rows 1-7 get one bad number each (:data:`NUMBERS`), rows 8-12 a second spelling each
    (:data:`SPELLINGS`) appended; then one row per way outside --raw (:data:`OUTSIDE`) and
    one per hostile name (:data:`HOSTILE_NAMES`, no such files).
    """
    work = copy_set(analysed_set, tmp_path_factory.mktemp("hostile"))
    rows = list(work["rows"])
    numbers = {}
    for i, (column, value, message) in enumerate(NUMBERS):
        cells = rows[i].split(",")
        cells[{"repetition": 5, "target_width_m": 6}[column]] = value
        rows[i] = ",".join(cells)
        numbers[(column, value)] = (cells[0], i + 2, message)
    spellings = {}
    for i, (name, spell) in enumerate(SPELLINGS.items(), start=len(NUMBERS)):
        path = rows[i].split(",")[0]
        rows.append(spell(path) + rows[i][len(path):])
        spellings[name] = (path, i + 2, len(rows) + 1)
    outside = {}
    for spelling in OUTSIDE:
        path, sha = _outside_path(work, spelling)
        rows.append(f"{path},P09,pickup,0,1,1,0.02")
        outside[spelling] = (path, sha, len(rows) + 1)
    rows += [f'"{n}",P09,pickup,0,1,1,0.02' for n in HOSTILE_NAMES]
    write_manifest(work["raw"], rows)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = hamp_run(work)
    with duckdb.connect(str(work["db"]), read_only=True) as con:
        trials = con.execute("SELECT * FROM trials").df().set_index("path")
    return dict(work, code=code, out=out.getvalue(), trials=trials, numbers=numbers,
                spellings=spellings, outside=outside)


def test_the_hostile_rows_are_skipped_and_the_others_go_through(hostile, analysed_set) -> None:
    assert hostile["code"] == 0
    with duckdb.connect(str(analysed_set["db"]), read_only=True) as con:
        before = set(con.execute("SELECT path FROM trials WHERE status = 'ok'").df()["path"])
    refused = {p for p, _, _ in hostile["numbers"].values()} | {
        p for p, _, _ in hostile["spellings"].values()}
    ok = set(hostile["trials"].index[hostile["trials"]["status"].eq("ok")])
    assert ok == before - refused  # exactly the good rows, nothing from outside
    assert len(hostile["trials"]) == len(hostile["rows"]) + len(OUTSIDE) + len(HOSTILE_NAMES)
    with duckdb.connect(str(hostile["db"]), read_only=True) as con:
        assert all(b > 0 for (b,) in con.execute("SELECT b FROM fitts").fetchall())


@pytest.mark.parametrize("spelling", OUTSIDE)
def test_a_path_outside_raw_is_a_skipped_trial_never_hashed(hostile, spelling) -> None:
    path, outside_sha, line = hostile["outside"][spelling]
    row = hostile["trials"].loc[path]
    assert row["status"] == "skipped" and row["sha256"] == ""  # not hashed
    assert row["error"].startswith(f"manifest.csv line {line}: {path} ")
    assert "outside the raw folder" in row["error"] and "--allow-outside-raw" in row["error"]
    assert f"skipped {path}: manifest.csv line {line}: {path} " in hostile["out"]
    assert outside_sha not in set(hostile["trials"]["sha256"])


def test_allow_outside_raw_reads_such_a_path(work) -> None:
    _, outside_sha = _outside_bvh(work, "allowed")
    write_manifest(work["raw"], [*work["rows"], "../elsewhere/allowed/x.bvh,P09,pickup,0,1,1,"])
    assert hamp_run(work, "--allow-outside-raw") == 0
    row = trial_row(work["db"], "../elsewhere/allowed/x.bvh")
    assert row["status"] == "ok" and row["sha256"] == outside_sha


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_an_outside_path_is_never_opened(work) -> None:
    """A named pipe outside --raw: opening it for reading would block the run for ever."""
    fifo = work["tmp"] / "pipe.bvh"
    os.mkfifo(fifo)
    write_manifest(work["raw"], [*work["rows"], f"{fifo},P09,pickup,0,1,1,0.02"])
    done = subprocess.run(
        [sys.executable, "-m", "pipeline", "ingest", "--raw", str(work["raw"]), "--db",
         str(work["db"]), "--workers", "1", "--no-progress"],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert "outside the raw folder" in done.stdout


def test_discovered_link_to_an_outside_file_is_skipped(tmp_path) -> None:
    """Without a manifest, a ``*.bvh`` link to a file elsewhere is an entry with an error."""
    raw = tmp_path / "raw"
    raw.mkdir()
    (tmp_path / "secret.bvh").write_text("HIERARCHY\n", encoding="utf-8")
    (raw / "a.bvh").symlink_to(tmp_path / "secret.bvh")
    entries, has_manifest = discover_recordings(raw)
    assert not has_manifest and [e.path for e in entries] == ["a.bvh"]
    assert entries[0].error is not None and "outside the raw folder" in entries[0].error
    entries, _ = discover_recordings(raw, allow_outside=True)
    assert entries[0].error is None


# ---------------------------------------------------------------- one file, one trial


@pytest.mark.parametrize("spelling", SPELLINGS)
def test_one_file_spelled_two_ways_is_one_refused_trial(hostile, spelling) -> None:
    path, first, second = hostile["spellings"][spelling]
    assert SPELLINGS[spelling](path) not in hostile["trials"].index or \
        SPELLINGS[spelling](path) == path  # no second trial for the second spelling
    row = hostile["trials"].loc[path]
    expected = f"manifest.csv: duplicate path '{path}' on lines {first}, {second}"
    assert row["status"] == "skipped" and row["error"] == expected
    assert f"skipped {path}: {expected}" in hostile["out"]


def test_an_absolute_path_inside_raw_is_the_relative_one(work) -> None:
    path = work["rows"][0].split(",")[0]
    rows = [str(work["raw"] / path) + work["rows"][0][len(path):], *work["rows"][1:]]
    write_manifest(work["raw"], rows)
    assert hamp_run(work) == 0
    assert trial_row(work["db"], path)["status"] == "ok"
    assert table_digests(work["db"])["trials"] == work["tables"]["trials"]


_SEGMENT = st.text(alphabet="abcXYZ019_-", min_size=1, max_size=6)


@settings(max_examples=200, deadline=None)
@given(parts=st.lists(_SEGMENT, min_size=1, max_size=4), data=st.data())
def test_normalising_a_spelling_gives_the_canonical_path(parts, data) -> None:
    """Any spelling made of ``./``, ``x/..``, doubled or back-slashes normalises to the path."""
    canonical = "/".join(parts)
    spelled: list[str] = []
    for i, part in enumerate(parts):
        noise = [[], ["."], ["zz", ".."]] + ([[""]] if i else [])  # "" doubles a separator
        spelled += data.draw(st.sampled_from(noise))
        spelled.append(part)
    separator = data.draw(st.sampled_from(["/", "\\"]))
    text = separator.join(spelled)
    root = Path(tempfile.gettempdir()) / "hamp-root"
    assert normalise_path(root, text) == (canonical, True)
    assert normalise_path(root, f" {root}/{text} ") == (canonical, True)
    assert posixpath.normpath(canonical) == canonical


# ---------------------------------------------------------------- manifest numbers


@pytest.mark.parametrize(("column", "value"), [(c, v) for c, v, _ in NUMBERS])
def test_a_number_out_of_range_skips_that_row(hostile, column, value) -> None:
    path, line, message = hostile["numbers"][(column, value)]
    row = hostile["trials"].loc[path]
    assert row["status"] == "skipped"
    assert row["error"] == f"manifest.csv line {line}: {message}"
    assert pd.isna(row[column])  # the bad value is not stored


def test_numbers_at_the_documented_bounds_are_accepted(tmp_path) -> None:
    (tmp_path / "a.bvh").write_text("x", encoding="utf-8")
    (tmp_path / "b.bvh").write_text("x", encoding="utf-8")
    write_manifest(tmp_path, ["a.bvh,P,pickup,0,1,0,0.001", "b.bvh,P,pickup,0,1,2147483647,1"])
    entries = read_manifest(tmp_path / "manifest.csv")
    assert [(e.repetition, e.target_width_m, e.error) for e in entries] == [
        (0, 0.001, None), (2147483647, 1.0, None)]


@settings(max_examples=200, deadline=None)
@given(width=st.floats(allow_nan=True, allow_infinity=True),
       repetition=st.integers(min_value=-2**40, max_value=2**40))
def test_a_row_is_accepted_exactly_inside_the_documented_ranges(width, repetition) -> None:
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "a.bvh").write_text("x", encoding="utf-8")
        write_manifest(root, [f"a.bvh,P,pickup,0,1,{repetition},{width!r}"])
        (entry,) = read_manifest(root / "manifest.csv")
    inside = 0.001 <= width <= 1.0 and 0 <= repetition <= 2**31 - 1
    assert (entry.error is None) == inside, entry.error
    if inside:
        assert (entry.target_width_m, entry.repetition) == (width, repetition)


# ---------------------------------------------------------------- never wipe


def _empty_raw(work: dict[str, Any], kind: str) -> Path:
    raw = work["tmp"] / f"raw-{kind}"
    if kind == "missing":
        return raw
    raw.mkdir()
    if kind == "header_only":
        write_manifest(raw, [])
    if kind == "unrelated_files":
        (raw / "notes.txt").write_text("no recordings here", encoding="utf-8")
    return raw


_NO_RECORDINGS = ("no manifest.csv and no *.bvh or *_RHand_pose_saved.csv files below it; "
                  "nothing was changed; rerun with --prune to remove the 82 stored trials")


@pytest.mark.parametrize(("kind", "message"), [
    ("no_manifest", _NO_RECORDINGS), ("unrelated_files", _NO_RECORDINGS),
    ("header_only", "manifest.csv names no recordings; nothing was changed; rerun with "
                    "--prune to remove the 82 stored trials"),
    ("missing", "dataset root is not a folder"),
])
def test_an_empty_or_missing_raw_folder_changes_nothing(work, capsys, kind, message) -> None:
    raw = _empty_raw(work, kind)
    assert hamp_run(work, raw=raw) == 2
    assert one_error_line(capsys.readouterr().err) == f"hamp run: error: {raw}: {message}"
    assert_unchanged(work)


def test_an_unlistable_subfolder_stops_the_run_and_changes_nothing(work, capsys,
                                                                   monkeypatch) -> None:
    """Without a manifest, a folder that cannot be listed (EACCES) is not "no recordings"."""
    (work["raw"] / "manifest.csv").unlink()
    blocked = work["raw"] / "P01"
    real_scandir = os.scandir

    def scandir(path: Any = ".") -> Any:
        if Path(path) == blocked:
            raise PermissionError(13, "Permission denied", str(path))
        return real_scandir(path)

    monkeypatch.setattr(os, "scandir", scandir)
    assert hamp_run(work) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == (f"hamp run: error: {blocked}: cannot read folder: Permission denied: the "
                    "raw folder must be readable throughout")
    assert_unchanged(work)


def test_removing_more_than_the_share_is_refused_unless_allowed(work, capsys) -> None:
    keep = work["rows"][:40]  # 42 of the 82 stored trials would go: 51 %
    write_manifest(work["raw"], keep)
    assert hamp_run(work) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == (f"hamp run: error: {work['raw']}: this run would remove 42 of the 82 "
                    "stored trials (42 no longer named; 51 % > --max-removed-share 50 %); "
                    "nothing was changed; rerun with --prune to remove them")
    assert_unchanged(work)
    assert hamp_run(work, "--max-removed-share", "0.6") == 0
    with duckdb.connect(str(work["db"]), read_only=True) as con:
        assert con.execute("SELECT count(*) FROM trials").fetchone() == (40,)


def test_rows_turned_into_refusals_count_as_removed(work, capsys) -> None:
    """Stored trials whose files went missing (same rows) would become skipped trials."""
    for row in work["rows"][:50]:
        (work["raw"] / row.split(",")[0]).unlink()
    assert hamp_run(work) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.endswith("this run would remove 50 of the 82 stored trials (50 now refused by "
                         "the manifest; 61 % > --max-removed-share 50 %); nothing was "
                         "changed; rerun with --prune to remove them")
    assert_unchanged(work)


def test_prune_empties_the_database_but_keeps_a_model_with_tasks(work, capsys) -> None:
    raw = _empty_raw(work, "header_only")
    assert hamp_run(work, "--prune", raw=raw) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == (f"hamp run: error: {work['model']}: not replaced: it has the tasks "
                    "delivery, pickup and the new model has none (rerun with --force to "
                    "replace it anyway)")
    assert sha256_of(work["model"]) == work["model_sha"]
    with duckdb.connect(str(work["db"]), read_only=True) as con:
        assert con.execute("SELECT count(*) FROM trials").fetchone() == (0,)
    assert hamp_run(work, "--prune", "--force", raw=raw) == 0
    assert model_tasks(work["model"]) == {}


@pytest.mark.parametrize("content", [b"path,x\n1,2\n", b"", b'{"tasks": {}}', b"\xff\xfe",
                                     b"[1, 2]"])
def test_model_refuses_to_overwrite_a_file_that_is_not_a_model(work, capsys, content) -> None:
    other = work["tmp"] / "notes.csv"
    other.write_bytes(content)
    code = main(["run", "--raw", str(work["raw"]), "--db", str(work["db"]), "--model",
                 str(other), "--workers", "1", "--no-progress", "--force"])
    assert code == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == (f"hamp run: error: {other}: exists and is not a model file (no JSON "
                    "object with schema_version); not overwritten (give another --model or "
                    "move the file away)")
    assert other.read_bytes() == content
    assert_unchanged(work)


def test_model_refuses_a_folder(work, capsys) -> None:
    folder = work["tmp"] / "out"
    folder.mkdir()
    assert main(["export", "--db", str(work["db"]), "--model", str(folder)]) == 2
    assert "exists and is not a model file (a folder)" in capsys.readouterr().err


# ---------------------------------------------------------------- names in messages


def test_hostile_file_names_are_escaped_and_cut_in_messages(hostile) -> None:
    out = hostile["out"]
    assert "\x1b" not in out and "\u202e" not in out
    evil = "P01/evil\\x1b[2J\\nname.bvh"
    assert f"skipped {evil}: manifest.csv line " in out and f"file not found: {evil}" in out
    long_line = next(line for line in out.splitlines() if "nnnn" in line)
    assert f"P01/{'n' * 196}…(308 chars)" in long_line and "n" * 197 not in long_line
    assert "P01/\\u202egnp.bvh" in out


def test_input_error_messages_are_one_line() -> None:
    error = InputError("dir/a\nb\x07.bvh", "line 3:\tbad\rvalue")
    assert str(error) == "dir/a\\nb\\x07.bvh: line 3:\\tbad\\rvalue"
    assert error.path == "dir/a\nb\x07.bvh" and error.reason == "line 3:\tbad\rvalue"
    cut = str(InputError("x" * 250, "r"))
    assert cut == "x" * 200 + "…(250 chars): r"


# ---------------------------------------------------------------- optional columns

OPTIONAL_HEADER = HEADER.rstrip("\n") + ",t_start_s,t_end_s,object_path,arm,up_axis\n"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_an_object_path_outside_raw_is_never_opened(work) -> None:
    """A named pipe outside --raw as a row's object: opening it would block the run."""
    fifo = work["tmp"] / "object_pose_saved.csv"
    os.mkfifo(fifo)
    rows = [r + ",,,,," for r in work["rows"]]
    rows[0] = work["rows"][0] + f",,,{fifo},,"
    (work["raw"] / "manifest.csv").write_text(OPTIONAL_HEADER + "".join(r + "\n" for r in rows),
                                              encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "pipeline", "ingest", "--raw", str(work["raw"]), "--db",
         str(work["db"]), "--workers", "1", "--no-progress"],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    path = work["rows"][0].split(",")[0]
    assert (f"skipped {path}: manifest.csv line 2: object_path {fifo} is outside the raw "
            "folder") in done.stdout


@settings(max_examples=200, deadline=None)
@given(start=st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True)),
       end=st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True)))
def test_a_window_is_accepted_exactly_as_documented(start, end) -> None:
    """Each bound empty or finite >= 0; with both, t_end_s > t_start_s."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "a.bvh").write_text("x", encoding="utf-8")
        cells = ["" if v is None else repr(v) for v in (start, end)]
        (root / "manifest.csv").write_text(
            OPTIONAL_HEADER + f"a.bvh,P,pickup,0,1,1,0.02,{cells[0]},{cells[1]},,,\n",
            encoding="utf-8")
        (entry,) = read_manifest(root / "manifest.csv")

    def bound_ok(v: float | None) -> bool:
        return v is None or (v == v and abs(v) != float("inf") and v >= 0)

    ok = bound_ok(start) and bound_ok(end) and (start is None or end is None or end > start)
    assert (entry.error is None) == ok, entry.error
    if ok:
        assert (entry.t_start_s, entry.t_end_s) == (start, end)
