"""A real human–human handover through the same analysis as the trials.

The KTH handover sample (Motive bone-pose CSVs of a giver and a taker, 120 Hz, 6.7 s) goes
through the registry's ingest stage, run by :func:`pipeline.runner.run_stages` on an
in-memory DuckDB, into the same ``trials`` and ``arm_frames`` rows as any trial. A recording
of a handover holds more than one reach (approach, the exchange, withdrawal), so the reach
is found first (:func:`find_reach`): the frames around the highest fingertip speed that stay
above ``reach_fraction`` of it, widened on each side to the slowest frame within
``margin_s``. That crop then goes through the registry's movements, primitives and hamps
stages, by the same runner on a second in-memory DuckDB — movement window (minimum-jerk
fit, phases at peak speed; its onset threshold is ``reach_fraction``, as the hand of a
handover never comes to rest), per-frame primitives, segments and HAMPs — and RULA is
scored over the whole recording. The giver's reach carries the object to the
exchange (a delivery), the taker's reaches for it (a pick-up).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import duckdb
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from numpy.typing import NDArray

from pipeline import tables
from pipeline.config import Config
from pipeline.domain.vocabulary import PHASES
from pipeline.errors import InputError
from pipeline.evaluation.data import human_motion
from pipeline.evaluation.rula import compute_rula
from pipeline.kinematics.arm_motion import ArmMotion
from pipeline.kinematics.swivel import up_vector
from pipeline.reports.figures import RULA_PANELS

ROLE_TASKS: dict[str, str] = {"giver": "delivery", "taker": "pickup"}
REACH_FRACTION = 0.2
MARGIN_S = 0.5


def find_reach(t_s: NDArray[np.float64], speed: NDArray[np.float64],
               reach_fraction: float = REACH_FRACTION, margin_s: float = MARGIN_S
               ) -> tuple[float, float]:
    """The main reach of a recording: (start, end) times in s around the peak speed.

    Parameters
    ----------
    t_s, speed
        Time (N,) and fingertip speed (N,) (m/s).
    reach_fraction
        The reach is the run of frames around the peak whose speed is at least this
        fraction of the peak ...
    margin_s
        ... widened on each side to the slowest frame within this time.
    """
    peak = int(np.nanargmax(speed))
    below = speed < reach_fraction * speed[peak]
    before = np.flatnonzero(below[:peak])
    after = np.flatnonzero(below[peak:])
    first = int(before[-1]) if before.size else 0
    last = peak + int(after[0]) if after.size else len(t_s) - 1
    lo = np.flatnonzero(t_s >= t_s[first] - margin_s)[0]
    hi = np.flatnonzero(t_s <= t_s[last] + margin_s)[-1]
    start = int(lo + np.argmin(speed[lo:first + 1]))
    end = int(last + np.argmin(speed[last:hi + 1]))
    return float(t_s[start]), float(t_s[end])


@dataclass(frozen=True)
class HandoverRole:
    """What the analysis found for one person of the handover."""

    role: str
    task: str
    frames: pd.DataFrame  # arm_frames of the whole recording
    reach_s: tuple[float, float]
    movement: dict[str, Any]  # the movements row of the reach
    segments: pd.DataFrame
    hamps: dict[str, str]  # scope -> HAMP
    rula: pd.DataFrame  # per frame, whole recording, with t_s
    up: NDArray[np.float64]  # the recording's up direction (3,)


def read_handover(sample_dir: str | Path, config: Config
                  ) -> dict[str, tuple[dict[str, Any], pd.DataFrame]]:
    """``trials`` row and ``arm_frames`` of the giver and the taker (the ingest stage).

    Raises
    ------
    InputError
        When a role's recording is missing or ingest skipped it (with its reason).
    """
    from pipeline.io.manifest import RecordingEntry
    from pipeline.runner import run_stages
    from pipeline.stages import INGEST, Recordings

    root = Path(sample_dir)
    for role in ROLE_TASKS:
        if not (root / f"{role}_RHand_pose_saved.csv").is_file():
            raise InputError(str(root), f"no {role}_RHand_pose_saved.csv: not a handover sample")
    entries = tuple(RecordingEntry(path=role, source_format="motive-csv", participant=role,
                                   task=task) for role, task in ROLE_TASKS.items())
    with duckdb.connect() as con:
        run_stages(con, config, (INGEST,), recordings=Recordings(root, entries), workers=1,
                   progress=False)
        trials = con.execute(f"SELECT * FROM {tables.TRIALS}").df()
        out = {}
        for role in ROLE_TASKS:
            trial = {str(k): v for k, v in
                     trials[trials["participant"].eq(role)].iloc[0].to_dict().items()}
            if trial["status"] != "ok":
                raise InputError(str(root / role), str(trial["error"]))
            frames = con.execute(f"SELECT * FROM {tables.ARM_FRAMES} WHERE trial_id = ? "
                                 "ORDER BY frame", [trial["trial_id"]]).df()
            out[role] = (trial, frames)
    return out


def _crop_to_reach(recordings: dict[str, tuple[dict[str, Any], pd.DataFrame]],
                   reach_fraction: float) -> tuple[pd.DataFrame, pd.DataFrame,
                                                   dict[str, tuple[float, float]]]:
    """``trials`` rows, the ``arm_frames`` inside each role's reach, and the reaches (s)."""
    trials, crops, reaches = [], [], {}
    for role, (trial, frames) in recordings.items():
        t = frames["t_s"].to_numpy(dtype=np.float64)
        reaches[role] = find_reach(t, frames["p_speed_mps"].to_numpy(dtype=np.float64),
                                   reach_fraction)
        crops.append(frames[(t >= reaches[role][0]) & (t <= reaches[role][1])])
        trials.append({c: trial.get(c) for c in tables.TRIALS_COLUMNS})
    return (pd.DataFrame(trials, columns=list(tables.TRIALS_COLUMNS)),
            pd.concat(crops, ignore_index=True), reaches)


