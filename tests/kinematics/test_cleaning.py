"""Cleaning of joint tracks: invalid frames, glitches, long gaps, rest poses (closed forms).

Expected values are written by hand: a linear interpolation between the valid neighbours
(p_a + (i − a)/(b − a) · (p_b − p_a)), a rotation about z at the interpolated angle, scipy's
Slerp, and the interpolation error bound |f − L| ≤ (t − t_a)(t_b − t)/2 · max|f''|.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from pipeline.config import Config, IngestConfig
from pipeline.errors import InputError
from pipeline.io.recording import read_recording
from pipeline.kinematics.cleaning import CleanedTracks, clean_tracks
from tests.shared_data import SHARED_DATA

DT = 1 / 120
INGEST = IngestConfig()
LIMITS = {"max_gap_frames": INGEST.max_gap_frames,
          "max_joint_speed_mps": INGEST.max_joint_speed_mps,
          "max_abs_position_m": INGEST.max_abs_position_m,
          "max_rest_pose_share": INGEST.max_rest_pose_share}
G = INGEST.max_gap_frames  # 12
S0 = np.array([0.0, -0.2, 1.4])


def _min_jerk(n: int, dt: float, distance_m: float, duration_s: float) -> np.ndarray:
    """x(τ) = D (10τ³ − 15τ⁴ + 6τ⁵) along +x, τ = t / T clipped to [0, 1]; (n,) m.

    Peak speed 1.875 D / T at τ = 1/2.
    """
    tau = np.clip(np.arange(n) * dt / duration_s, 0.0, 1.0)
    return distance_m * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)


def _reach(n: int = 120, dt: float = DT, distance_m: float = 0.5, duration_s: float = 0.3,
           delay_frames: int = 20) -> dict[str, np.ndarray]:
    """S still, the hanging arm's elbow and wrist reaching forward (+x) together (m)."""
    x = _min_jerk(n + delay_frames, dt, distance_m, duration_s)[:n]
    x = np.concatenate([np.zeros(delay_frames), x])[:n]
    shift = np.stack([x, np.zeros(n), 0.5 * x], axis=1)
    return {"S": np.tile(S0, (n, 1)), "E": S0 + np.array([0.0, 0.0, -0.28]) + 0.5 * shift,
            "W": S0 + np.array([0.05, 0.0, -0.53]) + shift}


#: Arm held out sideways (−y), horizontal, from the same shoulder.
T_POSE = {"S": S0, "E": S0 + np.array([0.0, -0.28, 0.0]), "W": S0 + np.array([0.0, -0.53, 0.0])}


def _clean(tracks: dict[str, np.ndarray], dt: float = DT, **kw: object) -> CleanedTracks:
    return clean_tracks(tracks, frame_time_s=dt, **{**LIMITS, **kw})  # type: ignore[arg-type]


def _lerp(p: np.ndarray, a: int, b: int) -> np.ndarray:
    """Frames a+1..b−1 of p linearly interpolated between frames a and b, by hand."""
    s = (np.arange(a + 1, b) - a) / (b - a)
    return p[a] + s[:, None] * (p[b] - p[a])


def _assert_untouched(result: CleanedTracks, tracks: dict[str, np.ndarray]) -> None:
    for key, p in tracks.items():
        ok = ~result.interpolated
        np.testing.assert_array_equal(result.tracks[key][ok], p[ok])


# --- a smooth recording is left alone -----------------------------------------------------

@pytest.mark.parametrize(("dt", "distance_m", "duration_s"), [
    (1 / 120, 0.5, 0.3),   # peak 1.875 · 0.5 / 0.3 = 3.1 m/s
    (1 / 30, 0.5, 0.3),    # the same reach at 30 Hz: 9 frames
    (1 / 120, 1.0, 0.15),  # peak 12.5 m/s, still below 15 m/s
])
def test_a_fast_real_reach_is_not_a_glitch(dt, distance_m, duration_s) -> None:
    tracks = _reach(120, dt, distance_m, duration_s)
    w = tracks["W"]
    peak = np.linalg.norm(np.diff(w, axis=0), axis=1).max() / dt
    assert peak == pytest.approx(1.875 * distance_m / duration_s * np.sqrt(1.25), rel=0.02)
    result = _clean(tracks, dt)
    assert (result.span, result.n_leading, result.n_trailing) == ((0, 119), 0, 0)
    assert not result.interpolated.any() and result.long_gaps == () and result.notes == ()
    _assert_untouched(result, tracks)


