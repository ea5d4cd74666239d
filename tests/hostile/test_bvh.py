"""Hostile BVH files: every bound of the reader ends in one InputError naming the problem.

The bounds are the reader's documented ones (module constants of ``pipeline.io.bvh``):
nesting ≤ 256 joints, ≤ 1,000 joints, names ≤ 256 characters, Frame Time in 1e-4 s .. 1 s,
≤ 1,000,000 frames, ≤ 64 characters per value on a frame line, file ≤ MAX_FILE_BYTES.
The expected numbers below are those limits and the sizes the tests build, not output of
the reader. Ingest records an InputError as the trial's reason, so the end-to-end test
checks that a hostile file among good ones is skipped with that reason.
"""

import re
import subprocess
import sys
import tempfile
import tracemalloc
from pathlib import Path

import duckdb
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.config import Config
from pipeline.errors import InputError
from pipeline.io import bvh
from pipeline.io.bvh import parse_bvh, read_bvh, sanitise
from pipeline.io.recording import read_recording
from pipeline.tables import TRIALS
from tests.io.test_bvh_errors import motive_text

ROT = "CHANNELS 3 Zrotation Xrotation Yrotation"


def chain(depth: int, names: list[str] | None = None) -> str:
    """A BVH of ``depth`` joints each the child of the one before, 3 channels, one frame."""
    names = names or [f"J{i}" for i in range(depth)]
    lines = ["HIERARCHY", f"ROOT {names[0]}", "{", "OFFSET 0 0 0", ROT]
    for name in names[1:]:
        lines += [f"JOINT {name}", "{", "OFFSET 0 1 0", ROT]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * depth
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.01", " ".join(["0"] * (3 * depth))]
    return "\n".join(lines) + "\n"


def star(n_joints: int) -> str:
    """A BVH of a root and ``n_joints - 1`` children of it, 3 channels each, one frame."""
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0", ROT]
    for i in range(1, n_joints):
        lines += [f"JOINT J{i}", "{", "OFFSET 0 1 0", ROT, "}"]
    lines += ["}", "MOTION", "Frames: 1", "Frame Time: 0.01", " ".join(["0"] * (3 * n_joints))]
    return "\n".join(lines) + "\n"


def _write(tmp_path: Path, content: str | bytes, name: str = "hostile.bvh") -> Path:
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def _reason(path: Path) -> str:
    """The reason of the InputError that reading ``path`` as a BVH recording gives."""
    with pytest.raises(InputError) as info:
        read_recording(path, "bvh", Config())
    assert info.value.path == str(path)
    return info.value.reason


# --- hierarchy: depth, joint count, names -------------------------------------------------

@pytest.mark.parametrize("depth", [257, 990, 3000])
def test_deep_nesting_is_refused_not_a_recursion_error(tmp_path, depth) -> None:
    reason = _reason(_write(tmp_path, chain(depth)))
    # chain(): lines 1-5 hold the root, joint i >= 1 opens on line 5 + 4 (i - 1) + 1
    assert reason == f"line {5 + 4 * 255 + 1}: hierarchy nested deeper than 256 joints"


def test_nesting_at_the_bound_reads(tmp_path) -> None:
    rec = read_bvh(_write(tmp_path, chain(256)))
    np.testing.assert_array_equal(rec.skeleton.parents, np.arange(-1, 255))
    assert list(rec.skeleton.end_sites) == [255]


@settings(max_examples=15, deadline=None)
@given(st.integers(1, 400))
def test_a_chain_reads_exactly_when_it_is_at_most_256_deep(depth) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = _write(Path(d), chain(depth))
        if depth <= 256:
            assert len(read_bvh(path).skeleton.names) == depth
        else:
            with pytest.raises(InputError, match="nested deeper than 256 joints"):
                read_bvh(path)