def _analyse_reaches(trials: pd.DataFrame, frames: pd.DataFrame, config: Config
                     ) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """``movements``, ``segments``, ``hamps`` of the cropped reaches, by the runner.

    The reaches are the ``trials`` and ``arm_frames`` of an in-memory DuckDB (written as
    the schema types them) on which the registry's movements, primitives and hamps stages
    run.
    """
    from pipeline.runner import run_stages
    from pipeline.stages.hamps import STAGE as HAMPS
    from pipeline.stages.movements import STAGE as MOVEMENTS
    from pipeline.stages.primitives import STAGE as PRIMITIVES
    from pipeline.store import write_tables

    with duckdb.connect() as con:
        write_tables(con, {tables.TRIALS: trials, tables.ARM_FRAMES: frames})
        run_stages(con, config, (MOVEMENTS, PRIMITIVES, HAMPS))
        movements, segments, hamps = (con.execute(f"SELECT * FROM {name}").df()
                                      for name in (tables.MOVEMENTS, tables.SEGMENTS,
                                                   tables.HAMPS))
    return movements, segments, hamps


def compute_handover(recordings: dict[str, tuple[dict[str, Any], pd.DataFrame]],
                     config: Config, reach_fraction: float = REACH_FRACTION
                     ) -> dict[str, HandoverRole]:
    """Reach, movement window, primitives, HAMP per phase and RULA of each person.

    The movement stage runs on the reach with ``onset_fraction = reach_fraction``: in a
    handover the hand never comes to rest between sub-movements, and the stage's
    minimum-jerk fit corrects its window for whatever threshold fraction it starts from.
    """
    run_config = dataclasses.replace(config, movement=dataclasses.replace(
        config.movement, onset_fraction=reach_fraction))
    trials, crops, reaches = _crop_to_reach(recordings, reach_fraction)
    movements, segments, hamps = _analyse_reaches(trials, crops, run_config)
    out = {}
    for role, (trial, frames) in recordings.items():
        trial_id = trial["trial_id"]
        movement = movements[movements["trial_id"].eq(trial_id)]
        scopes = hamps[hamps["trial_id"].eq(trial_id)]
        motion: ArmMotion = human_motion(trial, frames)
        rula = compute_rula(motion.s, motion.e, motion.w, motion.f, motion.o_wxyz,
                            motion.trunk)
        rula.insert(0, "t_s", frames["t_s"].to_numpy(dtype=np.float64))
        out[role] = HandoverRole(
            role=role, task=str(trial["task"]), frames=frames, reach_s=reaches[role],
            movement={str(k): v for k, v in movement.iloc[0].to_dict().items()},
            segments=segments[segments["trial_id"].eq(trial_id)].reset_index(drop=True),
            hamps={str(r["scope"]): str(r["hamp"]) for _, r in scopes.iterrows()},
            rula=rula, up=up_vector(str(trial["up_axis"])))
    return out


def swivel_conditioning(frames: pd.DataFrame, up: NDArray[np.float64]) -> dict[str, float]:
    """How well Φ is defined over frames: the smallest elbow flexion and SW tilt (deg).

    Φ is undefined for a straight arm and for a vertical shoulder–wrist line, and
    changes fast near either; values under ~20° make ΔΦ of those frames unreliable.
    """
    s = frames[["s_x", "s_y", "s_z"]].to_numpy(dtype=np.float64)
    e = frames[["e_x", "e_y", "e_z"]].to_numpy(dtype=np.float64)
    w = frames[["w_x", "w_y", "w_z"]].to_numpy(dtype=np.float64)
    up_ = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    upper, fore, sw = e - s, w - e, w - s
    elbow = np.arctan2(np.linalg.norm(np.cross(upper, fore), axis=1), np.sum(upper * fore, 1))
    vertical = np.abs(sw @ up_) / np.linalg.norm(sw, axis=1)
    return {"elbow_flexion_min_deg": float(np.degrees(elbow.min())),
            "sw_from_vertical_min_deg": float(np.degrees(np.arccos(vertical.max())))}


