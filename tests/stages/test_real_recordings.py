"""End to end: the takes labs bring, through ingest and the analysis stages on a DuckDB.

docs/method.md §Data quality, §Movements of a recording, §Left arm, §Up axis. Inputs are
made here (:mod:`tests.recordings`): a small generated BVH set edited the way real takes
differ from it, and Motive bone-CSV takes of an arm turning rigidly about the shoulder
(closed-form movement windows). Expected values are closed forms, or, for the invariance
cases (mirror image, rest frame, glitch), the unmodified recording's own analysis: the
edit must not change what is measured. Tolerances are given where they are used.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import duckdb
import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from pipeline import tables
from pipeline.cli import main as hamp
from pipeline.config import Config, QualityConfig
from pipeline.model import load_model
from pipeline.stages import INGEST
from pipeline.stages.ingest import trial_id_of
from tests.recordings import (
    DT,
    Step,
    Take,
    analyse,
    chord_m,
    fingertip_at,
    fingertip_radius_m,
    generate_small_set,
    motive_bones,
    placed,
    read_take,
    sagittal_mirror,
    without_legs,
    write_manifest,
    write_motive,
)

SPEEDS = ("p_speed_mps", "phi_speed_radps", "o_speed_radps")


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> tuple[Path, pd.DataFrame, dict[str, dict]]:
    """The small generated set (5 pick-ups, 4 deliveries), its manifest and truth rows."""
    out = tmp_path_factory.mktemp("generated")
    manifest = generate_small_set(out)
    truth = json.loads((out / "ground_truth.json").read_text(encoding="utf-8"))
    return out, manifest, {t["path"]: t for t in truth["trials"]}


def _at(frame: pd.DataFrame, row: object, column: str) -> Any:
    """One cell (typed loosely: a number, a string, a list or NULL)."""
    return frame.loc[row, column]  # type: ignore[index]


def _row(frame: pd.DataFrame, key: str) -> pd.Series:
    """The row of ``key`` (a unique index value)."""
    row = frame.loc[key]
    assert isinstance(row, pd.Series)
    return row


def _rotations(frames: pd.DataFrame) -> Rotation:
    """The hand orientations O of ``arm_frames`` rows (scipy, scalar first)."""
    return Rotation.from_quat(frames[["q_w", "q_x", "q_y", "q_z"]].to_numpy(float),
                              scalar_first=True)


def _by_path(con: duckdb.DuckDBPyConnection, name: str) -> pd.DataFrame:
    """A per-trial table indexed by the trial's path."""
    df = con.execute(f'SELECT t.path, x.* FROM "{name}" x JOIN trials t USING (trial_id) '
                     "ORDER BY t.path").df()
    return df.set_index("path")


# ------------------------------------------------------------------ 1. left-handed


