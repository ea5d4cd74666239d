"""Generated data sets: bvhio read-back against the planted truth, manifest, determinism."""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path

import bvhio
import numpy as np
import pytest
import statsmodels.api as sm
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.cli import main as hamp_main
from pipeline.domain.vocabulary import TASKS
from pipeline.errors import ConfigError
from pipeline.io.bvh import (
    BvhRecording,
    BvhSkeleton,
    end_site_positions,
    forward_kinematics,
    make_skeleton,
)
from pipeline.kinematics.swivel import swivel_angle
from pipeline.synth.dataset import generate_dataset
from pipeline.synth.generate import compute_participant, draw_task_effects
from pipeline.synth.motion import (
    cosine_bell_fraction,
    hamp_from_windows,
    minimum_jerk_fraction,
    saturating_ratio,
)
from pipeline.synth.presets import apply_overrides, heldout_params, preset
from pipeline.synth.skeleton import joint_index
from pipeline.synth.truth import MANIFEST_HEADER, TRUTH_KEYS, format_ground_truth

UP = np.array([0.0, 1.0, 0.0])
DOMINANT_SCOPES = {"pickup": ("whole", "1", "2"), "delivery": ("1", "2")}
SMALL = ["pickup.n_participants=1", "delivery.n_participants=2", "pickup.target_ids=1,20,36,73,108",
         "delivery.start_ids=1,10", "delivery.target_ids=3,13"]


def _small(*extra: str):
    return apply_overrides(preset("demo"), [*SMALL, *extra])


