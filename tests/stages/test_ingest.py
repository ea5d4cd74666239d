"""Ingest: arm-frame known answers, and run_ingest on a real DuckDB (files made here)."""

import re
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pytest

from pipeline import cli
from pipeline.config import Config, FilterConfig, IngestConfig
from pipeline.errors import InputError
from pipeline.io import recording
from pipeline.io.bvh import format_bvh, make_skeleton
from pipeline.io.manifest import RecordingEntry
from pipeline.io.recording import ArmRecording, read_recording
from pipeline.kinematics.arm_frames import arm_frame_columns, compute_arm_frames
from pipeline.stages import ingest
from pipeline.stages.ingest import run_ingest
from pipeline.tables import ARM_FRAMES, ARM_FRAMES_COLUMNS, RUN_CONFIG, TRIALS, TRIALS_COLUMNS
from tests.arm_frames_of import arm_frames_of

ROT = ("Zrotation", "Xrotation", "Yrotation")
POS = ("Xposition", "Yposition", "Zposition")
HEADER = "path,participant,task,start_id,target_id,repetition,target_width_m\n"
DT = 1 / 120


def motive_text(n_frames=40, swing_deg=40.0):
    rows = [("Hip", -1, (0, 0.9, 0), POS + ROT), ("Ab", 0, (0, 0.1, 0), ROT),
            ("Chest", 1, (0, 0.2, 0), ROT), ("Neck", 2, (0, 0.2, 0), ROT),
            ("Head", 3, (0, 0.1, 0), ROT),
            ("RShoulder", 2, (-0.05, 0.15, 0), ROT), ("RUArm", 5, (-0.12, 0, 0), ROT),
            ("RFArm", 6, (-0.30, 0, 0), ROT), ("RHand", 7, (-0.25, 0, 0), ROT),
            ("LShoulder", 2, (0.05, 0.15, 0), ROT), ("LUArm", 9, (0.12, 0, 0), ROT)]
    sk = make_skeleton(rows, {4: (0, 0.15, 0), 8: (-0.18, 0, 0), 10: (0.3, 0, 0)})
    values = np.zeros((n_frames, sk.n_channels))
    t = np.linspace(0, 1, n_frames)
    values[:, 21] = -70 + swing_deg * t
    values[:, 24] = 10 + 60 * t
    values[:, 25] = 30.0
    return format_bvh(sk, DT, values)


def make_dataset(root: Path, manifest_rows: list[str] | None) -> Path:
    (root / "p01").mkdir(parents=True, exist_ok=True)
    (root / "p01" / "a.bvh").write_text(motive_text(40))
    (root / "p01" / "b.bvh").write_text(motive_text(50, 20.0))
    (root / "p01" / "bad.bvh").write_text(motive_text(40).replace("Frames: 40", "Frames: 41"))
    if manifest_rows is not None:
        (root / "manifest.csv").write_text(HEADER + "".join(r + "\n" for r in manifest_rows))
    return root


GOOD_ROWS = ["p01/a.bvh,P01,pickup,s1,t3,1,0.02", "p01/b.bvh,P01,delivery,s2,t4,2,",
             "p01/bad.bvh,P01,pickup,s1,t3,2,0.02"]


def tables(con) -> tuple[pd.DataFrame, pd.DataFrame]:
    trials = con.execute(f"SELECT * FROM {TRIALS} ORDER BY trial_id").df()
    frames = con.execute(f"SELECT * FROM {ARM_FRAMES} ORDER BY trial_id, frame").df()
    return trials, frames