def test_left_handed_participant_measures_the_same_as_the_right_handed_original(
        generated, tmp_path) -> None:
    """The mirror image (left arm doing the right arm's movement mirrored about the body's
    sagittal plane), read with ``arm = left``, is mirrored back about the same plane: two
    reflections about one plane are the identity, so every arm point, Φ and speed of the
    original is found again up to rounding (1e-9), and so every derived table.

    The originals stand 0.4 m off the world origin and turned 30° about the vertical, so the
    sagittal plane is not a plane of world axes. The copies are another participant (own
    Φ_M, P_M): their ratios and R_d must equal the originals' without sharing a group.
    """
    src, manifest, _ = generated
    root = tmp_path / "raw"
    rows = []
    for r in manifest.to_dict("records"):
        take = placed(read_take(src / r["path"]), x_m=0.4, z_m=0.2, yaw_deg=30.0)
        take.write(root / "right" / r["path"])
        sagittal_mirror(take).write(root / "left" / r["path"])
        rows += [{**r, "path": f"right/{r['path']}", "arm": "right"},
                 {**r, "path": f"left/{r['path']}", "participant": f"{r['participant']}L",
                  "arm": "left"}]
    write_manifest(root, rows)
    con = analyse(root)

    trials = _by_path(con, tables.TRIALS)
    assert (trials["status"] == "ok").all(), trials[["status", "error"]]
    pairs = [(f"right/{p}", f"left/{p}") for p in manifest["path"]]
    right = [a for a, _ in pairs]
    left = [b for _, b in pairs]
    assert trials.loc[left, "arm"].eq("left").all() and trials.loc[right, "arm"].eq("right").all()
    np.testing.assert_array_equal(trials.loc[left, "up_axis"], trials.loc[right, "up_axis"])
    fwd = ["fwd_x", "fwd_y", "fwd_z"]
    np.testing.assert_allclose(trials.loc[left, fwd].to_numpy(float),
                               trials.loc[right, fwd].to_numpy(float), rtol=0, atol=1e-12)
    yaw = np.radians(30.0)
    np.testing.assert_allclose(trials.loc[right, fwd].to_numpy(float),
                               np.tile([np.sin(yaw), 0.0, np.cos(yaw)], (len(right), 1)),
                               atol=1e-6)  # Ry(30°) ẑ: the turn the originals were given

    frames = con.execute("SELECT t.path, f.* FROM arm_frames f JOIN trials t USING (trial_id) "
                         "ORDER BY t.path, f.frame").df()
    by = dict(tuple(frames.groupby("path")))
    points = [f"{p}_{a}" for p in "sewf" for a in "xyz"]
    for a, b in pairs:
        fa, fb = by[a], by[b]
        assert len(fa) == len(fb)
        for column in ("phi_rad", *SPEEDS, *points):
            np.testing.assert_allclose(fb[column].to_numpy(float), fa[column].to_numpy(float),
                                       rtol=0, atol=1e-9, err_msg=f"{b}: {column}")
        # O: R' = M R M (§Left arm) gives the hand's rotations relative to frame 0 exactly;
        # the absolute O differs by the constant hand-local M0 M_n = Ry(−2·30°) (the
        # skeleton's local mirror M0 = diag(−1, 1, 1) is not the turned plane's M_n)
        ra, rb = _rotations(fa), _rotations(fb)
        np.testing.assert_allclose((rb * rb[0].inv()).as_matrix(),
                                   (ra * ra[0].inv()).as_matrix(), rtol=0, atol=1e-9)
        np.testing.assert_allclose((ra.inv() * rb).as_matrix(),
                                   np.tile(Rotation.from_euler("y", -60, degrees=True
                                                               ).as_matrix(), (len(fa), 1, 1)),
                                   rtol=0, atol=1e-9)
        for flag in ("excluded", "interpolated", "phi_conditioned"):
            np.testing.assert_array_equal(fb[flag], fa[flag], err_msg=f"{b}: {flag}")

    mv = _by_path(con, tables.MOVEMENTS)
    assert mv["status"].eq("ok").all()
    for column in ("status", "selected_by", "phi_status"):
        np.testing.assert_array_equal(mv.loc[left, column], mv.loc[right, column])
    for column, atol in (("t0_s", 1e-6), ("T_s", 1e-6), ("T1_s", 1e-6), ("A_m", 1e-9),
                         ("delta_phi_rad", 1e-9), ("peak_speed_mps", 1e-9)):
        np.testing.assert_allclose(mv.loc[left, column].to_numpy(float),
                                   mv.loc[right, column].to_numpy(float), rtol=0, atol=atol,
                                   err_msg=column)

    hp = con.execute("SELECT t.path, h.scope, h.hamp, h.durations_s FROM hamps h "
                     "JOIN trials t USING (trial_id) ORDER BY t.path, h.scope").df()
    hp = hp.set_index(["path", "scope"])
    assert len(hp) == 3 * 2 * len(pairs)
    for a, b in pairs:
        for scope in ("whole", "1", "2"):
            assert hp.loc[(b, scope), "hamp"] == hp.loc[(a, scope), "hamp"], (b, scope)
            np.testing.assert_allclose(_at(hp, (b, scope), "durations_s"),
                                       _at(hp, (a, scope), "durations_s"), rtol=0, atol=1e-6)

    du = _by_path(con, tables.DURATIONS)
    np.testing.assert_array_equal(du.loc[left, "status"], du.loc[right, "status"])
    assert du.loc[right, "status"].eq("ok").all()
    numeric = [c for c in du.columns if du[c].dtype.kind == "f"]
    assert {"r_phi", "r_phi1", "r_phi2", "r_p", "r_o", "r_d", "phi_M_rad", "p_M_m"} <= set(numeric)
    for column in numeric:
        np.testing.assert_allclose(du.loc[left, column].to_numpy(float),
                                   du.loc[right, column].to_numpy(float), rtol=0, atol=1e-9,
                                   err_msg=column)


