"""Polars tokenising and :func:`parse_bvh_batch` against today's reader (numpy.loadtxt).

The reference is the reader with polars switched off (``POLARS_MIN_BYTES`` beyond any file):
every MOTION block then goes through ``numpy.loadtxt``. Each result of the polars paths
must equal it exactly: values bit for bit (same dtype, shape, C order), or the same
InputError (file and message, line number included).
"""

import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.errors import InputError
from pipeline.io import bvh
from pipeline.io.bvh import BvhRecording, format_bvh, make_skeleton, parse_bvh, parse_bvh_batch
from tests.shared_data import SHARED_DATA

BVH_DIR = SHARED_DATA / "bvh"
BVH_FILES = sorted(BVH_DIR.rglob("*.bvh")) if BVH_DIR.is_dir() else []
ROT = ("Zrotation", "Xrotation", "Yrotation")
POS = ("Xposition", "Yposition", "Zposition")
N_FRAMES = 240  # 66 channels x 240 frames: ~140 KB of frame lines, above POLARS_MIN_BYTES


def chain_skeleton(n_joints: int = 21) -> bvh.BvhSkeleton:
    """A root with 6 channels and a chain of joints with 3: 3 + 3 * n_joints channels."""
    rows: list[tuple[str, int, tuple[float, float, float], tuple[str, ...]]] = [
        ("Hips", -1, (0.0, 90.0, 0.0), POS + ROT)]
    rows += [(f"J{i}", i - 1, (0.0, 5.0 + i, 1.0), ROT) for i in range(1, n_joints)]
    return make_skeleton(rows, {n_joints - 1: (0.0, 3.0, 0.0)})


def base_text(n_frames: int = N_FRAMES, n_joints: int = 21, seed: int = 0) -> str:
    sk = chain_skeleton(n_joints)
    rng = np.random.default_rng(seed)
    values = rng.uniform(-170, 170, size=(n_frames, sk.n_channels))
    return format_bvh(sk, 1 / 120, values)


def _split(text: str) -> tuple[str, list[str]]:
    """(everything up to and including the Frame Time line, the frame lines)."""
    end = text.index("\n", text.index("Frame Time:")) + 1
    return text[:end], text[end:].rstrip("\n").split("\n")


def _lines(edit):
    """A variant that rewrites the list of frame lines and joins them with LF + final LF."""
    def variant(text: str) -> str:
        head, lines = _split(text)
        return head + "\n".join(edit(list(lines))) + "\n"
    return variant


def _line(k: int, edit):
    def change(lines: list[str]) -> list[str]:
        lines[k] = edit(lines[k])
        return lines
    return _lines(change)


def _value(k: int, col: int, token: str):
    def edit(line: str) -> str:
        values = line.split(" ")
        values[col] = token
        return " ".join(values)
    return _line(k, edit)


def _compensating(lines: list[str]) -> list[str]:
    """Line 10 gets line 11's first value: same count of values, two ragged lines."""
    first, _, rest = lines[11].partition(" ")
    lines[10] += " " + first
    lines[11] = rest
    return lines