@pytest.fixture(scope="module")
def clean_set(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("synth_clean")
    generate_dataset(out, _small("noise_mm=0"), seed=5, preset_name="demo", workers=1)
    return out, json.loads((out / "ground_truth.json").read_text(encoding="utf-8"))


def _read_motion(path: Path) -> tuple[BvhSkeleton, np.ndarray]:
    """Hierarchy and channel values of a BVH file, via bvhio's own parser."""
    container = bvhio.readAsBvh(str(path))
    layout = [j for j, _, _ in container.Root.layout()]
    parent = {c.Name: i for i, j in enumerate(layout) for c in j.Children}
    joints = make_skeleton(
        [(j.Name, parent.get(j.Name, -1), tuple(j.Offset), tuple(j.Channels)) for j in layout],
        {i: tuple(j.EndSite) for i, j in enumerate(layout) if not j.Children})
    values = np.loadtxt(path, skiprows=sum(1 for _ in _header_lines(path)), ndmin=2)
    return joints, values


def _fingertip(joints: BvhSkeleton, values: np.ndarray) -> np.ndarray:
    """RHand End Site per frame, file units, by the package's BVH forward kinematics.

    That FK is checked against bvhio joint by joint on every shared BVH file (test_bvh).
    """
    rec = BvhRecording(path="", skeleton=joints, frame_time_s=1 / 120, values=values)
    hand = joint_index(joints, "RHand")
    pos, rot = forward_kinematics(rec, [hand])
    return end_site_positions(rec, hand, pos[:, 0], rot[:, 0])


def _header_lines(path: Path):
    with path.open(encoding="utf-8") as handle:
        for line in handle:
            yield line
            if line.startswith("Frame Time"):
                return


def _bvhio_points(path: Path) -> dict[str, np.ndarray]:
    root = bvhio.readAsHierarchy(str(path))
    joints = {j.Name: j for j, _, _ in root.layout()}
    pts: dict[str, list] = {"S": [], "E": [], "W": []}
    for frame in range(len(root.Keyframes)):
        root.loadPose(frame)
        for key, name in (("S", "RUArm"), ("E", "RFArm"), ("W", "RHand")):
            pts[key].append(np.array(joints[name].PositionWorld, dtype=np.float64))
    return {k: np.array(v) for k, v in pts.items()}


def _planted_frames(row: dict, n_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Fingertip and Φ per frame from the truth row alone (eq. 13 and eq. 11)."""
    t = np.arange(n_frames) / 120.0
    p0, pf = np.array(row["P0_m"]), np.array(row["Pf_m"])
    f = p0 + (pf - p0) * minimum_jerk_fraction((t - row["t0_s"]) / row["T_s"])[:, None]
    x = (t - row["phi_on_s"]) / (row["phi_off_s"] - row["phi_on_s"])
    phi = row["phi0_rad"] + (row["phif_rad"] - row["phi0_rad"]) * cosine_bell_fraction(x)
    return f, phi


def test_bvhio_read_back_reproduces_planted_arm_frame_by_frame(clean_set):
    out, truth = clean_set
    params = _small("noise_mm=0")
    planted = {task: compute_participant(params, task, 0, 5) for task in ("pickup", "delivery")}
    checked = 0
    for pid, task in (("P01", "pickup"), ("D01", "delivery")):
        rows = [r for r in truth["trials"] if r["participant"] == pid]  # in generation order
        for i, row in enumerate(rows):
            if row["target_id"] not in (1, 20, 108, 13):
                continue
            checked += _check_trial(out, row, planted[task], i)
    assert checked >= 3


def _check_trial(out: Path, row: dict, data, i: int) -> int:
    """Trial i of a participant: bvhio S, E, W; own FK F; both against the planted frames."""
    mask = data.frame_trial == i
    pts = _bvhio_points(out / row["path"])
    for key in ("S", "E", "W"):
        np.testing.assert_allclose(pts[key], data.frames[f"{key}_m"][mask], atol=1e-4)
    joints, values = _read_motion(out / row["path"])
    tip = _fingertip(joints, values)
    np.testing.assert_allclose(tip, data.frames["F_m"][mask], atol=1e-4)
    f_planted, phi_planted = _planted_frames(row, values.shape[0])
    np.testing.assert_allclose(tip, f_planted, atol=1e-4)  # 0.1 mm
    phi = swivel_angle(pts["S"], pts["E"], pts["W"], UP)
    np.testing.assert_allclose(np.degrees(phi - phi_planted), 0.0, atol=0.1)  # 0.1°
    return 1


def test_manifest_and_truth_agree_with_the_files(clean_set):
    out, truth = clean_set
    with (out / "manifest.csv").open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames or ()) == MANIFEST_HEADER
        manifest = list(reader)
    rows = truth["trials"]
    assert [m["path"] for m in manifest] == [r["path"] for r in rows]
    assert len(rows) == 5 + 2 * 2 * 2  # 1 × 5 pick-up targets, 2 × 2 starts × 2 targets
    for m, r in zip(manifest, rows, strict=True):
        assert (m["participant"], m["task"], int(m["target_id"])) == \
            (r["participant"], r["task"], r["target_id"])
        text = (out / m["path"]).read_text(encoding="utf-8")
        assert f"Frames: {r['n_frames']}\n" in text
        assert float(m["target_width_m"]) == r["target_width_m"] == 0.02
    bvh_files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.bvh")
                       if not p.relative_to(out).as_posix().startswith("heldout/"))
    assert bvh_files == sorted(r["path"] for r in rows)
    held = out / "heldout"
    held_files = sorted(p.relative_to(held).as_posix() for p in held.rglob("*.bvh"))
    assert held_files == sorted(r["path"] for r in truth["heldout"]["trials"])
    assert not list(out.rglob("*.tmp"))


def test_truth_ranges_and_r_d_follow_spec_section_3(clean_set):
    _out, truth = clean_set
    for pid, info in truth["participants"].items():
        rows = [r for r in truth["trials"] if r["participant"] == pid]
        phi_m = max(abs(r["phif_rad"] - r["phi0_rad"]) for r in rows)
        p_m = max(float(np.linalg.norm(np.subtract(r["Pf_m"], r["P0_m"]))) for r in rows)
        assert info["phi_M_rad"] == pytest.approx(phi_m, abs=1e-8)
        assert info["p_M_m"] == pytest.approx(p_m, abs=1e-8)
        assert set(info["segment_lengths_m"]) == {"upper_arm", "forearm", "hand"}
        for r in rows:
            dp = float(np.linalg.norm(np.subtract(r["Pf_m"], r["P0_m"])))
            assert r["r_d"] == pytest.approx((r["delta_phi_rad"] / phi_m) / (dp / p_m), abs=1e-7)
            assert r["r_d1"] == pytest.approx(
                (r["delta_phi1_rad"] / phi_m) / (r["delta_p1_m"] / p_m), abs=1e-7)
            assert r["delta_phi1_rad"] + r["delta_phi2_rad"] == pytest.approx(
                r["delta_phi_rad"], abs=1e-8)
            assert r["T1_s"] == pytest.approx(r["T2_s"]) and r["r_phi1"] <= 1.0


def test_truth_has_the_keys_outside_checks_read(clean_set):
    _out, truth = clean_set
    assert {"planted", "tasks", "participants", "trials"} <= set(truth)
    for task in ("pickup", "delivery"):
        t = truth["tasks"][task]
        assert {"a", "b"} <= set(t["fitts"])
        for scope in ("whole", "1", "2"):
            freqs = t["hamp_frequencies"][scope]
            assert sum(freqs.values()) == pytest.approx(1.0, abs=1e-6)
    need = {"path", "participant", "task", "t0_s", "T_s", "T1_s", "T2_s", "P0_m", "Pf_m",
            "phi0_rad", "phif_rad", "delta_phi1_rad", "delta_phi2_rad", "r_d", "r_d1", "r_d2",
            "r_phi", "r_phi1", "r_phi2", "r_o", "hamp_whole", "hamp_1", "hamp_2"}
    assert all(need <= set(r) for r in truth["trials"])
    assert truth["planted"]["pickup"]["fitts_a_s"] == truth["tasks"]["pickup"]["fitts"]["a"]


def _manifest(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames or ()) == MANIFEST_HEADER  # README §Input layout header
        return list(reader)


HELD_OUT = {"P90", "P91", "P92", "D90", "D91", "D92"}


def test_heldout_participants_are_listed_apart_and_readable(clean_set):
    """P90–P92 / D90–D92: in DIR/heldout/manifest.csv and ground_truth `heldout`, never in the
    main manifest or `participants`; their files read back (bvhio, own FK) as planted."""
    out, truth = clean_set
    main_manifest = _manifest(out / "manifest.csv")
    held_manifest = _manifest(out / "heldout" / "manifest.csv")
    held = truth["heldout"]
    assert held["root"] == "heldout" and held["manifest"] == "heldout/manifest.csv"
    assert set(held["participants"]) == HELD_OUT
    assert {m["participant"] for m in held_manifest} == HELD_OUT
    assert not {m["participant"] for m in main_manifest} & HELD_OUT
    assert not set(truth["participants"]) & HELD_OUT
    assert not {r["participant"] for r in truth["trials"]} & HELD_OUT
    assert not {m["path"] for m in main_manifest} & {m["path"] for m in held_manifest}
    # same fields as the main participants and trials; 3 people × 12 trials per task
    main_info = next(iter(truth["participants"].values()))
    assert all(set(info) == set(main_info) for info in held["participants"].values())
    assert [m["path"] for m in held_manifest] == [r["path"] for r in held["trials"]]
    assert all(list(r) == ["path", "participant", "task", *TRUTH_KEYS] for r in held["trials"])
    assert [r["task"] for r in held["trials"]] == ["pickup"] * 36 + ["delivery"] * 36
    assert held["n_trials"] == 72
    for pid in HELD_OUT:  # every person does the task's whole held-out design once
        rows = [r for r in held["trials"] if r["participant"] == pid]
        design = held["design"][rows[0]["task"]]
        assert sorted((r["start_id"], r["target_id"]) for r in rows) == sorted(
            (s, g) for s in design["start_ids"] for g in design["target_ids"])
    assert held["design"]["pickup"]["start_ids"] == [0]
    assert len(held["design"]["pickup"]["target_ids"]) == 12
    assert (len(held["design"]["delivery"]["start_ids"]),
            len(held["design"]["delivery"]["target_ids"])) == (3, 4)
    for m, r in zip(held_manifest, held["trials"], strict=True):
        assert (m["participant"], m["task"], int(m["start_id"]), int(m["target_id"])) == \
            (r["participant"], r["task"], r["start_id"], r["target_id"])
        assert f"Frames: {r['n_frames']}\n" in (out / "heldout" / m["path"]).read_text(
            encoding="utf-8")
    # readable: bvhio and the planted frames agree, as for the main set
    params = heldout_params(_small("noise_mm=0"))
    from pipeline.synth.dataset import heldout_effects

    checked = 0
    for task, pid, index in (("pickup", "P90", 89), ("delivery", "D90", 89),
                             ("pickup", "P92", 91), ("delivery", "D91", 90)):
        tp = getattr(_small("noise_mm=0"), task)
        data = compute_participant(params, task, index, 5, heldout_effects(tp, task, 5, index))
        assert data.participant == pid
        rows = [r for r in held["trials"] if r["participant"] == pid]
        for i in (0, len(rows) - 1):
            checked += _check_trial(out / "heldout", rows[i], data, i)
    assert checked == 8


def test_heldout_trials_follow_the_planted_laws(clean_set):
    """Same population: Fitts' law within the planted scatter, R_d and ranges per method.md."""
    _out, truth = clean_set
    held = truth["heldout"]
    for pid, info in held["participants"].items():
        rows = [r for r in held["trials"] if r["participant"] == pid]
        fitts = truth["tasks"][rows[0]["task"]]["fitts"]
        for r in rows:  # participant offset (sd 0.02 s) + trial noise (sd 0.035 s) < 0.25 s
            assert abs(r["T_s"] - fitts["a"] - fitts["b"] * r["fitts_id_bits"]) < 0.25
        assert info["phi_M_rad"] == pytest.approx(max(r["delta_phi_rad"] for r in rows))
        assert info["p_M_m"] == pytest.approx(max(r["delta_p_m"] for r in rows))


def test_heldout_leaves_the_main_set_byte_identical(tmp_path):
    """With or without the held-out participants: the same main files, byte for byte, and
    the same ground truth apart from the added `heldout` key."""
    params = _small()
    generate_dataset(tmp_path / "with", params, seed=7, preset_name="demo", workers=2)
    generate_dataset(tmp_path / "without", params, seed=7, preset_name="demo", workers=1,
                     heldout=False)
    with_, without = _digest(tmp_path / "with"), _digest(tmp_path / "without")
    assert not (tmp_path / "without" / "heldout").exists()
    main_files = {k: v for k, v in with_.items() if not k.startswith("heldout/")}
    assert main_files.keys() == without.keys()
    assert {k: v for k, v in main_files.items() if k != "ground_truth.json"} == \
        {k: v for k, v in without.items() if k != "ground_truth.json"}
    truth = json.loads((tmp_path / "with" / "ground_truth.json").read_text(encoding="utf-8"))
    assert list(truth)[-1] == "heldout"
    del truth["heldout"]
    assert format_ground_truth(truth) == (tmp_path / "without" / "ground_truth.json"
                                          ).read_text(encoding="utf-8")


def _digest(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_same_seed_gives_identical_bytes_and_another_seed_does_not(tmp_path):
    params = _small()
    for name, seed, workers in (("a", 11, 1), ("b", 11, 2), ("c", 12, 1)):
        generate_dataset(tmp_path / name, params, seed=seed, preset_name="demo", workers=workers)
    a, b, c = (_digest(tmp_path / n) for n in "abc")
    assert a == b
    assert a.keys() == c.keys() and a["manifest.csv"] == c["manifest.csv"]
    assert a["ground_truth.json"] != c["ground_truth.json"]


def test_noise_reaches_the_fingertip_at_about_the_requested_size():
    noisy = compute_participant(_small("noise_mm=0.5"), "delivery", 0, 5)
    joints = noisy.skeleton
    f_noisy = np.concatenate([_fingertip(joints, m) for m in noisy.motions])
    err_mm = 1000 * np.linalg.norm(f_noisy - noisy.frames["F_m"], axis=1)
    rms = float(np.sqrt(np.mean(err_mm**2)))
    assert 0.3 < rms < 1.0, rms  # ≈ 0.5 mm 3-D RMS


def test_fbx_centimetre_set_has_the_same_geometry(tmp_path):
    generate_dataset(tmp_path / "cm", _small("noise_mm=0", "skeleton_naming=fbx", "unit=cm"),
                     seed=5, preset_name="demo", workers=1)
    text = next((tmp_path / "cm").rglob("*.bvh")).read_text(encoding="utf-8")
    assert "JOINT RightForeArm" in text and "JOINT RFArm" not in text
    truth = json.loads((tmp_path / "cm" / "ground_truth.json").read_text(encoding="utf-8"))
    row = truth["trials"][0]
    joints, values = _read_motion(tmp_path / "cm" / row["path"])
    ends = _fingertip(joints, values) / 100.0
    f_planted, _ = _planted_frames(row, values.shape[0])
    np.testing.assert_allclose(ends, f_planted, atol=1e-4)


def test_cli_writes_a_set_and_rejects_bad_overrides(tmp_path, capsys):
    args = ["synth", "--out", str(tmp_path / "cli"), "--preset", "demo", "--seed", "2",
            "--no-progress", "--no-bvh", *[a for s in SMALL for a in ("--set", s)]]
    assert hamp_main(args) == 0
    assert (tmp_path / "cli" / "manifest.csv").exists()
    assert not list((tmp_path / "cli").rglob("*.bvh"))
    err = capsys.readouterr().err
    assert "13 trials" in err and "held-out participants" in err and "72 trials" in err
    assert (tmp_path / "cli" / "heldout" / "manifest.csv").exists()
    assert hamp_main([*args, "--set", "pickup.no_such=1"]) == 2
    assert "unknown parameter 'no_such'" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="not a float"):
        apply_overrides(preset("demo"), ["pickup.fitts_a_s=fast"])
    with pytest.raises(ConfigError, match="skeleton_naming"):
        apply_overrides(preset("demo"), ["skeleton_naming=cmu"])


def test_demo_preset_has_enough_trials_per_task():
    params = preset("demo")
    n_pickup = params.pickup.n_participants * len(params.pickup.target_ids)
    n_delivery = params.delivery.n_participants * len(params.delivery.start_ids) * len(
        params.delivery.target_ids)
    assert 300 <= n_pickup + n_delivery <= 500 and min(n_pickup, n_delivery) >= 100


@pytest.mark.slow
def test_paper_preset_has_the_papers_counts(tmp_path):
    summary = generate_dataset(tmp_path, preset("paper"), seed=1, preset_name="paper",
                               write_bvh=False)
    assert summary.n_trials == {"pickup": 3240, "delivery": 4950}
    truth = json.loads((tmp_path / "ground_truth.json").read_text(encoding="utf-8"))
    rows = truth["trials"]
    pick = [r for r in rows if r["task"] == "pickup"]
    deliv = [r for r in rows if r["task"] == "delivery"]
    assert len({r["participant"] for r in pick}) == 10
    assert len({r["target_id"] for r in pick}) == 108
    assert len({r["participant"] for r in deliv}) == 11
    assert len({(r["start_id"], r["target_id"]) for r in deliv}) == 150
    assert {r["repetition"] for r in rows} == {1, 2, 3}
    for task, scopes in DOMINANT_SCOPES.items():  # the dominant HAMP keeps at least half
        for scope in scopes:
            freqs = truth["tasks"][task]["hamp_frequencies"][scope]
            assert max(freqs.values()) >= 0.5, (task, scope, freqs)
    phase2 = truth["tasks"]["pickup"]["hamp_frequencies"]["2"]
    assert len(phase2) >= 5 and phase2["ΦPO-PO"] < 0.9, phase2


def test_planted_laws_are_recoverable_from_the_truth_rows():
    """Fitts (eq. 8) by least squares and the R_Φ1 relation residuals give the planted values."""
    exact = apply_overrides(preset("demo"),
                            ["pickup.duration_sd_s=0", "pickup.participant_a_sd_s=0"])
    d0 = compute_participant(exact, "pickup", 0, 3)
    np.testing.assert_allclose(d0.trials["T_s"], exact.pickup.fitts_a_s
                               + exact.pickup.fitts_b_s_per_bit * d0.trials["fitts_id_bits"],
                               atol=1e-12)
    params = preset("demo")
    tp = params.pickup
    effects = draw_task_effects(tp, "pickup", 3)
    data = [compute_participant(params, "pickup", i, 3, effects) for i in range(tp.n_participants)]
    ids = np.concatenate([d.trials["fitts_id_bits"] for d in data])
    fit = sm.OLS(np.concatenate([d.trials["T_s"] for d in data]), sm.add_constant(ids)).fit()
    (a, b), (se_a, se_b) = fit.params, fit.bse
    assert abs(a - tp.fitts_a_s) < 4 * se_a and abs(b - tp.fitts_b_s_per_bit) < 4 * se_b
    for i, d in enumerate(data):
        tr = d.trials
        regular = ~tr["phi_starts_with_o"] & (tr["r_phi1"] < 1.0) & (tr["r_phi1"] > 0.2)
        residual = tr["r_phi1"][regular] - saturating_ratio(tr["r_d1"][regular],
                                                            *tp.r_phi1.as_tuple())
        if regular.sum() >= 10:  # unclipped trials: offset + trial noise, noise sd 0.03
            assert abs(np.median(residual) - effects.r_phi_offset[i]) < 0.05
        joint = tr["phi_starts_with_o"]
        np.testing.assert_allclose(tr["phi_on_s"][joint], tr["o_on_s"][joint], atol=1e-12)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), task=st.sampled_from(TASKS))