# ------------------------------------------------------------------ 2. rest pose in frame 0


def _with_rest_frame(take: Take) -> Take:
    """The take with a CMU-style frame 0 before it: every rotation zero (the skeleton's T
    pose), the root at its place but lying tilted and turned (Z X Y = 45°, −60°, 50°)."""
    rest = np.zeros((1, take.values.shape[1]))
    root = take.columns(take.skeleton.names[0])
    rest[0, root.start:root.start + 3] = take.values[0, root.start:root.start + 3]
    rest[0, root.start + 3:root.start + 6] = (45.0, -60.0, 50.0)
    return take.with_values(np.vstack([rest, take.values]))


def test_a_t_pose_in_frame_0_is_excluded_and_the_movement_is_the_takes(generated,
                                                                       tmp_path) -> None:
    """Frame 0 is reached from frame 1 in one jump (the wrist moves ~0.6 m in 8 ms):
    excluded from the span, its speeds NULL. The low-pass then sees exactly the take's
    frames, so every speed and the movement window equal the take's, one frame later
    (1e-9 on speeds, 1e-6 s on times: the same numbers through the same fit)."""
    src, manifest, _ = generated
    root = tmp_path / "raw"
    rows = []
    for r in manifest.head(2).to_dict("records"):  # two pick-ups
        take = read_take(src / r["path"])
        take.write(root / "take" / r["path"])
        _with_rest_frame(take).write(root / "rest" / r["path"])
        rows += [{**r, "path": f"take/{r['path']}"}, {**r, "path": f"rest/{r['path']}"}]
    write_manifest(root, rows)
    con = analyse(root)
    trials = _by_path(con, tables.TRIALS)
    assert trials["status"].eq("ok").all(), trials[["status", "error"]]
    mv = _by_path(con, tables.MOVEMENTS)
    for r in manifest.head(2).to_dict("records"):
        a, b = f"take/{r['path']}", f"rest/{r['path']}"
        assert "frame 0 is another posture (rest/T pose) reached in one jump" in \
            _at(trials, b, "notes")
        assert pd.isna(_at(trials, a, "notes")) or "rest/T pose" not in _at(trials, a, "notes")
        rest = con.execute("SELECT * FROM arm_frames WHERE trial_id = ? ORDER BY frame",
                           [trial_id_of(b)]).df()
        plain = con.execute("SELECT * FROM arm_frames WHERE trial_id = ? ORDER BY frame",
                            [trial_id_of(a)]).df()
        assert len(rest) == len(plain) + 1
        np.testing.assert_array_equal(np.flatnonzero(rest["excluded"]), [0])
        assert not rest["interpolated"].any()
        for column in SPEEDS:
            assert pd.isna(rest.loc[0, column]), column
            np.testing.assert_allclose(rest[column].to_numpy(float)[1:],
                                       plain[column].to_numpy(float), rtol=0, atol=1e-9,
                                       err_msg=column)
        assert mv.loc[a, "status"] == mv.loc[b, "status"] == "ok"
        for column in ("t0_s", "t_peak_s"):
            assert _at(mv, b, column) == pytest.approx(_at(mv, a, column) + DT, abs=1e-6)
        for column in ("T_s", "T1_s"):
            assert mv.loc[b, column] == pytest.approx(mv.loc[a, column], abs=1e-6)
        assert mv.loc[b, "A_m"] == pytest.approx(mv.loc[a, "A_m"], abs=1e-9)


# ------------------------------------------------------------------ 3. bent over at the start


def _bent_over(take: Take, share: float = 0.3, ramp_frames: int = 24) -> Take:
    """The trunk bent 90° forward at the Ab joint for the first ``share`` of the frames,
    then straightened by a cosine ramp over ``ramp_frames`` (shoulder ≲ 3 m/s: no jump)."""
    values = take.values.copy()
    n = len(values)
    k = int(share * n)
    bend = np.zeros(n)
    bend[:k] = 90.0
    x = np.arange(ramp_frames) / ramp_frames
    bend[k:k + ramp_frames] = 45.0 * (1 + np.cos(np.pi * x))
    values[:, take.columns("Ab").start + 1] = bend  # Xrotation
    return take.with_values(values)