VARIANTS = {  # name: text -> text (applied to base_text)
    "clean": lambda t: t,
    "no final LF": lambda t: t.rstrip("\n"),
    "trailing empty line": lambda t: t + "\n",
    "two trailing empty lines": lambda t: t + "\n\n",
    "blank line inside": _lines(lambda ls: [*ls[:100], "", *ls[100:]]),
    "blank spaces line inside": _lines(lambda ls: [*ls[:100], "  ", *ls[100:]]),
    "CRLF": lambda t: t.replace("\n", "\r\n"),
    "CR only": lambda t: t.replace("\n", "\r"),
    "trailing space every line": _lines(lambda ls: [ln + " " for ln in ls]),
    "trailing space some lines": _lines(lambda ls: [ln + " " * (k % 2) for k, ln in
                                                    enumerate(ls)]),
    "trailing space not first line": _lines(lambda ls: [ln + " " * (k > 0) for k, ln in
                                                        enumerate(ls)]),
    "two trailing spaces": _lines(lambda ls: [ln + "  " for ln in ls]),
    "leading space every line": _lines(lambda ls: [" " + ln for ln in ls]),
    "leading space late line": _line(200, lambda ln: " " + ln),
    "leading and trailing": _lines(lambda ls: [" " + ln + " " for ln in ls]),
    "tabs": _lines(lambda ls: [ln.replace(" ", "\t") for ln in ls]),
    "tab late line": _line(150, lambda ln: ln.replace(" ", "\t", 3)),
    "four spaces (Motive)": _lines(lambda ls: [ln.replace(" ", "    ") + "    " for ln in ls]),
    "mixed blanks": _lines(lambda ls: [ln.replace(" ", " \t  ", 5) for ln in ls]),
    "double space late line": _line(230, lambda ln: ln.replace(" ", "  ", 1)),
    "exponent notation": _lines(lambda ls: [" ".join(f"{float(v):.9e}" for v in ln.split())
                                            for ln in ls]),
    "signs and points": _lines(lambda ls: [re.sub(r"(?<![\d.-])(\d)", r"+\1", ln, count=3)
                                           for ln in ls]),
    "trailing point": _value(3, 5, "5."),
    "leading point": _value(3, 6, "-.5"),
    "nan": _value(7, 4, "nan"),
    "NaN": _value(7, 4, "NaN"),
    "inf": _value(7, 4, "inf"),
    "-inf": _value(7, 4, "-inf"),
    "overflow 1e400": _value(8, 9, "1e400"),
    "subnormal": _value(8, 9, "4.9e-324"),
    "long digits": _value(8, 9, "0.1000000000000000055511151231257827021181583404541015625"),
    "bad token abc": _value(9, 2, "abc"),
    "bad token 1e": _value(9, 2, "1e"),
    "bad token 1.2.3": _value(9, 2, "1.2.3"),
    "bad token --1": _value(9, 2, "--1"),
    "bad token 1-2": _value(9, 2, "1-2"),
    "bad token lone point": _value(9, 2, "."),
    "bad token e5": _value(9, 2, "e5"),
    "non-ASCII token": _value(9, 2, "1\u00b72"),
    "NUL byte": _value(9, 2, "1\x002"),
    "short line": _line(5, lambda ln: ln.rsplit(" ", 1)[0]),
    "long line": _line(5, lambda ln: ln + " 1.0"),
    "compensating ragged lines": _lines(_compensating),
    "trailing spaces, one line longer": _lines(lambda ls: [ln + " " * (k != 5) + " 1.0" * (k == 5)
                                                         for k, ln in enumerate(ls)]),
    "leading spaces, one line longer": _lines(lambda ls: [" " * (k != 5) + "1.0 " * (k == 5) + ln
                                                        for k, ln in enumerate(ls)]),
    "Frames: one more": lambda t: t.replace(f"Frames: {N_FRAMES}", f"Frames: {N_FRAMES + 1}"),
    "Frames: one fewer": lambda t: t.replace(f"Frames: {N_FRAMES}", f"Frames: {N_FRAMES - 1}"),
    "one line less": _lines(lambda ls: ls[:-1]),
    "one line more": _lines(lambda ls: [*ls, ls[0]]),
    "unknown channel": lambda t: t.replace("CHANNELS 3 Zrotation Xrotation Yrotation",
                                           "CHANNELS 3 Zrotation Xrotation Yrot", 1),
    "non-ASCII joint name": lambda t: t.replace("JOINT J3\n", "JOINT J\u00e93\n", 1),
    "no frame lines": lambda t: _split(t)[0].rstrip("\n"),
    "small file (numpy)": lambda t: _small(t),
}


def _small(text: str) -> str:
    head, lines = _split(text)
    return head.replace(f"Frames: {N_FRAMES}", "Frames: 3") + "\n".join(lines[:3]) + "\n"


def _items(tmp: str = "/data") -> list[tuple[str, bytes]]:
    text = base_text()
    return [(f"{tmp}/{name}.bvh", VARIANTS[name](text).encode()) for name in VARIANTS]


def today(items, monkeypatch) -> list[BvhRecording | InputError]:
    """Today's reader: parse_bvh per file with every block left to numpy.loadtxt."""
    with monkeypatch.context() as m:
        m.setattr(bvh, "POLARS_MIN_BYTES", 2**62)
        out: list[BvhRecording | InputError] = []
        for path, data in items:
            try:
                out.append(parse_bvh(path, data))
            except InputError as exc:
                out.append(exc)
        return out