def test_any_seed_gives_windows_inside_the_movement_and_a_reachable_arm(seed, task):
    data = compute_participant(_small(), task, 0, seed)
    tr = data.trials
    t0, t_end, t1 = tr["t0_s"], tr["t0_s"] + tr["T_s"], tr["T1_s"]
    eps = 1e-12
    for on, off in (("phi_on_s", "phi_off_s"), ("o_on_s", "o_off_s")):
        assert np.all(tr[on] >= t0 - eps) and np.all(tr[off] <= t_end + eps)
        assert np.all(tr[off] > tr[on])
    np.testing.assert_allclose(t1, tr["T_s"] / 2, atol=eps)
    np.testing.assert_allclose(tr["r_phi1"], 1 - (tr["phi_on_s"] - t0) / t1, atol=1e-9)
    np.testing.assert_allclose(tr["r_phi2"], (tr["phi_off_s"] - t0 - t1) / tr["T2_s"], atol=1e-9)
    np.testing.assert_allclose(tr["r_o"], (tr["o_off_s"] - tr["o_on_s"]) / tr["T_s"], atol=1e-9)
    assert np.all((tr["n_frames"] - 1) / 120.0 >= t_end)  # rest after the movement
    geo = data.geometry
    reach = np.linalg.norm(data.frames["W_m"] - geo.shoulder_m, axis=1) / geo.arm_m
    assert reach.min() > 0.15 and reach.max() < 0.985
    phi_deg = np.degrees(np.r_[tr["phi0_rad"], tr["phif_rad"]])
    assert np.all((phi_deg >= -80.0) & (phi_deg <= -5.0))  # right elbow out