def test_arm_frames_known_answers() -> None:
    n = 200
    t = np.arange(n) * DT
    omega_phi, omega_o, v = 0.8, 1.5, 0.4
    s = np.zeros((n, 3))
    w = np.tile([0.0, 0.0, 0.5], (n, 1))  # u = +z, r_ref = -y (up = +y)
    e = np.stack([0.1 * np.sin(omega_phi * t), -0.1 * np.cos(omega_phi * t),
                  np.full(n, 0.25)], axis=1)  # Φ = ω t
    f = w + np.stack([v * t, np.zeros(n), np.full(n, 0.1)], axis=1)
    angle = omega_o * t
    rot = np.zeros((n, 3, 3))
    rot[:, 0, 0] = rot[:, 1, 1] = np.cos(angle)
    rot[:, 0, 1], rot[:, 1, 0] = -np.sin(angle), np.sin(angle)
    rot[:, 2, 2] = 1.0
    arm = ArmRecording(path="x", source_format="bvh", profile="motive", unit_scale_m=1.0,
                       up_axis="+y", forward=np.array([0, 0, 1.0]), frame_time_s=DT,
                       shoulder=s, elbow=e, wrist=w, fingertip=f, wrist_rotation=rot,
                       tip_source="end_site")
    # unfiltered: exact; 6 Hz Butterworth: ramps ring by < 1e-3 (0.1 %) inside the trial
    for config, atol in ((Config(filter=FilterConfig(kind="none")), 1e-9), (Config(), 1e-3)):
        frames = arm_frames_of(arm, config, "tid")
        assert list(frames.columns) == list(ARM_FRAMES_COLUMNS)
        inner = slice(40, -40)
        np.testing.assert_allclose(frames["phi_rad"], omega_phi * t, atol=1e-9)
        np.testing.assert_allclose(frames["phi_speed_radps"][inner], omega_phi, atol=atol)
        np.testing.assert_allclose(frames["p_speed_mps"][inner], v, atol=atol)
        np.testing.assert_allclose(frames["o_speed_radps"][inner], omega_o, atol=atol)
        q = frames[["q_w", "q_x", "q_y", "q_z"]].to_numpy()
        np.testing.assert_allclose(q[:, 0], np.cos(angle / 2), atol=1e-12)  # sign-continuous
        np.testing.assert_allclose(q[:, 3], np.sin(angle / 2), atol=1e-12)
        np.testing.assert_allclose(frames["t_s"], t, atol=1e-12)


def _slow_arm(n: int = 20, frame_time_s: float = 0.1) -> ArmRecording:
    """A still arm sampled at 10 Hz: Nyquist 5 Hz, below the default 6 Hz cutoff."""
    return ArmRecording(path="slow.bvh", source_format="bvh", profile="motive",
                        unit_scale_m=1.0, up_axis="+y", forward=np.array([0, 0, 1.0]),
                        frame_time_s=frame_time_s, shoulder=np.zeros((n, 3)),
                        elbow=np.tile([0.1, -0.2, 0.1], (n, 1)),
                        wrist=np.tile([0.3, -0.3, 0.2], (n, 1)), fingertip=np.ones((n, 3)),
                        wrist_rotation=np.tile(np.eye(3), (n, 1, 1)), tip_source="end_site")


def test_filter_cutoff_above_nyquist_is_a_value_error_then_an_input_error() -> None:
    """The kinematics refuses cutoff ≥ 1/(2 dt); the stage names the file."""
    arm = _slow_arm()
    arrays = (arm.shoulder, arm.elbow, arm.wrist, arm.fingertip, arm.wrist_rotation)
    with pytest.raises(ValueError, match=r"6 Hz is not below the Nyquist frequency 5 Hz"):
        arm_frame_columns(*arrays, frame_time_s=0.1, up=[0, 1, 0], cutoff_hz=6.0, order=4)
    with pytest.raises(ValueError, match="Nyquist"):  # exactly at Nyquist is refused too
        arm_frame_columns(*arrays, frame_time_s=0.1, up=[0, 1, 0], cutoff_hz=5.0, order=4)
    below = arm_frame_columns(*arrays, frame_time_s=0.1, up=[0, 1, 0], cutoff_hz=4.9, order=4)
    np.testing.assert_allclose(below["p_speed_mps"], 0.0, atol=1e-12)  # a still arm
    with pytest.raises(InputError, match=r"slow\.bvh: .*Nyquist"):
        ingest.recording_frames(arm, Config())
    unfiltered = ingest.recording_frames(arm, Config(filter=FilterConfig(kind="none")))
    assert unfiltered.columns["frame"].shape == (20,)  # no cutoff at all