def assert_same(got: Any, expected: Any) -> None:
    """The same recording bit for bit, or the same error (file and message)."""
    if isinstance(expected, InputError):
        assert isinstance(got, InputError), f"{expected.path}: expected {expected.reason!r}"
        assert (got.path, got.reason) == (expected.path, expected.reason)
        return
    assert isinstance(got, BvhRecording), f"{expected.path}: unexpected error {got}"
    assert got.path == expected.path and got.frame_time_s == expected.frame_time_s
    assert got.skeleton.names == expected.skeleton.names
    assert got.skeleton.channels == expected.skeleton.channels
    assert got.skeleton.offsets.tobytes() == expected.skeleton.offsets.tobytes()
    assert got.values.dtype == expected.values.dtype == np.float64
    assert got.values.shape == expected.values.shape
    assert got.values.flags.c_contiguous and got.values.flags.writeable
    assert got.values.tobytes() == expected.values.tobytes()  # bit for bit, NaN included


class Spy:
    """Counts the polars calls and the calls that gave values."""

    def __init__(self, monkeypatch) -> None:
        self.calls = 0
        self.read = 0
        real = bvh._polars_values

        def spy(*args, **kwargs):
            self.calls += 1
            values = real(*args, **kwargs)
            self.read += values is not None
            return values
        monkeypatch.setattr(bvh, "_polars_values", spy)


def test_the_variants_are_what_they_say(monkeypatch) -> None:
    """The reference itself: the clean file reads, its odd relatives read or fail as expected
    by hand (so the comparisons below cover accepted and refused files)."""
    results: dict[str, Any] = dict(zip(VARIANTS, today(_items(), monkeypatch), strict=True))
    assert isinstance(results["clean"], BvhRecording)
    assert results["clean"].values.shape == (N_FRAMES, 66)
    for name in ("nan", "NaN"):
        assert np.isnan(results[name].values[7, 4])
    assert results["-inf"].values[7, 4] == -np.inf
    assert results["overflow 1e400"].values[8, 9] == np.inf
    assert results["subnormal"].values[8, 9] == 5e-324
    assert results["long digits"].values[8, 9] == 0.1
    assert isinstance(results["short line"], InputError)
    assert re.search(r"line \d+: expected 66 values", results["short line"].reason)
    assert "value 3 is not a number: 'abc'" in results["bad token abc"].reason
    assert "Frames: 241 but 240 frame lines" in results["Frames: one more"].reason
    accepted = [n for n, r in results.items() if isinstance(r, BvhRecording)]
    assert len(accepted) >= 25 and len(results) - len(accepted) >= 12


def test_batch_equals_today_on_odd_files(monkeypatch) -> None:
    """Every odd file alone and all of them in one batch: today's result exactly."""
    items = _items()
    expected = today(items, monkeypatch)
    spy = Spy(monkeypatch)
    for item, exp in zip(items, expected, strict=True):
        assert_same(parse_bvh_batch([item])[0], exp)
    assert spy.read > 10  # polars did read most of the accepted ones
    for got, exp in zip(parse_bvh_batch(items), expected, strict=True):
        assert_same(got, exp)
    for got, exp in zip(parse_bvh_batch(items[::-1]), expected[::-1], strict=True):
        assert_same(got, exp)


def test_per_file_parse_equals_today(monkeypatch) -> None:
    items = _items()
    expected = today(items, monkeypatch)
    for (path, data), exp in zip(items, expected, strict=True):
        try:
            got: BvhRecording | InputError = parse_bvh(path, data)
        except InputError as exc:
            got = exc
        assert_same(got, exp)


def test_one_polars_call_per_channel_count(monkeypatch) -> None:
    """20 clean files of 66 channels and 5 of 45 (trailing spaces): two polars calls."""
    items = [(f"/d/a{i}.bvh", base_text(seed=i).encode()) for i in range(20)]
    trailing = _lines(lambda ls: [ln + " " for ln in ls])
    items += [(f"/d/b{i}.bvh", trailing(base_text(n_joints=14, seed=i)).encode())
              for i in range(5)]
    expected = today(items, monkeypatch)
    spy = Spy(monkeypatch)
    got = parse_bvh_batch(items)
    assert (spy.calls, spy.read) == (2, 2)
    for g, e in zip(got, expected, strict=True):
        assert_same(g, e)
        assert isinstance(g, BvhRecording) and g.values.flags.owndata