def _z_up(take: Take) -> Take:
    """The take in a Z-up world: the root turned +90° about X (Y → Z), pelvis at z = h."""
    values = take.values.copy()
    root = take.columns(take.skeleton.names[0])
    height = values[:, root.start + 1].copy()
    values[:, root.start + 1] = 0.0
    values[:, root.start + 2] = height
    values[:, root.start + 4] = 90.0  # Xrotation
    return take.with_values(values)


def test_a_subject_bent_over_at_the_start_gets_the_up_axis_of_the_take(generated,
                                                                       tmp_path) -> None:
    """30 % of the frames with head − pelvis horizontal (forward) do not decide the up
    axis: with feet (head − feet points up in every frame) and without (head − pelvis up
    in 70 % of the frames). The Z-up copies say +z, the Y-up ones +y: the world's up as
    built, not a default."""
    src, manifest, _ = generated
    r = manifest.iloc[0].to_dict()
    take = _bent_over(read_take(src / r["path"]))
    root = tmp_path / "raw"
    variants = {"y_legs.bvh": take, "y_nolegs.bvh": without_legs(take),
                "z_legs.bvh": _z_up(take), "z_nolegs.bvh": without_legs(_z_up(take))}
    for name, t in variants.items():
        t.write(root / name)
    write_manifest(root, [{**r, "path": name, "repetition": i + 1}
                          for i, name in enumerate(variants)])
    con = analyse(root, stages=(INGEST,))
    trials = _by_path(con, tables.TRIALS)
    assert trials.loc["y_legs.bvh", "up_axis"] == trials.loc["y_nolegs.bvh", "up_axis"] == "+y"
    assert trials.loc["z_legs.bvh", "up_axis"] == trials.loc["z_nolegs.bvh", "up_axis"] == "+z"
    assert trials["status"].eq("ok").all(), trials[["status", "error"]]
    fwd = trials[["fwd_x", "fwd_y", "fwd_z"]]
    np.testing.assert_allclose(fwd.loc[["y_legs.bvh", "y_nolegs.bvh"]].to_numpy(float),
                               [[0, 0, 1], [0, 0, 1]], atol=1e-6)
    np.testing.assert_allclose(fwd.loc[["z_legs.bvh", "z_nolegs.bvh"]].to_numpy(float),
                               [[0, -1, 0], [0, -1, 0]], atol=1e-6)  # Rx(90°) ẑ = −ŷ


# ------------------------------------------------------------------ 4. solver glitches


def _glitched(take: Take, frame: int, joint: str, channel: int, token: str) -> str:
    """The take's BVH text with one value of one motion line replaced by ``token``."""
    lines = take.text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    values = lines[first + frame].split(" ")
    values[take.columns(joint).start + channel] = token
    lines[first + frame] = " ".join(values)
    return "\n".join(lines) + "\n"


#: (joint, channel, written value): a float32-max elbow angle, a root position of 1e308 m
GLITCHES = (("RFArm", 2, "3.4028235e+38"), ("Hip", 0, "1e308"))