def test_joint_count_is_bounded(tmp_path) -> None:
    assert len(read_bvh(_write(tmp_path, star(1000), "ok.bvh")).skeleton.names) == 1000
    # star(): lines 1-5 hold the root, joint i >= 1 opens on line 5 + 5 (i - 1) + 1
    assert _reason(_write(tmp_path, star(1001))) == f"line {5 + 5 * 999 + 1}: more than " \
        "1000 joints"


@pytest.mark.parametrize("length", [257, 4000, 10 * 2**20])
def test_a_long_joint_name_is_refused_with_its_length_and_cut(tmp_path, length) -> None:
    names = ["Hips", "A" * length, "Hand"]
    reason = _reason(_write(tmp_path, chain(3, names)))
    assert reason.startswith(f"line 6: joint name of {length} characters (at most 256): ")
    assert reason.endswith("'" + "A" * 80 + "'…")  # the name, cut to 80 characters
    assert len(reason) < 200


def test_a_name_of_256_characters_reads(tmp_path) -> None:
    assert read_bvh(_write(tmp_path, chain(2, ["R", "B" * 256]))).skeleton.names[1] == "B" * 256


def test_a_joint_name_of_several_words_is_refused(tmp_path) -> None:
    reason = _reason(_write(tmp_path, chain(2, ["Hips", "Left Arm"])))
    assert reason == "line 6: JOINT with a name of several words: 'Left Arm'"


ANSI_RED = "\x1b[31m"


def test_control_characters_in_names_are_escaped_in_messages(tmp_path) -> None:
    """Names with ANSI codes and a bidirectional override: no right arm, names escaped."""
    names = [f"{ANSI_RED}Hips", "Spine\u202e", "Hand\x07"]
    reason = _reason(_write(tmp_path, chain(3, names)))
    assert reason.startswith("no right arm")
    assert r"'\x1b[31mHips'" in reason and r"'Spine\u202e'" in reason and r"'Hand\x07'" in reason
    assert reason.isprintable()


def test_a_duplicate_name_with_control_characters_is_escaped(tmp_path) -> None:
    name = f"{ANSI_RED}X\x1b[0m"
    reason = _reason(_write(tmp_path, chain(3, ["R", name, name])))
    assert reason == r"line 10: duplicate joint name '\x1b[31mX\x1b[0m'"


def test_an_unknown_channel_with_control_characters_is_escaped(tmp_path) -> None:
    text = chain(2).replace(ROT, f"CHANNELS 3 Zrotation Xrotation {ANSI_RED}Y", 1)
    reason = _reason(_write(tmp_path, text))
    assert r"unknown channel name(s) ['\x1b[31mY']" in reason and reason.isprintable()


@settings(max_examples=200, deadline=None)
@given(st.text(), st.integers(1, 100))
def test_sanitise_gives_printable_bounded_text(text, limit) -> None:
    out = sanitise(text, limit)
    assert out.isprintable()
    # repr escapes one character into at most 10 (\U0010ffff), plus quotes and "…"
    assert len(out) <= 10 * limit + 3
    assert out.endswith("…") == (len(text) > limit)


@settings(max_examples=100, deadline=None)
@given(st.text(st.characters(blacklist_categories=("Z", "Cs"), blacklist_characters="{}"),
               min_size=1, max_size=30).filter(lambda s: not s.isspace() and " " not in s))
def test_any_joint_name_gives_a_printable_reason(name) -> None:
    """A skeleton whose joint names no profile knows: the reason lists them, printable."""
    if len(name.split()) != 1:  # a name is one word: other whitespace splits it too
        return
    with tempfile.TemporaryDirectory() as d:
        path = _write(Path(d), chain(2, ["Root" + name, name]))
        with pytest.raises(InputError) as info:
            read_recording(path, "bvh", Config())
    assert info.value.reason.isprintable(), info.value.reason


# --- encoding --------------------------------------------------------------------------------