def handover_summary(result: dict[str, HandoverRole]) -> dict[str, Any]:
    """JSON-able findings: reach, movement window, phases, HAMPs, mean RULA in the reach."""
    summary: dict[str, Any] = {}
    for role, r in result.items():
        m = r.movement
        inside = r.rula[(r.rula["t_s"] >= r.reach_s[0]) & (r.rula["t_s"] <= r.reach_s[1])]

        def num(key: str, row: dict[str, Any] = m) -> float | None:
            value = row.get(key)
            return None if value is None or not np.isfinite(float(value)) else float(value)

        in_reach = ((r.frames["t_s"] >= r.reach_s[0]) & (r.frames["t_s"] <= r.reach_s[1])
                    ).to_numpy()
        conditioning = swivel_conditioning(r.frames[in_reach], r.up)
        summary[role] = {
            "task": r.task, "reach_s": list(r.reach_s), "status": m.get("status"),
            "reason": m.get("reason") if isinstance(m.get("reason"), str) else None,
            "t0_s": num("t0_s"), "T_s": num("T_s"), "t_peak_s": num("t_peak_s"),
            "T1_s": num("T1_s"), "T2_s": num("T2_s"), "A_m": num("A_m"),
            "peak_speed_mps": float(r.frames["p_speed_mps"].max()),
            "delta_phi_deg": None if num("delta_phi_rad") is None
            else float(np.degrees(float(m["delta_phi_rad"]))),
            "hamps": r.hamps,
            **conditioning,
            "rula_mean_in_reach": {c: float(inside[c].mean()) for c, _ in RULA_PANELS},
            "rula_max_in_reach": {c: int(inside[c].max()) for c, _ in RULA_PANELS},
        }
    return summary


def plot_handover(result: dict[str, HandoverRole]) -> Figure:
    """Speeds with the reach, movement window, phase boundary and primitive segments; RULA."""
    fig = Figure(figsize=(12, 7.5), layout="constrained")
    axes = fig.subplots(2, len(result), sharex=True, squeeze=False)
    palette = ["#fdd49e", "#c7e9c0", "#c6dbef", "#dadaeb", "#fcbba1", "#d9d9d9", "#fff7bc"]
    for col, (role, r) in enumerate(result.items()):
        ax = axes[0, col]
        f = r.frames
        ax.plot(f["t_s"], f["p_speed_mps"], color="black", label="|dP/dt| (m/s)")
        ax.plot(f["t_s"], np.minimum(f["phi_speed_radps"], 5.0), color="tab:blue", lw=0.8,
                label="|dΦ/dt| (rad/s, clipped at 5)")
        ax.plot(f["t_s"], f["o_speed_radps"] / 5.0, color="tab:green", lw=0.8,
                label="|ω| hand / 5 (rad/s)")
        segs = r.segments[r.segments["scope"].astype(str).isin(PHASES)]
        kinds = sorted(segs["primitive"].unique().tolist())
        colours = dict(zip(kinds, palette, strict=False))
        for kind in kinds:
            spans = segs[segs["primitive"] == kind]
            ax.broken_barh(list(zip(spans["t_start_s"], spans["duration_s"], strict=True)),
                           (0, ax.get_ylim()[1]), color=colours[kind], alpha=0.8, label=kind,
                           zorder=0)
        ax.axvspan(*r.reach_s, color="0.85", zorder=-1, label="reach (crop)")
        t_peak = r.movement.get("t_peak_s")
        if t_peak is not None and np.isfinite(float(t_peak)):
            ax.axvline(float(t_peak), color="tab:red", ls="--", label="phase boundary")
        phases = " | ".join(f"{k}: {v}" for k, v in sorted(r.hamps.items()))
        ax.set_title(f"{role} ({r.task}) — {phases or r.movement.get('status')}", fontsize=9)
        ax.legend(fontsize=7, ncol=2)
        ax.set_ylabel("speed")
        ax2 = axes[1, col]
        for (column, label), colour in zip(RULA_PANELS, ("tab:red", "tab:orange", "tab:purple",
                                                         "black"), strict=True):
            ax2.step(r.rula["t_s"], r.rula[column], where="post", label=label, color=colour)
        ax2.axvspan(*r.reach_s, color="0.85", zorder=-1)
        ax2.set_xlabel("t (s)")
        ax2.set_ylabel("RULA score")
        ax2.legend(fontsize=7, ncol=2)
    fig.suptitle("Real handover (KTH sample): the reach of each person through the analysis")
    return fig