def test_an_absurd_frame_mid_movement_is_interpolated_and_changes_nothing(generated,
                                                                          tmp_path) -> None:
    """One frame at the peak speed of two pick-ups and a delivery holds a solver glitch
    (3.4e38° elbow Yrotation, 1e308 root Xposition): invalid, filled by interpolation,
    the trial ok. A smooth 120 Hz path filled over one frame is off by ~a·Δt²/8 (< 0.1 mm),
    so each movement is the clean take's within a frame (measured: t0, T within 0.03 ms; T1
    within 3.5 ms, the peak parabola's 11 frames holding the filled one) and Fitts' law of the
    five pick-ups is unchanged (a, b within 0.1 ms, 0.1 ms/bit; measured 3e-6)."""
    src, manifest, truth = generated
    clean, dirty = tmp_path / "clean", tmp_path / "dirty"
    chosen = {}
    pickups = manifest[manifest["task"] == "pickup"]["path"].tolist()
    deliveries = manifest[manifest["task"] == "delivery"]["path"].tolist()
    for k, path in enumerate((pickups[0], pickups[2], deliveries[1])):
        row = truth[path]
        chosen[path] = round((row["t0_s"] + row["T1_s"]) / DT)  # the peak-speed frame
        take = read_take(src / path)
        joint, channel, token = GLITCHES[k % 2]
        (dirty / path).parent.mkdir(parents=True, exist_ok=True)
        (dirty / path).write_text(_glitched(take, chosen[path], joint, channel, token))
    for path in manifest["path"]:
        take = read_take(src / path)
        take.write(clean / path)
        if path not in chosen:
            take.write(dirty / path)
    for root in (clean, dirty):
        write_manifest(root, manifest.to_dict("records"))
    a, b = analyse(clean), analyse(dirty)

    trials = _by_path(b, tables.TRIALS)
    assert trials["status"].eq("ok").all(), trials[["status", "error"]]
    for path, frame in chosen.items():
        assert "1 of" in trials.loc[path, "notes"] and "frames invalid" in trials.loc[path, "notes"]
        flags = b.execute("SELECT interpolated FROM arm_frames WHERE trial_id = ? ORDER BY frame",
                          [trial_id_of(path)]).df()["interpolated"]
        np.testing.assert_array_equal(np.flatnonzero(flags), [frame])
    ma, mb = _by_path(a, tables.MOVEMENTS), _by_path(b, tables.MOVEMENTS)
    assert mb["status"].eq("ok").all()
    for column in ("t0_s", "T_s", "T1_s"):
        np.testing.assert_allclose(mb[column], ma[column], rtol=0, atol=DT, err_msg=column)
    np.testing.assert_allclose(mb["A_m"], ma["A_m"], rtol=0, atol=1e-4)
    fa = a.execute("SELECT * FROM fitts WHERE task = 'pickup'").df().iloc[0]
    fb = b.execute("SELECT * FROM fitts WHERE task = 'pickup'").df().iloc[0]
    assert fa["status"] == fb["status"] == "ok" and fa["n"] == fb["n"] == 5
    assert fb["a"] == pytest.approx(fa["a"], abs=1e-4)
    assert fb["b"] == pytest.approx(fa["b"], abs=1e-4)


# ------------------------------------------------------------------ 5. Motive occlusion gaps

#: one reach: the arm turns 60° in 1 s from t = 0.5 s; 2.7 s at 120 Hz
REACH = (Step(0.5, 1.0, 60.0),)
N_REACH = 324
PICKUP = {"participant": "M01", "task": "pickup", "start_id": "0", "target_id": "1",
          "target_width_m": "0.02"}


def _assert_closed_form_reach(mv: pd.Series, step: Step) -> None:
    """The movement of a minimum-jerk step of the arm: t0, T within 2 ms (the 6 Hz
    zero-lag low-pass widens a 1 s bell by < 1 ms, measured), A = the chord 2 r_F sin(Θ/2)
    (the fingertip rests at both ends; 1e-8 m: 9 written decimals), peak speed 1.875 r_F
    Θ/T within 0.3 % (filter and gap filling move the peak by < 0.1 %, measured)."""
    assert mv["status"] == "ok"
    assert mv["t0_s"] == pytest.approx(step.t0_s, abs=2e-3)
    assert mv["T_s"] == pytest.approx(step.T_s, abs=2e-3)
    assert mv["A_m"] == pytest.approx(chord_m(step.angle_deg), abs=1e-8)
    peak = 1.875 * fingertip_radius_m() * np.radians(abs(step.angle_deg)) / step.T_s
    assert mv["peak_speed_mps"] == pytest.approx(peak, rel=3e-3)