def test_recording_below_the_filter_rate_is_skipped_with_the_reason(tmp_path) -> None:
    """A 10 Hz file under a 6 Hz cutoff: that trial is skipped, the others are read."""
    root = make_dataset(tmp_path / "raw", None)
    slow, n = re.subn(r"Frame Time: \S+", "Frame Time: 0.1", motive_text(40))
    assert n == 1
    (root / "p01" / "slow.bvh").write_text(slow)
    con = duckdb.connect()
    summary = run_ingest(root, con, Config(), workers=1, progress=False)
    assert (summary.n_read, summary.n_skipped) == (2, 2)  # bad.bvh and slow.bvh
    reason = dict(summary.skipped)["p01/slow.bvh"]
    assert reason == ("[filter] cutoff_hz 6 Hz is not below the Nyquist frequency 5 Hz of "
                      "this recording")


def test_run_with_manifest_records_every_case(tmp_path) -> None:
    rows = [*GOOD_ROWS, "p01/missing.bvh,P01,pickup,s1,t3,3,", "p01/a2.bvh,P01,throw,s1,t3,1,",
            "p01/dup.bvh,P01,pickup,s1,t3,1,", "p01/dup.bvh,P01,pickup,s1,t3,2,"]
    root = make_dataset(tmp_path / "raw", rows)
    (root / "p01" / "a2.bvh").write_text(motive_text(30))
    (root / "p01" / "dup.bvh").write_text(motive_text(30))
    con = duckdb.connect()
    summary = run_ingest(root, con, Config(), workers=1, progress=False)
    assert (summary.n_read, summary.n_skipped, summary.n_unchanged) == (2, 4, 0)
    trials, frames = tables(con)
    assert list(trials.columns) == list(TRIALS_COLUMNS)
    by_path = trials.set_index("path")
    assert by_path.loc["p01/a.bvh", "status"] == "ok"
    assert by_path.loc["p01/a.bvh", "participant"] == "P01"
    assert by_path.loc["p01/b.bvh", "task"] == "delivery"
    assert pd.isna(by_path.loc["p01/b.bvh", "target_width_m"])  # empty: the Fitts default
    assert "Frames: 41 but 40 frame lines" in by_path.loc["p01/bad.bvh", "error"]
    assert "file not found: p01/missing.bvh" in by_path.loc["p01/missing.bvh", "error"]
    assert "task must be one of pickup, delivery" in by_path.loc["p01/a2.bvh", "error"]
    assert "duplicate path 'p01/dup.bvh' on lines 7, 8" in by_path.loc["p01/dup.bvh", "error"]
    assert set(trials.loc[trials.status == "skipped", "path"]) == {
        "p01/bad.bvh", "p01/missing.bvh", "p01/a2.bvh", "p01/dup.bvh"}
    assert len(frames) == 90
    assert frames.groupby("trial_id").frame.max().sort_values().tolist() == [39, 49]
    config_json = con.execute(f"SELECT value FROM {RUN_CONFIG} WHERE key = 'config'").fetchone()
    assert '"cutoff_hz":6.0' in config_json[0]
    text = summary.format()
    assert "2 trials read" in text and "4 skipped" in text and "p01/bad.bvh" in text


def test_rerun_is_idempotent_and_changed_files_are_reread(tmp_path) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    con = duckdb.connect()
    run_ingest(root, con, Config(), workers=1, progress=False)
    before = tables(con)
    again = run_ingest(root, con, Config(), workers=1, progress=False)
    assert (again.n_read, again.n_skipped, again.n_unchanged) == (0, 0, 3)
    for a, b in zip(before, tables(con), strict=True):
        pd.testing.assert_frame_equal(a, b)
    (root / "p01" / "b.bvh").write_text(motive_text(60, 25.0))
    changed = run_ingest(root, con, Config(), workers=1, progress=False)
    assert (changed.n_read, changed.n_unchanged) == (1, 2)
    assert con.execute(f"SELECT count(*) FROM {ARM_FRAMES}").fetchone()[0] == 100
    # a config change that alters the arm tables re-reads everything
    cfg = Config(filter=FilterConfig(cutoff_hz=5.0))
    assert run_ingest(root, con, cfg, workers=1, progress=False).n_unchanged == 0