# --- rest poses ---------------------------------------------------------------------------

@pytest.mark.parametrize("n_pose", [1, 5, 30])
def test_a_leading_t_pose_is_excluded(n_pose) -> None:
    """T pose (arm sideways) in the first frames, then the hanging arm and a reach."""
    tracks = _reach(120)
    for key, p in T_POSE.items():
        tracks[key][:n_pose] = p
    result = _clean(tracks)
    assert (result.span, result.n_leading, result.n_trailing) == ((n_pose, 119), n_pose, 0)
    assert not result.interpolated.any() and result.long_gaps == ()
    what = "frame 0 is" if n_pose == 1 else f"frames 0-{n_pose - 1} are"
    assert result.notes[0].startswith(f"{what} another posture (rest/T pose)")
    _assert_untouched(result, tracks)  # excluded frames keep their values


def test_a_trailing_t_pose_is_excluded() -> None:
    tracks = _reach(120)
    for key, p in T_POSE.items():
        tracks[key][-3:] = p
    result = _clean(tracks)
    assert (result.span, result.n_leading, result.n_trailing) == ((0, 116), 0, 3)
    assert not result.interpolated.any() and result.long_gaps == ()
    assert result.notes == (result.notes[0],) and "frames 117-119 are" in result.notes[0]


def test_t_poses_at_both_ends_are_excluded() -> None:
    """The same posture at both ends: the middle (the longest block) is the recording."""
    tracks = _reach(120, distance_m=0.0)  # arm still: the jumps out and back cancel exactly
    for key, p in T_POSE.items():
        tracks[key][:1] = p
        tracks[key][-2:] = p
    result = _clean(tracks)
    assert (result.span, result.n_leading, result.n_trailing) == ((1, 117), 1, 2)
    assert not result.interpolated.any()


def test_a_leading_posture_longer_than_the_share_is_reported_not_excluded() -> None:
    """31 of 120 frames (> 25 %) in another posture: kept, and the trial suspect."""
    tracks = _reach(120)
    for key, p in T_POSE.items():
        tracks[key][:31] = p
    result = _clean(tracks)
    assert (result.span, result.n_leading) == ((0, 119), 0)
    assert result.long_gaps == ((0, 30),)
    assert "left as recorded, trial suspect" in result.notes[0]
    _assert_untouched(result, tracks)


def test_a_single_jump_mid_recording_is_reported_not_excluded() -> None:
    """The second half displaced by 0.5 m in one frame and never back: a long glitch."""
    tracks = _reach(100)
    tracks["W"][60:] += [0.0, 0.5, 0.0]
    result = _clean(tracks)
    assert (result.span, result.n_leading, result.n_trailing) == ((0, 99), 0, 0)
    assert result.long_gaps == ((60, 99),)
    assert not result.interpolated.any()
    assert result.notes == ("frames 60-99 are cut off by a jump of 60 m/s that is neither a "
                            "glitch nor a rest pose: left as recorded, trial suspect",)
    _assert_untouched(result, tracks)


# --- invalid frames -----------------------------------------------------------------------

def test_absurd_values_are_interpolated_from_their_neighbours() -> None:
    """3.4e38 (float32's largest) and 1e308 in one coordinate: the whole frame is refilled."""
    tracks = _reach(120)
    original = {k: v.copy() for k, v in tracks.items()}
    tracks["W"][40, 2] = 3.4e38
    tracks["E"][80, 0] = -1e308
    result = _clean(tracks)
    np.testing.assert_array_equal(np.flatnonzero(result.interpolated), [40, 80])
    for key, p in original.items():
        for i in (40, 80):
            np.testing.assert_allclose(result.tracks[key][i], (p[i - 1] + p[i + 1]) / 2,
                                       rtol=0, atol=1e-15)
    assert result.span == (0, 119) and result.long_gaps == ()
    assert result.notes == ("2 invalid frames (flagged, non-finite or beyond ±10000 m) "
                            "interpolated (frames 40, 80)",)