def test_motive_occlusion_gaps_short_filled_long_makes_the_trial_suspect(tmp_path) -> None:
    """A short gap (5 frames of empty cells in the arm bones mid-reach) is interpolated and
    the trial stays ok; a long one (60 empty rows in every bone file, in the rest after the
    reach: more than max_gap_frames 12) makes it suspect, with the reason in trials.error,
    and out of ``movements`` unless ``[quality] include_suspect``."""
    root = tmp_path / "raw"
    bones = motive_bones(REACH, N_REACH)
    write_motive(root / "m" / "clean", bones)
    write_motive(root / "m" / "short", bones, empty_cells=dict.fromkeys(("RFArm", "RHand"),
                                                                        range(100, 105)))
    write_motive(root / "m" / "long", bones, blank_rows=range(200, 260))
    write_manifest(root, [{**PICKUP, "path": f"m/{name}", "repetition": i + 1}
                          for i, name in enumerate(("clean", "short", "long"))])
    con = analyse(root)
    trials = _by_path(con, tables.TRIALS)
    assert trials.loc[["m/clean", "m/short"], "status"].eq("ok").all()
    assert trials.loc["m/long", "status"] == "suspect"
    assert "long_gaps 1 outside <= 0" in _at(trials, "m/long", "error")
    assert "frames 200-259: 60 invalid frames in a row" in _at(trials, "m/long", "notes")
    quality = con.execute('SELECT t.path, q."check", q.passed FROM trial_quality q '
                          "JOIN trials t USING (trial_id)").df()
    failed = quality[~quality["passed"]]
    assert set(failed.loc[failed["path"] == "m/long", "check"]) == {"long_gaps",
                                                                   "interpolated_share"}
    assert failed[failed["path"] != "m/long"].empty
    frames = con.execute("SELECT interpolated FROM arm_frames WHERE trial_id = ? ORDER BY frame",
                         [trial_id_of("m/short")]).df()
    np.testing.assert_array_equal(np.flatnonzero(frames["interpolated"]), np.arange(100, 105))

    mv = _by_path(con, tables.MOVEMENTS)
    assert sorted(mv.index) == ["m/clean", "m/short"]  # the suspect trial is left out
    for path in mv.index:
        _assert_closed_form_reach(_row(mv, path), REACH[0])

    con = analyse(root, Config(quality=QualityConfig(include_suspect=True)), con=con)
    assert _by_path(con, tables.TRIALS).loc["m/long", "status"] == "suspect"
    mv = _by_path(con, tables.MOVEMENTS)
    assert sorted(mv.index) == ["m/clean", "m/long", "m/short"]
    _assert_closed_form_reach(_row(mv, "m/long"), REACH[0])


# ------------------------------------------------------------------ 6. one hand tracked twice


def _hands_copied_set(root: Path) -> None:
    """Three good pick-ups (the arm turned 40°, 60°, 80°) and one whose RHand bone file is
    a copy of the LHand file (the left hand hangs 0.4 m to the left of the right shoulder)."""
    for i, angle in enumerate((40.0, 60.0, 80.0)):
        write_motive(root / "m" / f"reach{i}", motive_bones((Step(0.5, 1.0, angle),), N_REACH))
    bones = motive_bones(REACH, N_REACH)
    bones["RHand"] = bones["LHand"].copy()
    write_motive(root / "m" / "copied", bones)
    write_manifest(root, [{**PICKUP, "path": f"m/{name}", "repetition": i + 1}
                          for i, name in enumerate(("reach0", "reach1", "reach2", "copied"))])


def _assert_copied_hand_is_suspect(con: duckdb.DuckDBPyConnection) -> str:
    trials = _by_path(con, tables.TRIALS)
    assert trials.loc["m/copied", "status"] == "suspect", trials.loc["m/copied", "error"]
    quality = con.execute('SELECT q."check", q.value, q.passed FROM trial_quality q '
                          "WHERE trial_id = ?", [trial_id_of("m/copied")]).df()
    checks = quality.set_index("check")
    assert not checks.loc["hand_separation_m", "passed"]
    assert checks.loc["hand_separation_m", "value"] == pytest.approx(0.0, abs=1e-9)
    assert not checks.loc["forearm_ratio", "passed"]
    # |E − W_left| / |S − E| of the planted geometry, at rest: > 1.5
    assert _at(checks, "forearm_ratio", "value") > 1.5
    assert trials.drop(index="m/copied")["status"].eq("ok").all()
    return str(trials.loc["m/copied", "error"])


def test_a_right_hand_copied_from_the_left_is_suspect_with_the_default_config(
        tmp_path) -> None:
    root = tmp_path / "raw"
    _hands_copied_set(root)
    _assert_copied_hand_is_suspect(analyse(root, stages=(INGEST,)))