def test_two_files_whose_wrong_counts_cancel_are_not_mixed(monkeypatch) -> None:
    """One file with a frame line too many, the next with one too few: the batch's total is
    right, but each file must still fail on its own count."""
    text = base_text()
    more = _lines(lambda ls: [*ls, ls[0]])(text)
    fewer = _lines(lambda ls: ls[:-1])(text)
    items = [("/d/more.bvh", more.encode()), ("/d/fewer.bvh", fewer.encode()),
             ("/d/ok.bvh", text.encode())]
    got: list[Any] = parse_bvh_batch(items)
    assert [type(g) for g in got] == [InputError, InputError, BvhRecording]
    assert got[0].reason == "Frames: 240 but 241 frame lines (extra frame lines)"
    assert got[1].reason == "Frames: 240 but 239 frame lines (truncated MOTION)"
    for g, e in zip(got, today(items, monkeypatch), strict=True):
        assert_same(g, e)


def test_a_bad_file_in_a_batch_leaves_the_others_batched(monkeypatch) -> None:
    """A bad token makes polars refuse the whole concatenated block: every file is then
    read on its own, the bad one failing with its line."""
    text = base_text()
    items = [(f"/d/{i}.bvh", text.encode()) for i in range(3)]
    items.insert(1, ("/d/bad.bvh", VARIANTS["bad token 1e"](text).encode()))
    got = parse_bvh_batch(items)
    expected: list[Any] = today(items, monkeypatch)
    # HIERARCHY 1 line, root 4, 20 joints x 4, End Site 4, 21 closing braces: 110 lines;
    # MOTION, Frames, Frame Time: 111-113; frame line 9 (from 0) is line 114 + 9 = 123
    assert expected[1].reason == "line 123: value 3 is not a number: '1e'"
    for g, e in zip(got, expected, strict=True):
        assert_same(g, e)


def test_letters_are_left_to_numpy(monkeypatch) -> None:
    """A block with letters (nan, inf) is tokenised by numpy.loadtxt, never polars."""
    spy = Spy(monkeypatch)
    items = [(f"/d/{name}.bvh", VARIANTS[name](base_text()).encode())
             for name in ("nan", "inf", "bad token abc")]
    got = parse_bvh_batch(items)
    assert spy.calls == 0 and isinstance(got[0], BvhRecording)


def test_empty_batch() -> None:
    assert parse_bvh_batch([]) == []


@pytest.mark.skipif(not BVH_FILES, reason=f"shared BVH samples not found at {BVH_DIR}")
def test_batch_equals_today_on_the_shared_files(monkeypatch) -> None:
    items = [(str(p), p.read_bytes()) for p in BVH_FILES]
    expected = today(items, monkeypatch)
    spy = Spy(monkeypatch)
    got = parse_bvh_batch(items)
    assert spy.read >= 5
    for g, e in zip(got, expected, strict=True):
        assert_same(g, e)
    for (path, data), e in zip(items, expected, strict=True):
        assert_same(parse_bvh(path, data), e)


def test_no_polars_in_a_child_forked_after_polars_ran(monkeypatch) -> None:
    """A process whose polars was started by its parent before ``fork`` reads with numpy."""
    items = _items()[:3]
    expected = today(items, monkeypatch)
    monkeypatch.setattr(bvh, "_polars_pid", os.getpid() + 1)  # as in such a child
    spy = Spy(monkeypatch)
    for g, e in zip(parse_bvh_batch(items), expected, strict=True):
        assert_same(g, e)
    assert spy.calls == 0


def _child_parse(items, out) -> None:
    got = parse_bvh_batch(items)[0]
    assert isinstance(got, BvhRecording)
    out.put((got.values.tobytes(), bvh._polars_pid == os.getpid()))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_child_forked_after_its_parent_used_polars_reads_with_numpy() -> None:
    """A real fork: the child gives the same values without touching polars (whose thread
    pool it lacks), and finishes."""
    import multiprocessing

    items = [("/d/a.bvh", base_text().encode())]
    expected = parse_bvh_batch(items)[0]
    assert isinstance(expected, BvhRecording) and bvh._polars_pid == os.getpid()
    context = multiprocessing.get_context("fork")
    out = context.Queue()
    child = context.Process(target=_child_parse, args=(items, out))
    child.start()
    try:
        values, used_polars = out.get(timeout=60)  # before join: the values fill the pipe
    finally:
        child.join(timeout=10)
        if child.is_alive():
            child.kill()
    assert child.exitcode == 0
    assert values == expected.values.tobytes() and not used_polars