def test_frames_flagged_invalid_by_the_reader_are_interpolated() -> None:
    tracks = _reach(120)
    valid = np.ones(120, dtype=bool)
    valid[[10, 11, 50]] = False
    result = _clean(tracks, valid=valid)
    np.testing.assert_array_equal(result.interpolated, ~valid)
    np.testing.assert_allclose(result.tracks["W"][10:12], _lerp(tracks["W"], 9, 12), atol=1e-15)


@pytest.mark.parametrize(("length", "long"), [(G, False), (G + 1, True)])
def test_a_gap_of_nan_rows_is_interpolated_and_a_long_one_reported(length, long) -> None:
    tracks = _reach(120)
    original = {k: v.copy() for k, v in tracks.items()}
    for p in tracks.values():
        p[30:30 + length] = np.nan
    result = _clean(tracks)
    end = 30 + length
    np.testing.assert_array_equal(np.flatnonzero(result.interpolated), np.arange(30, end))
    for key, p in original.items():
        np.testing.assert_allclose(result.tracks[key][30:end], _lerp(p, 29, end), atol=1e-15)
    assert result.long_gaps == (((30, end - 1),) if long else ())
    assert result.span == (0, 119)


def test_several_long_gaps_make_one_note() -> None:
    tracks = _reach(200)
    for p in tracks.values():
        for start in (20, 60, 100, 140):
            p[start:start + 20] = np.nan
    result = _clean(tracks)
    assert result.long_gaps == ((20, 39), (60, 79), (100, 119), (140, 159))
    assert result.notes[-1] == ("4 runs of invalid frames longer than max_gap_frames 12 "
                                "(frames 20-39, 60-79, 100-119, …): filled, trial suspect")


def test_gaps_at_the_ends_hold_the_nearest_valid_value() -> None:
    tracks = _reach(120)
    for p in tracks.values():
        p[:4] = np.nan
        p[-2:] = np.nan
    result = _clean(tracks)
    assert result.span == (0, 119)  # missing frames are not a rest pose
    for key, p in tracks.items():
        np.testing.assert_array_equal(result.tracks[key][:4], np.tile(p[4], (4, 1)))
        np.testing.assert_array_equal(result.tracks[key][-2:], np.tile(p[-3], (2, 1)))


def test_no_valid_frame_is_an_error() -> None:
    tracks = {"W": np.full((5, 3), np.nan)}
    with pytest.raises(ValueError, match=r"^no valid frames$"):
        _clean(tracks)
    with pytest.raises(ValueError, match=r"^no valid frames"):
        _clean({"W": np.zeros((0, 3))})
    with pytest.raises(ValueError, match=r"^no valid frames$"):
        _clean({"W": np.zeros((3, 3))}, valid=np.zeros(3, dtype=bool))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"tracks": {"W": np.zeros((4, 3)), "E": np.zeros((5, 3))}}, r"track 'E': shape \(5, 3\)"),
    ({"tracks": {"W": np.zeros((4, 2))}}, r"track 'W': shape \(4, 2\), expected \(4, 3\)"),
    ({"valid": np.ones(3, dtype=bool)}, r"valid: shape \(3,\), expected \(4,\)"),
    ({"rotation": np.zeros((4, 3))}, r"rotation: shape \(4, 3\)"),
    ({"jump_keys": ["F"]}, "jump_keys"),
    ({"frame_time_s": 0.0}, "frame_time_s must be"),
    ({"max_gap_frames": -1}, "max_gap_frames must be"),
    ({"max_rest_pose_share": 1.5}, "max_rest_pose_share must be"),
])
def test_bad_arguments_are_refused(kwargs, message) -> None:
    args = {"tracks": {"W": np.zeros((4, 3))}, "frame_time_s": DT, **LIMITS, **kwargs}
    with pytest.raises(ValueError, match=message):
        clean_tracks(**args)


# --- glitches -----------------------------------------------------------------------------