@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_a_utf8_byte_order_mark_is_accepted(tmp_path, newline) -> None:
    text = motive_text().replace("\n", newline)
    plain = read_bvh(_write(tmp_path, text.encode(), "plain.bvh"))
    path = _write(tmp_path, b"\xef\xbb\xbf" + text.encode(), "bom.bvh")
    with_bom = read_bvh(path)
    assert with_bom.skeleton.names == plain.skeleton.names
    np.testing.assert_array_equal(with_bom.values, plain.values)
    arm = read_recording(path, "bvh", Config(), path.read_bytes())  # as ingest calls it
    assert arm.profile == "motive" and arm.n_frames == 30


# --- MOTION header --------------------------------------------------------------------------

@pytest.mark.parametrize("frame_time", ["1e-300", "0", "-0.01", "0.00009", "1.5", "nan",
                                        "inf"])
def test_frame_time_outside_1hz_to_10khz_is_refused(tmp_path, frame_time) -> None:
    text = re.sub(r"Frame Time: \S+", f"Frame Time: {frame_time}", motive_text())
    reason = _reason(_write(tmp_path, text))
    assert reason == (f"Frame Time {float(frame_time)!r} s outside 0.0001 s to 1 s "
                      "(1 Hz to 10000 Hz)")


@pytest.mark.parametrize("frame_time", ["0.0001", "1"])
def test_frame_time_at_the_bounds_reads(tmp_path, frame_time) -> None:
    text = re.sub(r"Frame Time: \S+", f"Frame Time: {frame_time}", motive_text())
    assert read_bvh(_write(tmp_path, text)).frame_time_s == float(frame_time)


def test_more_than_a_million_frames_declared_is_refused(tmp_path) -> None:
    reason = _reason(_write(tmp_path, motive_text().replace("Frames: 30", "Frames: 1000001")))
    assert reason == "Frames: 1000001, more than the 1000000 frames read from one file"


def test_a_flood_of_blank_lines_is_refused_before_it_is_split(tmp_path) -> None:
    text = motive_text(n_frames=2) + "\n" * 10_000
    reason = _reason(_write(tmp_path, text))
    # 2 frame lines + the final newline's empty line + 10,000 more; at most 2 * 2 + 100
    assert reason == "10003 lines after 'Frame Time:' for Frames: 2 (blank lines included)"


def test_a_flood_of_hierarchy_lines_is_refused(tmp_path) -> None:
    text = motive_text().replace("HIERARCHY\n", "HIERARCHY\n" + "\n" * 20_000, 1)
    assert _reason(_write(tmp_path, text)) == ("no MOTION line in the first 16001 lines (a "
                                               "HIERARCHY of at most 1000 joints takes at "
                                               "most 16000)")


def test_a_long_hierarchy_line_is_refused(tmp_path) -> None:
    text = chain(2).replace("OFFSET 0 1 0", "OFFSET 0 1 " + "0" * 5000, 1)
    reason = _reason(_write(tmp_path, text))
    assert reason.startswith("line 8: HIERARCHY line of 5011 characters (at most 4096): ")


# --- frame lines: bounded before tokenising --------------------------------------------------

def _one_long_frame_line(n_chars: int) -> str:
    """motive_text with its first frame line replaced by one of ``n_chars`` characters.

    The fixture's skeleton has 36 channels (11 joints: 6 on the root, 3 on each other), so
    the bound is 36 × 64 = 2304 characters.
    """
    text = motive_text(n_frames=2)
    head, _, rest = text.partition("Frame Time: 0.00833333\n")
    second = rest.split("\n")[1]
    line = ("0 " * 36).ljust(n_chars)
    return head + "Frame Time: 0.00833333\n" + line + "\n" + second + "\n"


def test_a_frame_line_at_the_bound_is_tokenised(tmp_path) -> None:
    """36 values padded with blanks to 2304 characters: within the bound, and it reads."""
    assert read_bvh(_write(tmp_path, _one_long_frame_line(2304))).n_frames == 2