def test_hierarchy_is_read_once_per_distinct_header(monkeypatch) -> None:
    calls: list[str] = []
    real = bvh._parse_hierarchy
    monkeypatch.setattr(bvh, "_HIERARCHY_CACHE", {})
    def counting(*args: Any) -> bvh.BvhSkeleton:
        calls.append(args[0])
        return real(*args)
    monkeypatch.setattr(bvh, "_parse_hierarchy", counting)
    text = base_text(n_frames=3)
    a, b = parse_bvh("/d/a.bvh", text.encode()), parse_bvh("/d/b.bvh", text.encode())
    assert calls == ["/d/a.bvh"] and a.skeleton is b.skeleton and b.path == "/d/b.bvh"
    assert not a.skeleton.offsets.flags.writeable
    bad = text.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation", 1)
    for name in ("/d/bad1.bvh", "/d/bad2.bvh"):  # a failing header is not remembered
        with pytest.raises(InputError) as info:
            parse_bvh(name, bad.encode())
        assert info.value.path == name
    for n in range(3, 3 + 2 * bvh._HIERARCHY_CACHE_SIZE):  # distinct headers: bounded
        parse_bvh(f"/d/{n}.bvh", base_text(n_frames=2, n_joints=n).encode())
    assert len(bvh._HIERARCHY_CACHE) == bvh._HIERARCHY_CACHE_SIZE


TOKEN = st.text(alphabet="0123456789.-+eE", min_size=1, max_size=10)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.lists(TOKEN, min_size=3, max_size=3), min_size=1, max_size=4))
def test_polars_reads_a_token_only_as_numpy_does(rows) -> None:
    """Tokens of the bytes polars is given: whenever polars gives values, numpy.loadtxt
    accepts the same lines and gives the same float64 bits (else the file goes to numpy)."""
    lines = [" ".join(r) for r in rows]
    got = bvh._polars_values(("\n".join(lines) + "\n").encode(), 3, len(rows))
    try:
        expected = np.loadtxt(lines, dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        assert got is None
        return
    assert got is None or got.tobytes() == expected.tobytes()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=6,
                max_size=6), st.sampled_from(["{!r}", "{:.6f}", "{:.17g}", "{:.3e}"]))
def test_polars_rounds_every_float_as_numpy(values, form) -> None:
    """Round-tripped and rounded decimal forms of float64: identical bits."""
    lines = [" ".join(form.format(v) for v in values[:3]),
             " ".join(form.format(v) for v in values[3:])]
    got = bvh._polars_values(("\n".join(lines)).encode(), 3, 2)
    expected = np.loadtxt(lines, dtype=np.float64, comments=None, ndmin=2)
    assert got is not None and got.tobytes() == expected.tobytes()


def test_polars_start_up_is_not_paid_at_import(tmp_path: Path) -> None:
    """Importing the reader does not import polars (~0.2 s): only tokenising does."""
    import subprocess
    import sys
    code = ("import sys; import pipeline.io.bvh, pipeline.io.recording; "
            "print('polars' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).resolve().parents[2])
    assert out.stdout.strip() == "False"


def motion_line_walk(text: str, max_lines: int) -> tuple[int, int] | str:
    """The first line that is MOTION alone (blanks around), among the first max_lines + 1."""
    lines = text.split("\n")
    pos = 0
    for number, line in enumerate(lines):
        if number > max_lines:
            return "beyond"
        if line.strip(" \t") == "MOTION":
            return pos, pos + len(line)
        pos += len(line) + 1
    return "none"


LINE = st.sampled_from(["MOTION", " \tMOTION  ", "MOTIONS", "xMOTION", "MOTION x", "",
                        "HIERARCHY", "MOT", "ION", "MOTIONMOTION", "\tMOTION\t"])


@settings(max_examples=400, deadline=None)
@given(st.lists(LINE, max_size=14), st.integers(0, 6))
def test_the_motion_line_is_the_first_within_the_bound(lines, max_lines) -> None:
    """The word search finds the line the line-by-line walk finds, or fails as it does."""
    text = "\n".join(lines)
    expected = motion_line_walk(text, max_lines)
    old = bvh.MAX_HEADER_LINES
    try:
        bvh.MAX_HEADER_LINES = max_lines
        found = bvh._find_motion("f.bvh", text)
    except InputError as exc:
        if expected == "none":
            assert exc.reason == "no MOTION line (truncated file or not BVH)"
        else:
            assert expected == "beyond" and "no MOTION line in the first" in exc.reason
        return
    finally:
        bvh.MAX_HEADER_LINES = old
    assert (found.start(), found.end()) == expected