def test_crash_mid_run_then_rerun_gives_the_same_tables(tmp_path, monkeypatch) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    clean = duckdb.connect()
    run_ingest(root, clean, Config(), workers=1, progress=False)
    expected = tables(clean)

    db = tmp_path / "crash.duckdb"
    con = duckdb.connect(str(db))
    calls = {"n": 0}
    real_write = ingest.write_trials

    def crashing_write(c, rows, frames, replace, groups=None):
        calls["n"] += 1
        if calls["n"] == 2:  # die half-way through the second commit's transaction
            c.execute("BEGIN TRANSACTION")
            c.execute(f"DELETE FROM {TRIALS}")
            raise KeyboardInterrupt
        real_write(c, rows, frames, replace, groups)

    monkeypatch.setattr(ingest, "WRITE_BATCH_TRIALS", 1)  # one chunk per commit
    monkeypatch.setattr(ingest, "TRIALS_PER_FILE", 1, raising=False)
    monkeypatch.setattr("pipeline.store.TRIALS_PER_FILE", 1)  # one group per trial
    monkeypatch.setattr(ingest, "write_trials", crashing_write)
    with pytest.raises(KeyboardInterrupt):
        run_ingest(root, con, Config(), workers=1, progress=False)
    con.close()
    monkeypatch.setattr(ingest, "write_trials", real_write)
    con = duckdb.connect(str(db))
    assert con.execute(f"SELECT count(*) FROM {TRIALS}").fetchone()[0] == 1  # rolled back
    summary = run_ingest(root, con, Config(), workers=1, progress=False)
    assert summary.n_unchanged == 1
    for a, b in zip(expected, tables(con), strict=True):
        pd.testing.assert_frame_equal(a, b)


def test_process_pool_gives_the_same_tables(tmp_path) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    one, two = duckdb.connect(), duckdb.connect()
    run_ingest(root, one, Config(), workers=1, progress=False)
    run_ingest(root, two, Config(), workers=2, progress=False)
    for a, b in zip(tables(one), tables(two), strict=True):
        pd.testing.assert_frame_equal(a, b)


def test_folder_without_manifest_still_ingests(tmp_path) -> None:
    root = make_dataset(tmp_path / "raw", None)
    con = duckdb.connect()
    summary = run_ingest(root, con, Config(), workers=1, progress=False)
    assert (summary.n_read, summary.n_skipped) == (2, 1)
    assert any("no manifest.csv" in n for n in summary.notes)
    trials = con.execute(f"SELECT * FROM {TRIALS} WHERE status = 'ok'").df()
    assert trials.participant.isna().all() and trials.task.isna().all()
    assert trials.notes.str.contains("participant and task unknown").all()


def test_trials_leaving_the_dataset_are_removed(tmp_path) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    con = duckdb.connect()
    run_ingest(root, con, Config(), workers=1, progress=False)
    (root / "manifest.csv").write_text(HEADER + GOOD_ROWS[0] + "\n")
    # 2 of 3 is more than the default max_removed_share: removing them needs prune
    summary = run_ingest(root, con, Config(), workers=1, progress=False, prune=True)
    assert summary.n_removed == 2
    assert con.execute(f"SELECT count(*) FROM {TRIALS}").fetchone()[0] == 1


@pytest.mark.parametrize(("header", "message"), [
    ("path,participant,task,start_id,target_id,repetition\n", r"missing columns \['target_w"),
    (HEADER.strip() + ",colour\n", r"unknown columns \['colour'\]"),
    ("path,path,participant,task,start_id,target_id,repetition,target_width_m\n", "repeated"),
])
def test_bad_manifest_header_stops_the_run(tmp_path, header, message) -> None:
    root = make_dataset(tmp_path / "raw", None)
    (root / "manifest.csv").write_text(header + "p01/a.bvh,P01,pickup,s,t,1\n")
    with pytest.raises(InputError, match=message):
        run_ingest(root, duckdb.connect(), Config(), workers=1, progress=False)


@pytest.mark.parametrize(("row", "message"), [
    ("p01/a.bvh,P01,pickup,s,t,one,0.02", "repetition must be an integer"),
    ("p01/a.bvh,P01,pickup,s,t,1,wide", "target_width_m must be a number"),
    ("p01/a.bvh,P01,pickup,s,t,1,-0.02", "target_width_m must be > 0"),
    ("p01/a.bvh,P01,pickup", "expected 7 fields"),
])
def test_bad_manifest_values_skip_that_trial(tmp_path, row, message) -> None:
    root = make_dataset(tmp_path / "raw", [row, GOOD_ROWS[1]])
    con = duckdb.connect()
    summary = run_ingest(root, con, Config(), workers=1, progress=False)
    assert (summary.n_read, summary.n_skipped) == (1, 1)
    assert message in summary.skipped[0][1]