def test_a_right_hand_copied_from_the_left_is_suspect_and_hamp_run_says_so(tmp_path,
                                                                            capsys) -> None:
    """Motive exports are metres (``[ingest] unit = "m"`` declared): the copy reaches the
    quality checks, fails hand separation (0 m) and the forearm ratio, and ``hamp run``
    names it in the suspect line; the model's provenance counts it as left out."""
    root = tmp_path / "raw"
    _hands_copied_set(root)
    config = tmp_path / "metres.toml"
    config.write_text('[ingest]\nunit = "m"\n', encoding="utf-8")
    db, model_path = tmp_path / "hamp.duckdb", tmp_path / "model.json"
    assert hamp(["run", "--raw", str(root), "--db", str(db), "--model", str(model_path),
                 "--config", str(config), "--workers", "1", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    (line,) = [x for x in printed.splitlines() if "suspect" in x]
    assert line.strip().startswith("1 suspect (left out of the model unless [quality] "
                                   "include_suspect): m/copied ("), line
    with duckdb.connect(str(db), read_only=True) as con:
        error = _assert_copied_hand_is_suspect(con)
        assert con.execute("SELECT count(*) FROM movements WHERE trial_id = ?",
                           [trial_id_of("m/copied")]).fetchone() == (0,)
    assert "hand_separation_m" in error and "forearm_ratio" in error
    provenance = load_model(model_path)["provenance"]
    assert (provenance["n_trials"], provenance["n_skipped"]) == (3, 1)
    assert provenance["skipped_reasons"] == {error: 1}


# ------------------------------------------------------------------ 7. two movements


#: idle, a reach (60° in 0.8 s), idle, a slower withdrawal (back in 1.2 s), idle: 4 s
TWO = (Step(0.5, 0.8, 60.0), Step(2.3, 1.2, -60.0))


def test_a_search_window_around_the_second_movement_analyses_it(tmp_path) -> None:
    """Both movements are found (``submovements``); without a window ``[movement] select =
    fastest`` takes the reach (peak 1.875 r_F Θ / 0.8 s against / 1.2 s), with the
    manifest's window 2.0–4.0 s the withdrawal is the only candidate and is analysed:
    its closed-form window, amplitude and end points (F at θ = 60° → F at θ = 0)."""
    root = tmp_path / "raw"
    bones = motive_bones(TWO, 480)
    write_motive(root / "m" / "all", bones)
    write_motive(root / "m" / "window", bones)
    write_manifest(root, [{**PICKUP, "path": "m/all", "repetition": 1},
                          {**PICKUP, "path": "m/window", "repetition": 2, "t_start_s": 2.0,
                           "t_end_s": 4.0}])
    con = analyse(root)
    mv = _by_path(con, tables.MOVEMENTS)
    sub = con.execute("SELECT t.path, s.* FROM submovements s JOIN trials t USING (trial_id) "
                      "ORDER BY t.path, s.seq").df()
    for path in ("m/all", "m/window"):
        rows = sub[sub["path"] == path]
        assert rows["seq"].tolist() == [0, 1] and rows["status"].eq("ok").all()
        for (_, row), step in zip(rows.iterrows(), TWO, strict=True):
            assert row["t0_s"] == pytest.approx(step.t0_s, abs=2e-3)
            assert row["T_s"] == pytest.approx(step.T_s, abs=2e-3)
            assert row["A_m"] == pytest.approx(chord_m(step.angle_deg), abs=1e-8)
    everything = sub[sub["path"] == "m/all"]
    assert everything["in_window"].tolist() == [True, True]
    assert everything["selected"].tolist() == [True, False]
    assert (mv.loc["m/all", "selected_by"], mv.loc["m/all", "n_submovements"]) == ("fastest", 2)
    _assert_closed_form_reach(_row(mv, "m/all"), TWO[0])

    windowed = sub[sub["path"] == "m/window"]
    assert windowed["in_window"].tolist() == [False, True]
    assert windowed["selected"].tolist() == [False, True]
    assert (mv.loc["m/window", "selected_by"], mv.loc["m/window", "n_submovements"]) == \
        ("only", 1)
    _assert_closed_form_reach(_row(mv, "m/window"), TWO[1])
    np.testing.assert_allclose(mv.loc["m/window", ["p0_x", "p0_y", "p0_z"]].to_numpy(float),
                               fingertip_at(60.0), rtol=0, atol=1e-8)
    np.testing.assert_allclose(mv.loc["m/window", ["pf_x", "pf_y", "pf_z"]].to_numpy(float),
                               fingertip_at(0.0), rtol=0, atol=1e-8)
    assert mv.loc["m/window", "t_peak_s"] == pytest.approx(2.3 + 0.6, abs=2e-3)
