"""Every bad-input case for BVH files, and a mutation property test."""

import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.config import Config
from pipeline.errors import InputError
from pipeline.io.bvh import format_bvh, make_skeleton, read_bvh
from pipeline.io.recording import read_recording
from tests.arm_frames_of import arm_frames_of

ROT = ("Zrotation", "Xrotation", "Yrotation")
POS = ("Xposition", "Yposition", "Zposition")


def motive_skeleton(arm=("RShoulder", "RUArm", "RFArm", "RHand")):
    rows = [("Hip", -1, (0, 0.9, 0), POS + ROT), ("Ab", 0, (0, 0.1, 0), ROT),
            ("Chest", 1, (0, 0.2, 0), ROT), ("Neck", 2, (0, 0.2, 0), ROT),
            ("Head", 3, (0, 0.1, 0), ROT),
            (arm[0], 2, (-0.05, 0.15, 0), ROT), (arm[1], 5, (-0.12, 0, 0), ROT),
            (arm[2], 6, (-0.30, 0, 0), ROT), (arm[3], 7, (-0.25, 0, 0), ROT),
            ("LShoulder", 2, (0.05, 0.15, 0), ROT), ("LUArm", 9, (0.12, 0, 0), ROT)]
    return make_skeleton(rows, {4: (0, 0.15, 0), 8: (-0.18, 0, 0), 10: (0.3, 0, 0)})


def motive_text(n_frames=30, arm=("RShoulder", "RUArm", "RFArm", "RHand")):
    sk = motive_skeleton(arm)
    values = np.zeros((n_frames, sk.n_channels))
    t = np.linspace(0, 1, n_frames)
    values[:, 3 * 6 + 3] = -70 + 40 * t  # RUArm Zrotation: arm swings
    values[:, 3 * 7 + 3] = 60 * t + 10  # RFArm Zrotation: elbow bends (keeps Φ defined)
    values[:, 3 * 7 + 4] = 30.0
    return format_bvh(sk, 1 / 120, values)


def _write(tmp_path: Path, content: str | bytes, name: str = "bad.bvh") -> Path:
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


def _frame_lines(text: str) -> tuple[str, list[str]]:
    head, _, body = text.partition("Frame Time: ")
    first, _, rest = body.partition("\n")
    return head + "Frame Time: " + first + "\n", rest.strip("\n").split("\n")


def _truncated(text):
    return text[: int(len(text) * 0.97)]


def _edit_frame(text, index, edit):
    """The text with frame line ``index`` replaced by ``edit(line)``."""
    head, frames = _frame_lines(text)
    frames[index] = edit(frames[index])
    return head + "\n".join(frames) + "\n"


def _wrong_count(text):
    return _edit_frame(text, 5, lambda line: " ".join(line.split()[:-1]))


def _non_numeric(text):
    return _edit_frame(text, 3, lambda line: line.replace("0.000000", "abc", 1))


def _nan(text):
    return _edit_frame(text, 7, lambda line: line.replace("0.000000", "nan", 1))


def _inf(text):
    return _edit_frame(text, 7, lambda line: line.replace("0.000000", "-inf", 1))


def _frames_disagree(text):
    return text.replace("Frames: 30", "Frames: 31")


def _fewer_frames_declared(text):
    return text.replace("Frames: 30", "Frames: 29")


def _zero_frames(text):
    head, _ = _frame_lines(text)
    return head.replace("Frames: 30", "Frames: 0")


def _unknown_channel(text):
    return text.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation "
                        "Xrotation Yrot", 1)


def _unbalanced_open(text):
    assert "\tJOINT Ab\n\t{" in text
    return text.replace("\tJOINT Ab\n\t{", "\tJOINT Ab\n\t{\n\t{", 1)


def _unbalanced_close(text):
    return text.replace("MOTION", "}\nMOTION", 1)


BAD_CASES = [
    ("truncated MOTION", _truncated, r"line \d+: expected 36 values .*, found \d+"),
    ("wrong count of values", _wrong_count, r"line 77: expected 36 values .*, found 35"),
    ("non-numeric token", _non_numeric, r"line 75: value 1 is not a number: 'abc'"),
    ("Frames: too many", _frames_disagree, r"Frames: 31 but 30 frame lines"),
    ("Frames: too few", _fewer_frames_declared, r"Frames: 29 but 30 frame lines"),
    ("zero frames", _zero_frames, r"zero frames"),
    ("unknown channel", _unknown_channel, r"unknown channel name\(s\) \['Yrot'\]"),
    ("unbalanced open brace", _unbalanced_open, r"unbalanced braces"),
    ("unbalanced close brace", _unbalanced_close, r"unbalanced braces"),
    ("empty file", lambda text: "", r"empty file"),
    ("whitespace only", lambda text: "  \n\n", r"empty file"),
    ("no MOTION", lambda text: text.split("MOTION")[0], r"no MOTION line"),
    ("no HIERARCHY", lambda text: text.replace("HIERARCHY", "HIERARCHIE"), r"'HIERARCHY'"),
    ("missing Frame Time", lambda text: re.sub(r"Frame Time: .*\n", "", text),
     r"Frames: N.*Frame Time"),
]