def _task_trials(params, task: str, seed: int) -> dict[str, np.ndarray]:
    tp = getattr(params, task)
    effects = draw_task_effects(tp, task, seed)
    data = [compute_participant(params, task, i, seed, effects).trials
            for i in range(tp.n_participants)]
    return {k: np.concatenate([d[k] for d in data]) for k in data[0]}


def _frequencies(labels: np.ndarray) -> dict[str, float]:
    names, counts = np.unique(labels, return_counts=True)
    return dict(zip(names.tolist(), (counts / counts.sum()).tolist(), strict=True))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_pickup_phase_2_has_a_planted_mix_with_a_dominant_pattern(seed):
    """Not 100 % ΦPO-PO in pick-up phase 2; the dominant pattern of each phase of
    both tasks, and of the whole pick-up movement, keeps at least half (demo, 3 seeds;
    the whole delivery movement is a mix of the phases' patterns, ≈ 40 % PO-ΦPO-PO)."""
    params = preset("demo")
    for task, scopes in DOMINANT_SCOPES.items():
        tr = _task_trials(params, task, seed)
        for scope in scopes:
            freqs = _frequencies(tr[f"hamp_{scope}"])
            assert max(freqs.values()) >= 0.5, (task, scope, freqs)
    phase2 = _frequencies(_task_trials(params, "pickup", seed)["hamp_2"])
    assert 0.5 <= phase2["ΦPO-PO"] <= 0.9, phase2
    assert len(phase2) >= 4 and {"ΦPO-P", "ΦPO"} <= set(phase2), phase2
    assert sum(v for k, v in phase2.items() if k.endswith("-P")) >= 0.05, phase2