def test_a_frame_line_beyond_the_bound_is_refused(tmp_path) -> None:
    reason = _reason(_write(tmp_path, _one_long_frame_line(2305)))
    line = motive_text(n_frames=2).split("\n").index("Frame Time: 0.00833333") + 2
    assert reason == (f"line {line}: line of 2305 characters, more than 36 values take (at "
                      "most 64 characters each)")


def test_one_huge_frame_line_costs_about_its_text_in_memory(tmp_path) -> None:
    """A 20 MB single frame line: refused with a bounded peak of traced memory.

    Tokenising it (the old reader) costs > 10× the file (2.7 GB for 200 MB); the bound check
    looks at the text in place, so the peak beyond the bytes is the decoded text (1×) plus
    slack; 2× is the tolerance.
    """
    text = motive_text(n_frames=2)
    head, _, _ = text.partition("Frame Time: ")
    data = (head + "Frame Time: 0.00833333\n" + "0.0 " * (5 * 2**20) + "\n").encode()
    path = _write(tmp_path, data)
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match=r"line of 20971520 characters, more than 36"):
            parse_bvh(path, data)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 2 * len(data), f"peak {peak / 2**20:.0f} MiB for {len(data) / 2**20:.0f} MiB"


# --- file size -------------------------------------------------------------------------------

def test_a_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path, monkeypatch
                                                                 ) -> None:
    path = _write(tmp_path, motive_text())
    size = path.stat().st_size
    monkeypatch.setattr(bvh, "MAX_FILE_BYTES", size - 1)

    def no_read(self):
        raise AssertionError(f"{self} was read")

    monkeypatch.setattr(Path, "read_bytes", no_read)
    message = (f"file of {size} bytes, more than the {size - 1} bytes "
               f"({(size - 1) / 2**20:g} MiB) read from one file")
    with pytest.raises(InputError) as info:
        read_bvh(path)
    assert info.value.reason == message
    with pytest.raises(InputError) as info:  # bytes read by the caller (ingest)
        parse_bvh(path, motive_text().encode())
    assert info.value.reason == message


def test_the_documented_size_limit() -> None:
    assert bvh.MAX_FILE_BYTES == 512 * 2**20


# --- end to end: hamp ingest -----------------------------------------------------------------

HOSTILE = {
    "deep.bvh": (chain(990), "line 1026: hierarchy nested deeper than 256 joints"),
    "tiny_dt.bvh": (re.sub(r"Frame Time: \S+", "Frame Time: 1e-300", motive_text()),
                    "Frame Time 1e-300 s outside 0.0001 s to 1 s (1 Hz to 10000 Hz)"),
    "ansi.bvh": (chain(3, [f"{ANSI_RED}Hips", "B", "C"]),
                 r"no right arm: no skeleton profile matches the joint names "
                 r"('\x1b[31mHips', 'B', 'C')"),
}


def test_hamp_ingest_skips_hostile_files_and_reads_the_good_ones(tmp_path) -> None:
    raw = tmp_path / "raw" / "p01"
    raw.mkdir(parents=True)
    _write(raw, motive_text(30), "good1.bvh")
    _write(raw, b"\xef\xbb\xbf" + motive_text(40).encode(), "good_bom.bvh")
    for name, (text, _) in HOSTILE.items():
        _write(raw, text, name)
    db = tmp_path / "hamp.duckdb"
    run = subprocess.run(
        [sys.executable, "-m", "pipeline", "ingest", "--raw", str(tmp_path / "raw"),
         "--db", str(db), "--workers", "1", "--no-progress"],
        capture_output=True, text=True, timeout=300, cwd=Path(__file__).resolve().parents[2])
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr and "\x1b" not in run.stdout + run.stderr
    with duckdb.connect(str(db)) as con:
        rows = dict(con.execute(f"SELECT path, coalesce(error, status) FROM {TRIALS} "
                                "ORDER BY path").fetchall())
    expected = {f"p01/{name}": reason for name, (_, reason) in HOSTILE.items()}
    expected |= {"p01/good1.bvh": "ok", "p01/good_bom.bvh": "ok"}
    assert rows == expected