@pytest.mark.parametrize(("case", "mutate", "message"), BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_bvh_raises_input_error_naming_file(tmp_path, case, mutate, message) -> None:
    path = _write(tmp_path, mutate(motive_text()))
    with pytest.raises(InputError) as info:
        read_recording(path, "bvh", Config())
    assert info.value.path == str(path)
    assert re.search(message, info.value.reason), info.value.reason
    assert str(path) in str(info.value)


@pytest.mark.parametrize("mutate", [_nan, _inf], ids=["nan", "-inf"])
def test_a_non_finite_channel_value_is_an_invalid_frame_not_an_error(tmp_path, mutate) -> None:
    """An unsolved frame (nan / inf written by the exporter) is kept by the parser and read
    as an invalid frame: only frame 7 is flagged, the others are as without it."""
    path = _write(tmp_path, mutate(motive_text()))
    assert not np.isfinite(read_bvh(path).values[7]).all()
    arm = read_recording(path, "bvh", Config())
    clean = read_recording(_write(tmp_path, motive_text(), "clean.bvh"), "bvh", Config())
    assert arm.valid is not None and np.flatnonzero(~arm.valid).tolist() == [7]
    keep = np.arange(arm.n_frames) != 7
    np.testing.assert_array_equal(arm.wrist[keep], clean.wrist[keep])
    assert f"1 of {arm.n_frames} frames invalid (non-finite or absurd source values)" \
        in arm.notes


def test_binary_garbage(tmp_path) -> None:
    rng = np.random.default_rng(0)
    path = _write(tmp_path, rng.integers(0, 256, 2000, dtype=np.uint8).tobytes())
    with pytest.raises(InputError, match=r"binary data|not UTF-8"):
        read_bvh(path)


def test_missing_right_arm_joint(tmp_path) -> None:
    path = _write(tmp_path, motive_text(arm=("RShoulder", "RUArm", "RLowerArm", "RHand")))
    with pytest.raises(InputError, match="no right arm"):
        read_recording(path, "bvh", Config())


def test_duplicate_right_arm_joint(tmp_path) -> None:
    path = _write(tmp_path, motive_text(arm=("RShoulder", "RUArm", "RFArm", "RFArm")))
    with pytest.raises(InputError, match="duplicate joint name 'RFArm'"):
        read_recording(path, "bvh", Config())


def test_the_valid_base_file_reads(tmp_path) -> None:
    """The fixture the mutations start from is itself good (so the cases above are real)."""
    arm = read_recording(_write(tmp_path, motive_text()), "bvh", Config())
    assert arm.profile == "motive"
    assert arm.up_axis == "+y"
    np.testing.assert_allclose(arm.forward, [0, 0, 1], atol=1e-12)
    frames = arm_frames_of(arm, Config(), "t")
    assert len(frames) == 30
    assert np.isfinite(frames["phi_rad"]).all()


MUTATIONS = st.sampled_from(["delete", "insert", "replace", "duplicate_line", "drop_line"])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(MUTATIONS, st.floats(0, 1), st.text(
    alphabet="{}0123456789.-+eE naXYZ\n\tJOINTMOTIONFrames:", min_size=0, max_size=6)),
    min_size=1, max_size=4))
def test_mutated_bvh_reads_or_raises_input_error(mutations) -> None:
    text = motive_text(n_frames=8)
    for kind, where, snippet in mutations:
        i = int(where * len(text))
        lines = text.split("\n")
        k = min(int(where * len(lines)), len(lines) - 1)
        if kind == "delete":
            text = text[:i] + text[i + 1 + len(snippet):]
        elif kind == "insert":
            text = text[:i] + snippet + text[i:]
        elif kind == "replace":
            text = text[:i] + snippet + text[i + len(snippet):]
        elif kind == "duplicate_line":
            text = "\n".join(lines[: k + 1] + lines[k:])
        else:
            text = "\n".join(lines[:k] + lines[k + 1:])
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "m.bvh"
        path.write_text(text)
        try:
            arm = read_recording(path, "bvh", Config())
            frames = arm_frames_of(arm, Config(), "m")
        except InputError as exc:
            assert exc.path == str(path) and exc.reason
            return
    assert len(frames) == arm.n_frames > 0
    assert np.isfinite(frames[["s_x", "e_x", "w_x", "f_x", "q_w"]].to_numpy()).all()