def test_less_common_patterns_follow_their_flags_and_windows():
    """o_ends_early: a late O that ends 7–12 % of T before P (R_O < 1 by more than
    min_segment_s); phi_lasts_to_end: a late-O trial whose Φ does not start with O and
    ends with P (R_Φ2 = 1); labels are those of the windows, the frames hold the windows."""
    params = preset("demo")
    tp = params.pickup
    data = [compute_participant(params, "pickup", i, 1) for i in range(tp.n_participants)]
    tr = {k: np.concatenate([d.trials[k] for d in data]) for k in data[0].trials}
    t_end = tr["t0_s"] + tr["T_s"]
    early, to_end = tr["o_ends_early"], tr["phi_lasts_to_end"]
    assert early.any() and to_end.any()
    assert not (early & ~tr["o_late"]).any()
    assert not (to_end & (~tr["o_late"] | tr["phi_starts_with_o"])).any()
    o_gap = t_end - tr["o_off_s"]
    lo, hi = tp.o_early_fraction
    assert np.all((o_gap[early] >= lo * tr["T_s"][early] - 1e-12)
                  & (o_gap[early] <= hi * tr["T_s"][early] + 1e-12))
    assert np.all(o_gap[early] > params.min_segment_s)
    assert np.all(o_gap[~early] <= tp.o_end_fraction[1] * tr["T_s"][~early] + 1e-12)
    np.testing.assert_array_equal(tr["r_phi2"][to_end], 1.0)
    np.testing.assert_allclose(tr["phi_off_s"][to_end], t_end[to_end], atol=1e-12)
    assert set(tr["hamp_2"][to_end]) <= {"ΦPO", "ΦPO-ΦP"}
    assert all(h.endswith("-P") for h in tr["hamp_2"][early & ~to_end])
    assert set(tr["hamp_2"][~early & ~to_end]) == {"ΦPO-PO"}
    for i in range(tr["t0_s"].size):  # the labels are those of the recorded windows
        windows = {"Φ": (tr["phi_on_s"][i], tr["phi_off_s"][i]), "P": (tr["t0_s"][i], t_end[i]),
                   "O": (tr["o_on_s"][i], tr["o_off_s"][i])}
        peak = tr["t0_s"][i] + tr["T1_s"][i]
        for scope, (a, b) in (("whole", (tr["t0_s"][i], t_end[i])), ("1", (tr["t0_s"][i], peak)),
                              ("2", (peak, t_end[i]))):
            assert tr[f"hamp_{scope}"][i] == hamp_from_windows(a, b, windows,
                                                               params.min_segment_s)
    d = data[int(np.argmax([x.trials["o_ends_early"].any() for x in data]))]
    j = int(np.flatnonzero(d.trials["o_ends_early"])[0])
    mask = d.frame_trial == j
    t, o = d.frames["t_s"][mask], d.frames["O_wxyz"][mask]
    after = t >= d.trials["o_off_s"][j]
    np.testing.assert_allclose(o[after], np.broadcast_to(d.trials["Of_wxyz"][j], o[after].shape),
                               atol=1e-12)  # the hand holds still before P ends
    assert (t[after] < d.trials["t0_s"][j] + d.trials["T_s"][j]).sum() >= 6


def test_pattern_probabilities_change_only_the_flagged_trials():
    """The pattern draws have their own generator: with both probabilities 0 every other
    trial is the same, and the delivery task (probabilities 0) is untouched."""
    params = preset("demo")
    plain = apply_overrides(params, ["pickup.o_early_probability=0",
                                     "pickup.phi_to_end_probability=0"])
    a, b = compute_participant(params, "pickup", 1, 4), compute_participant(plain, "pickup", 1, 4)
    flagged = a.trials["o_ends_early"] | a.trials["phi_lasts_to_end"]
    assert flagged.any() and not (b.trials["o_ends_early"] | b.trials["phi_lasts_to_end"]).any()
    for key in ("T_s", "t0_s", "phi0_rad", "phif_rad", "r_d", "r_phi1", "r_phi2", "o_off_s",
                "hamp_whole", "hamp_1", "hamp_2"):
        np.testing.assert_array_equal(a.trials[key][~flagged], b.trials[key][~flagged])
    assert not np.array_equal(a.trials["o_off_s"], b.trials["o_off_s"])
    for i in np.flatnonzero(~flagged):
        np.testing.assert_array_equal(a.motions[i], b.motions[i])
    assert params.delivery.o_early_probability == params.delivery.phi_to_end_probability == 0