def test_an_isolated_teleport_frame_is_interpolated() -> None:
    tracks = _reach(120)
    original = tracks["W"].copy()
    tracks["W"][50] += [0.0, 0.0, 0.4]  # 0.4 m in one frame: 48 m/s out and back
    result = _clean(tracks)
    np.testing.assert_array_equal(np.flatnonzero(result.interpolated), [50])
    np.testing.assert_allclose(result.tracks["W"][50], (original[49] + original[51]) / 2,
                               atol=1e-15)
    assert result.span == (0, 119) and result.long_gaps == ()
    assert result.notes == ("1 glitch frames (a jump faster than 15 m/s out and back) "
                            "interpolated (frames 50)",)


def test_a_teleport_beside_a_gap_is_interpolated() -> None:
    """Frames 30-33 lost, frame 34 0.5 m off: 0.5 m / 5 frames = 12 m/s from frame 29 (no
    jump), 60 m/s to frame 35 (a jump); without frame 34, 29 and 35 are no jump apart."""
    tracks = _reach(120)
    original = tracks["W"].copy()
    for p in tracks.values():
        p[30:34] = np.nan
    tracks["W"][34] += [0.0, 0.5, 0.0]
    result = _clean(tracks)
    np.testing.assert_array_equal(np.flatnonzero(result.interpolated), np.arange(30, 35))
    np.testing.assert_allclose(result.tracks["W"][30:35], _lerp(original, 29, 35), atol=1e-15)
    assert (result.span, result.long_gaps) == ((0, 119), ())


def test_a_short_stretch_between_gaps_is_kept() -> None:
    """Tracking flickers (2 frames seen between two lost runs): the 2 frames are data."""
    tracks = _reach(120)
    for p in tracks.values():
        p[30:34] = np.nan
        p[36:40] = np.nan
    result = _clean(tracks)
    np.testing.assert_array_equal(np.flatnonzero(result.interpolated),
                                  [30, 31, 32, 33, 36, 37, 38, 39])


def test_a_run_of_random_junk_frames_is_interpolated() -> None:
    """Three frames of unrelated positions, each far from the next: a glitch of 3 frames."""
    tracks = _reach(120)
    original = tracks["W"].copy()
    tracks["W"][70:73] = [[2.0, 1.0, 0.0], [-1.0, 3.0, 2.0], [0.5, -2.0, 1.0]]
    result = _clean(tracks)
    np.testing.assert_array_equal(np.flatnonzero(result.interpolated), [70, 71, 72])
    np.testing.assert_allclose(result.tracks["W"][70:73], _lerp(original, 69, 73), atol=1e-15)


def test_a_long_glitch_that_jumps_back_is_interpolated_and_reported() -> None:
    """30 frames (> 12, ≤ 25 % of 200) displaced by 0.4 m and back: a long glitch."""
    tracks = _reach(200)
    original = tracks["E"].copy()
    tracks["E"][40:70] += [0.4, 0.0, 0.0]
    result = _clean(tracks)
    np.testing.assert_array_equal(np.flatnonzero(result.interpolated), np.arange(40, 70))
    np.testing.assert_allclose(result.tracks["E"][40:70], _lerp(original, 39, 70), atol=1e-15)
    assert result.long_gaps == ((40, 69),)
    assert result.span == (0, 199)


def test_three_postures_are_no_glitch_and_are_reported() -> None:
    """0.4 m away for 30 frames, then 0.8 m: the jump back does not undo the jump out."""
    tracks = _reach(200)
    tracks["E"][100:130] += [0.4, 0.0, 0.0]
    tracks["E"][130:] += [0.8, 0.0, 0.0]
    result = _clean(tracks)
    assert not result.interpolated.any()
    assert (result.span, result.long_gaps) == ((0, 199), ((100, 129), (130, 199)))


def test_the_longest_block_is_never_a_glitch() -> None:
    """Share 0.5: T pose 25 frames, still arm 45, T pose 30: the 45 are the recording."""
    tracks = _reach(100, distance_m=0.0)
    for key, p in T_POSE.items():
        tracks[key][:25] = p
        tracks[key][70:] = p
    result = _clean(tracks, max_rest_pose_share=0.5)
    assert not result.interpolated.any()
    assert (result.span, result.n_leading, result.n_trailing) == ((25, 69), 25, 30)