def test_unknown_profile_in_config(tmp_path) -> None:
    from pipeline.errors import ConfigError
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    with pytest.raises(ConfigError, match="profile"):
        run_ingest(root, duckdb.connect(), Config(ingest=IngestConfig(profile="kinect")),
                   workers=1, progress=False)


def test_hamp_ingest_command(tmp_path, capsys) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    db = tmp_path / "out" / "hamp.duckdb"
    code = cli.main(["ingest", "--raw", str(root), "--db", str(db), "--workers", "1",
                     "--no-progress"])
    assert code == 0
    assert "2 trials read" in capsys.readouterr().out
    with duckdb.connect(str(db)) as con:
        assert con.execute(f"SELECT count(*) FROM {TRIALS}").fetchone()[0] == 3


def _motive_person(folder: Path, person: str, n: int = 60) -> None:
    """Bone CSVs of a person facing +x (Z up), the right hand moving along +x at 0.3 m/s."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(n) * DT
    still = {"hip": (0, 0, 1.0), "head": (0, 0, 1.6), "RUArm": (0, -0.2, 1.4),
             "RFArm": (0.05, -0.25, 1.13), "LUArm": (0, 0.2, 1.4)}
    tracks = {b: np.tile(p, (n, 1)) for b, p in still.items()}
    tracks["RHand"] = np.stack([0.25 + 0.3 * t, np.full(n, -0.25), np.full(n, 1.13)], axis=1)
    for bone, xyz in tracks.items():
        rows = np.hstack([xyz, np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))])  # q0..q3 = x y z w
        text = "x,y,z,q0,q1,q2,q3\n" + "\n".join(",".join(f"{v:.9f}" for v in r) for r in rows)
        (folder / f"{person}_{bone}_pose_saved.csv").write_text(text + "\n")


def test_motive_csv_recordings_by_file_or_prefix(tmp_path) -> None:
    root = tmp_path / "raw"
    _motive_person(root / "h1", "giver")
    _motive_person(root / "h1", "taker")
    (root / "manifest.csv").write_text(HEADER + "h1/giver_RHand_pose_saved.csv,G1,delivery,"
                                       "a,b,1,\nh1/taker,T1,pickup,a,b,1,\n")
    con = duckdb.connect()
    summary = run_ingest(root, con, Config(), workers=1, progress=False)
    assert (summary.n_read, summary.n_skipped) == (2, 0)
    trials = con.execute(f"SELECT * FROM {TRIALS} ORDER BY path").df()
    assert trials.path.tolist() == ["h1/giver", "h1/taker"]
    assert set(trials.source_format) == {"motive-csv"} and set(trials.up_axis) == {"+z"}
    np.testing.assert_allclose(trials[["fwd_x", "fwd_y", "fwd_z"]].to_numpy(),
                               [[1, 0, 0], [1, 0, 0]], atol=1e-12)
    frames = con.execute(f"SELECT * FROM {ARM_FRAMES} WHERE frame BETWEEN 20 AND 40").df()
    # a 0.5 s ramp rings by up to 1 % through the 6 Hz zero-lag filter
    np.testing.assert_allclose(frames.p_speed_mps, 0.3, atol=3e-3)
    np.testing.assert_allclose(frames.f_x - frames.w_x, -0.08, atol=1e-12)  # hand axis -x
    # editing one bone file re-reads only that person
    _motive_person(root / "h1", "taker", n=70)
    again = run_ingest(root, con, Config(), workers=1, progress=False)
    assert (again.n_read, again.n_unchanged) == (1, 1)


def test_tables_of_an_older_layout_are_rebuilt(tmp_path) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    con = duckdb.connect()
    con.execute(f"CREATE TABLE {TRIALS} (trial_id VARCHAR, path VARCHAR, status VARCHAR)")
    con.execute(f"INSERT INTO {TRIALS} VALUES ('x', 'old.bvh', 'ok')")
    summary = run_ingest(root, con, Config(), workers=1, progress=False)
    assert summary.n_read == 2
    trials = con.execute(f"SELECT * FROM {TRIALS}").df()
    assert list(trials.columns) == list(TRIALS_COLUMNS) and "old.bvh" not in set(trials.path)


def test_frames_table_equals_compute_arm_frames(tmp_path) -> None:
    """The numpy-column write path stores exactly the DataFrame of compute_arm_frames."""
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    con = duckdb.connect()
    run_ingest(root, con, Config(), workers=1, progress=False)
    for rel in ("p01/a.bvh", "p01/b.bvh"):
        trial_id = ingest.trial_id_of(rel)
        arm = read_recording(root / rel, "bvh", Config())
        expected = arm_frames_of(arm, Config(), trial_id)
        stored = con.execute(f"SELECT * FROM {ARM_FRAMES} WHERE trial_id = ? ORDER BY frame",
                             [trial_id]).df()
        assert list(stored.columns) == list(ARM_FRAMES_COLUMNS)
        assert (stored.trial_id == trial_id).all()
        np.testing.assert_array_equal(stored.frame.to_numpy(), expected.frame.to_numpy())
        for column in ARM_FRAMES_COLUMNS[2:]:  # bit for bit (NaN where Φ is undefined)
            np.testing.assert_array_equal(stored[column].to_numpy(),
                                          expected[column].to_numpy(), err_msg=column)


def test_arm_frame_columns_are_the_dataframe_columns() -> None:
    n = 30
    t = np.arange(n) * DT
    arm = ArmRecording(path="x", source_format="bvh", profile="motive", unit_scale_m=1.0,
                       up_axis="+y", forward=np.array([0, 0, 1.0]), frame_time_s=DT,
                       shoulder=np.zeros((n, 3)),
                       elbow=np.stack([0.1 * np.sin(t), -0.1 * np.cos(t), np.full(n, 0.25)], 1),
                       wrist=np.tile([0.0, 0.0, 0.5], (n, 1)),
                       fingertip=np.tile([0.0, 0.1, 0.5], (n, 1)),
                       wrist_rotation=np.tile(np.eye(3), (n, 1, 1)), tip_source="end_site")
    columns = ingest.recording_frames(arm, Config()).columns
    swivel = Config().swivel
    frame = compute_arm_frames(arm.shoulder, arm.elbow, arm.wrist, arm.fingertip,
                               arm.wrist_rotation, frame_time_s=DT, up=[0.0, 1.0, 0.0],
                               cutoff_hz=6.0, order=4, trial_id="tid",
                               min_elbow_flexion_deg=swivel.min_elbow_flexion_deg,
                               min_sw_tilt_deg=swivel.min_sw_tilt_deg)
    assert list(columns) == list(ARM_FRAMES_COLUMNS[1:])
    assert columns["frame"].dtype == np.int32 and frame.trial_id.eq("tid").all()
    for name, values in columns.items():
        np.testing.assert_array_equal(frame[name].to_numpy(), values, err_msg=name)


def test_each_file_is_read_once_and_unchanged_files_are_not_parsed(tmp_path, monkeypatch
                                                                   ) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    reads: list[str] = []
    parses: list[str] = []
    real_read, real_parse, real_batch = Path.read_bytes, recording.parse_bvh, \
        ingest.parse_bvh_batch

    def counting_read(self: Path) -> bytes:
        reads.append(self.name)
        return real_read(self)

    def counting_parse(path, data):
        parses.append(Path(path).name)
        return real_parse(path, data)

    def counting_batch(items):  # the chunk's files, parsed together
        parses.extend(Path(path).name for path, _ in items)
        return real_batch(items)

    monkeypatch.setattr(Path, "read_bytes", counting_read)
    monkeypatch.setattr(recording, "parse_bvh", counting_parse)
    monkeypatch.setattr(ingest, "parse_bvh_batch", counting_batch)
    con = duckdb.connect()
    run_ingest(root, con, Config(), workers=1, progress=False)
    assert sorted(reads) == sorted(parses) == ["a.bvh", "b.bvh", "bad.bvh"]
    reads.clear()
    parses.clear()
    assert run_ingest(root, con, Config(), workers=1, progress=False).n_unchanged == 3
    assert sorted(reads) == ["a.bvh", "b.bvh", "bad.bvh"] and parses == []  # hashed only


def test_a_chunk_reads_its_files_in_batches_bounded_by_count_and_bytes(tmp_path, monkeypatch
                                                                      ) -> None:
    sizes = [10, 30, 5, 100, 5, 1, 1, 1]
    tasks = []
    for k, n in enumerate(sizes):
        path = tmp_path / f"{k}.bvh"
        path.write_bytes(b"x" * n)
        entry = RecordingEntry(path=path.name, participant="P", task="pickup", start_id=None,
                               target_id=None, repetition=k, target_width_m=None,
                               source_format="bvh")
        tasks.append(ingest._Task(entry, str(path), f"{k:016x}", "", None))
    monkeypatch.setattr(ingest, "PARSE_BATCH_BYTES", 35)
    monkeypatch.setattr(ingest, "PARSE_BATCH_FILES", 3)
    # by hand: 10 + 30 > 35, so 30 starts a batch; 30 + 5 = 35 fits; 100 alone (larger than
    # the bound); 5 + 1 + 1 fits, a fourth file is one too many
    assert list(ingest._parse_batches(tasks)) == [[0], [1, 2], [3], [4, 5, 6], [7]]


def test_the_tables_do_not_depend_on_the_parse_batches(tmp_path, monkeypatch) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    tables_of = {}
    for files in (16, 1):
        monkeypatch.setattr(ingest, "PARSE_BATCH_FILES", files)
        con = duckdb.connect()
        run_ingest(root, con, Config(), workers=1, progress=False)
        tables_of[files] = {t: con.execute(f'SELECT * FROM "{t}" ORDER BY ALL').fetchall()
                            for t in ("trials", "arm_frames", "trial_quality")}
    assert tables_of[1] == tables_of[16]


def test_duckdb_settings_are_restored_and_the_wal_is_not_left_behind(tmp_path) -> None:
    root = make_dataset(tmp_path / "raw", GOOD_ROWS)
    db = tmp_path / "hamp.duckdb"
    con = duckdb.connect(str(db))
    con.execute("SET threads = 3")
    con.execute("SET checkpoint_threshold = '32MB'")
    run_ingest(root, con, Config(), workers=1, progress=False)
    assert con.execute("SELECT current_setting('threads')").fetchone()[0] == 3
    assert con.execute("SELECT current_setting('checkpoint_threshold')").fetchone()[0] == \
        "30.5 MiB"
    wal = Path(str(db) + ".wal")
    assert not wal.exists() or wal.stat().st_size < 10_000  # the frames went to the file
    con.close()
    reference = duckdb.connect()
    run_ingest(root, reference, Config(), workers=1, progress=False)
    with duckdb.connect(str(db)) as reopened:
        for a, b in zip(tables(reference), tables(reopened), strict=True):
            pd.testing.assert_frame_equal(a, b)


def test_a_file_over_the_size_limit_is_not_read_into_memory(tmp_path, monkeypatch) -> None:
    """Ingest checks the size before it reads the bytes: the big file is skipped with the
    reader's reason, its bytes never read; the others go through."""
    root = make_dataset(tmp_path / "raw", None)
    big = root / "p01" / "b.bvh"
    limit = big.stat().st_size - 1  # b.bvh (50 frames) is the largest of the three
    assert all(p.stat().st_size <= limit for p in (root / "p01").glob("*.bvh") if p != big)
    monkeypatch.setattr("pipeline.io.bvh.MAX_FILE_BYTES", limit)
    read: list[str] = []
    original = Path.read_bytes

    def spy(self: Path) -> bytes:
        read.append(self.name)
        return original(self)

    monkeypatch.setattr(Path, "read_bytes", spy)
    summary = run_ingest(root, duckdb.connect(), Config(), workers=1, progress=False)
    assert "b.bvh" not in read
    assert "more than the" in dict(summary.skipped)["p01/b.bvh"]
    assert summary.n_read == 1  # a.bvh; bad.bvh is skipped for its frame count


@pytest.mark.parametrize("value", ["-1", "257", "100000000", "many"])
def test_workers_outside_its_range_is_refused_before_anything_runs(tmp_path, capsys,
                                                                   value) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["ingest", "--raw", str(tmp_path), "--db", str(tmp_path / "x.duckdb"),
                  "--workers", value])
    assert exit_info.value.code == 2
    assert "--workers" in capsys.readouterr().err
    assert not (tmp_path / "x.duckdb").exists()