def test_a_jump_in_a_track_outside_jump_keys_is_ignored() -> None:
    tracks = _reach(120)
    tracks["F"] = tracks["W"].copy()
    tracks["F"][50] += [0.0, 0.0, 0.4]
    assert _clean(tracks, jump_keys=["S", "E", "W"]).interpolated.sum() == 0
    assert np.flatnonzero(_clean(tracks).interpolated).tolist() == [50]


# --- rotations ----------------------------------------------------------------------------

def _rot_z(angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about z by ``angle`` (rad), by hand."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((angle.size, 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1], out[:, 2, 2] = c, -s, s, c, 1.0
    return out


def test_rotations_of_invalid_frames_are_slerped_about_z() -> None:
    """Rz(θ_i), θ linear in i: slerp between Rz(θ_a) and Rz(θ_b) is Rz at the linear angle."""
    n = 40
    theta = np.linspace(0.0, np.pi / 2, n)
    rot = _rot_z(theta)
    rot[10:13] = np.nan    # frames 10-12 lost
    rot[0] = np.nan        # first frame lost: held
    tracks = _reach(n)
    result = _clean(tracks, rotation=rot)
    np.testing.assert_array_equal(np.flatnonzero(result.interpolated), [0, 10, 11, 12])
    assert result.rotation is not None
    np.testing.assert_allclose(result.rotation[10:13], _rot_z(theta[10:13]), atol=1e-12)
    np.testing.assert_allclose(result.rotation[0], _rot_z(theta[1:2])[0], atol=1e-15)
    np.testing.assert_array_equal(result.rotation[13:], rot[13:])


def test_rotations_match_scipy_slerp_and_a_teleport_frame_is_slerped_too() -> None:
    n = 60
    keys = Rotation.random(n, random_state=7)
    rot = keys.as_matrix()
    rot[20:25] = np.nan
    tracks = _reach(n)
    tracks["W"][40] += [0.0, 0.5, 0.0]  # position teleport: its rotation is filled as well
    result = _clean(tracks, rotation=rot)
    assert result.rotation is not None
    ok = [19, 25]
    expected = Slerp(ok, keys[ok])(np.arange(20, 25)).as_matrix()
    np.testing.assert_allclose(result.rotation[20:25], expected, atol=1e-12)
    expected40 = Slerp([39, 41], keys[[39, 41]])([40]).as_matrix()
    np.testing.assert_allclose(result.rotation[40:41], expected40, atol=1e-12)


# --- property: junk frames come back within the interpolation error -----------------------

JUNK = st.sampled_from(["nan", "inf", "huge", "float32max", "teleport"])


@st.composite
def _junk_runs(draw: st.DrawFn, n: int) -> list[tuple[int, list[str]]]:
    """1–3 runs of 1..G junk frames, none at the ends, > G valid frames between runs."""
    runs: list[tuple[int, list[str]]] = []
    start = draw(st.integers(1, 30))
    for _ in range(draw(st.integers(1, 3))):
        length = draw(st.integers(1, G))
        if start + length > n - 2:
            break
        runs.append((start, draw(st.lists(JUNK, min_size=length, max_size=length))))
        start += length + G + 1 + draw(st.integers(0, 30))
    return runs


@settings(max_examples=60, deadline=None)
@given(amplitude=st.lists(st.floats(0.0, 0.3), min_size=9, max_size=9),
       omega=st.lists(st.floats(0.5, 2 * np.pi * 1.5), min_size=9, max_size=9),
       phase=st.lists(st.floats(0.0, 2 * np.pi), min_size=9, max_size=9),
       runs=_junk_runs(240), seed=st.integers(0, 2**16))
def test_junk_frames_come_back_within_the_interpolation_error(amplitude, omega, phase, runs,
                                                              seed) -> None:
    """3 tracks × 3 coordinates p(t) = A sin(ωt + φ): |p''| ≤ Aω², speed ≤ 2.8 √3 m/s.

    Junk is non-finite, absurd, or a teleport of ≥ 2.5 m: a jump (> 15 m/s) to the valid
    frames on both sides even across the rest of its run (≤ 12 frames: 0.1 s, 1.5 m + 0.5 m
    of real motion). Between valid frames a < i < b,
    |p(t_i) − L(t_i)| ≤ (t_i − t_a)(t_b − t_i)/2 · Aω².
    """
    n = 240
    t = np.arange(n) * DT
    a, w, ph = (np.reshape(v, (3, 3)) for v in (amplitude, omega, phase))
    true = a[:, None, :] * np.sin(w[:, None, :] * t[None, :, None] + ph[:, None, :])
    true += np.array([[0.0, -0.2, 1.4], [0.0, -0.2, 1.1], [0.2, -0.2, 1.0]])[:, None, :]
    names = ("S", "E", "W")
    tracks = {k: true[j].copy() for j, k in enumerate(names)}
    rng = np.random.default_rng(seed)
    junk = np.zeros(n, dtype=bool)
    for start, kinds in runs:
        for i, kind in enumerate(kinds, start):
            key = names[rng.integers(3)]
            junk[i] = True
            if kind == "teleport":
                direction = rng.normal(size=3)
                tracks[key][i] += rng.uniform(2.5, 10.0) * direction / np.linalg.norm(direction)
            else:
                value = {"nan": np.nan, "inf": -np.inf, "huge": 1e308,
                         "float32max": 3.4e38}[kind]
                tracks[key][i, rng.integers(3)] = value
    result = _clean(tracks)
    np.testing.assert_array_equal(result.interpolated, junk)
    assert result.span == (0, n - 1) and result.long_gaps == ()
    good = np.flatnonzero(~junk)
    idx = np.arange(n)
    after = good[np.searchsorted(good, idx)]
    before = good[np.searchsorted(good, idx, side="right") - 1]
    bound = (t - t[before]) * (t[after] - t) / 2  # zero on valid frames
    for j, key in enumerate(names):
        err = np.abs(result.tracks[key] - true[j])
        assert np.all(err <= bound[:, None] * a[j] * w[j] ** 2 + 1e-12), key


# --- the shared BVH samples ---------------------------------------------------------------

BVH = SHARED_DATA / "bvh"
#: Frames excluded before the span: cmu_12_01_walk's frame 0 is a reference pose (integer
#: angles, SOURCES.md); no other sample has one.
LEADING = {"cmu/cmu_12_01_walk.bvh": 1}
BVH_FILES = sorted(str(p.relative_to(BVH)) for p in BVH.rglob("*.bvh")) if BVH.is_dir() else []


@pytest.mark.skipif(not BVH_FILES, reason=f"shared BVH samples not found at {BVH}")
@pytest.mark.parametrize("name", BVH_FILES)
def test_shared_bvh_samples(name) -> None:
    """A T-pose frame 0 is excluded, nothing else is touched in any real sample.

    Independent check of "nothing else": every other sample's S, E, W move less than
    ``max_joint_speed_mps`` between all consecutive frames (largest 7.6 m/s, bvh_test1).
    """
    try:
        arm = read_recording(BVH / name, "bvh", Config())
    except InputError as exc:
        pytest.skip(f"no right arm read: {exc.reason}")
    tracks = {"S": arm.shoulder, "E": arm.elbow, "W": arm.wrist}
    result = clean_tracks(tracks, frame_time_s=arm.frame_time_s, rotation=arm.wrist_rotation,
                          valid=getattr(arm, "valid", None),
                          max_gap_frames=INGEST.max_gap_frames,
                          max_joint_speed_mps=INGEST.max_joint_speed_mps,
                          max_abs_position_m=INGEST.max_abs_position_m,
                          max_rest_pose_share=INGEST.max_rest_pose_share)
    n_leading = LEADING.get(name, 0)
    assert (result.n_leading, result.n_trailing) == (n_leading, 0)
    assert result.span == (n_leading, arm.n_frames - 1)
    assert not result.interpolated.any() and result.long_gaps == ()
    stack = np.stack(list(tracks.values()), axis=1)[n_leading:]
    speed = np.linalg.norm(np.diff(stack, axis=0), axis=2).max(axis=1) / arm.frame_time_s
    assert np.all(np.isfinite(stack)) and np.all(speed < INGEST.max_joint_speed_mps)
    if n_leading:
        first = np.linalg.norm(stack[0] - np.stack([p[0] for p in tracks.values()]), axis=1)
        assert first.max() / arm.frame_time_s > INGEST.max_joint_speed_mps
