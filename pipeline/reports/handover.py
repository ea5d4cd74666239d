"""A real human–human handover through the same analysis as the trials.

The KTH handover sample (Motive bone-pose CSVs of a giver and a taker, 120 Hz, 6.7 s, and
the baton's pose) goes through the registry's ingest, movements, primitives and hamps
stages, run by :func:`pipeline.runner.run_stages` on an in-memory DuckDB, exactly as a lab's
recordings do: each person is a trial whose manifest entry names the baton as its object
(``object_path = baton``). A recording of a handover holds several movements (approach,
the exchange, withdrawal); the movements stage finds them all (``submovements``) and
analyses the one the object designates (docs/method.md §Movements of a recording): the
giver's delivery is the movement during which the baton travels with the hand, the
taker's pick-up the reach that ends at the baton. RULA is scored over the whole recording.
"""

from __future__ import annotations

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
from pipeline.kinematics.swivel import swivel_conditioning, up_vector
from pipeline.reports.figures import RULA_PANELS

ROLE_TASKS: dict[str, str] = {"giver": "delivery", "taker": "pickup"}
#: the handed-over object's pose recording in the sample (``baton_pose_saved.csv``)
OBJECT = "baton"


@dataclass(frozen=True)
class HandoverRole:
    """What the analysis found for one person of the handover."""

    role: str
    task: str
    trial: dict[str, Any]  # the trials row
    frames: pd.DataFrame  # arm_frames of the whole recording
    movement: dict[str, Any]  # the movements row: the analysed movement
    submovements: pd.DataFrame  # every movement found in the recording
    segments: pd.DataFrame
    hamps: dict[str, str]  # scope -> HAMP
    quality: pd.DataFrame  # trial_quality rows
    rula: pd.DataFrame  # per frame, whole recording, with t_s
    up: NDArray[np.float64]  # the recording's up direction (3,)

    @property
    def window_s(self) -> tuple[float, float] | None:
        """The analysed movement's [t0, t0 + T] (s), or None without one."""
        t0, duration = self.movement.get("t0_s"), self.movement.get("T_s")
        if t0 is None or duration is None or not np.isfinite([t0, duration]).all():
            return None
        return float(t0), float(t0) + float(duration)


def _rows(con: duckdb.DuckDBPyConnection, table: str, trial_id: str,
          order: str = "") -> pd.DataFrame:
    return con.execute(f'SELECT * FROM "{table}" WHERE trial_id = ?{order}', [trial_id]).df()


def analyse_handover(sample_dir: str | Path, config: Config) -> dict[str, HandoverRole]:
    """Giver and taker through ingest, movements, primitives and hamps; RULA per frame.

    Raises
    ------
    InputError
        When a role's recording is missing, or ingest skipped it (with its reason).
    """
    from pipeline.io.manifest import RecordingEntry
    from pipeline.runner import run_stages
    from pipeline.stages import INGEST, Recordings
    from pipeline.stages.hamps import STAGE as HAMPS
    from pipeline.stages.movements import STAGE as MOVEMENTS
    from pipeline.stages.primitives import STAGE as PRIMITIVES

    root = Path(sample_dir)
    for role in ROLE_TASKS:
        if not (root / f"{role}_RHand_pose_saved.csv").is_file():
            raise InputError(str(root), f"no {role}_RHand_pose_saved.csv: not a handover sample")
    entries = tuple(RecordingEntry(path=role, source_format="motive-csv", participant=role,
                                   task=task, object_path=OBJECT)
                    for role, task in ROLE_TASKS.items())
    out = {}
    with duckdb.connect() as con:
        run_stages(con, config, (INGEST, MOVEMENTS, PRIMITIVES, HAMPS),
                   recordings=Recordings(root, entries), workers=1, progress=False)
        trials = con.execute(f"SELECT * FROM {tables.TRIALS}").df()
        for role, task in ROLE_TASKS.items():
            trial = {str(k): v for k, v in
                     trials[trials["participant"].eq(role)].iloc[0].to_dict().items()}
            if trial["status"] == "skipped":
                raise InputError(str(root / role), str(trial["error"]))
            trial_id = str(trial["trial_id"])
            frames = _rows(con, tables.ARM_FRAMES, trial_id, " ORDER BY frame")
            movement = _rows(con, tables.MOVEMENTS, trial_id)
            scopes = _rows(con, tables.HAMPS, trial_id)
            motion: ArmMotion = human_motion(trial, frames)
            rula = compute_rula(motion.s, motion.e, motion.w, motion.f, motion.o_wxyz,
                                motion.trunk)
            rula.insert(0, "t_s", frames["t_s"].to_numpy(dtype=np.float64))
            out[role] = HandoverRole(
                role=role, task=task, trial=trial, frames=frames,
                movement=({str(k): v for k, v in movement.iloc[0].to_dict().items()}
                          if len(movement) else {"status": "not analysed"}),
                submovements=_rows(con, tables.SUBMOVEMENTS, trial_id, " ORDER BY seq"),
                segments=_rows(con, tables.SEGMENTS, trial_id),
                hamps={str(r["scope"]): str(r["hamp"]) for _, r in scopes.iterrows()},
                quality=_rows(con, tables.TRIAL_QUALITY, trial_id),
                rula=rula, up=up_vector(str(trial["up_axis"])))
    return out


def window_conditioning(role: HandoverRole) -> dict[str, float | None]:
    """The smallest elbow flexion and SW tilt from vertical (deg) in the analysed window.

    Φ is ill-defined for a straight arm and a vertical shoulder–wrist line
    (docs/method.md §Swivel conditioning); None without a window.
    """
    window = role.window_s
    if window is None:
        return {"elbow_flexion_min_deg": None, "sw_tilt_min_deg": None}
    f = role.frames
    inside = f[(f["t_s"] >= window[0]) & (f["t_s"] <= window[1])]
    s, e, w = (inside[[f"{p}_x", f"{p}_y", f"{p}_z"]].to_numpy(np.float64) for p in "sew")
    flexion, tilt = swivel_conditioning(s, e, w, role.up)
    return {"elbow_flexion_min_deg": float(np.nanmin(flexion)),
            "sw_tilt_min_deg": float(np.nanmin(tilt))}


def handover_summary(result: dict[str, HandoverRole]) -> dict[str, Any]:
    """JSON-able findings: every movement, the analysed one and why, phases, HAMPs, RULA."""
    summary: dict[str, Any] = {}
    for role, r in result.items():
        m = r.movement

        def num(value: Any) -> float | None:
            return None if value is None or not np.isfinite(float(value)) else float(value)

        window = r.window_s
        inside = r.rula if window is None else \
            r.rula[(r.rula["t_s"] >= window[0]) & (r.rula["t_s"] <= window[1])]
        moves = [{"seq": int(s["seq"]), "status": str(s["status"]), "t0_s": num(s["t0_s"]),
                  "T_s": num(s["T_s"]), "t_peak_s": num(s["t_peak_s"]),
                  "peak_speed_mps": num(s["peak_speed_mps"]),
                  "object_distance_m": num(s["object_distance_m"]),
                  "object_carried_m": num(s["object_carried_m"]),
                  "selected": bool(s["selected"])} for _, s in r.submovements.iterrows()]
        summary[role] = {
            "task": r.task, "trial_status": r.trial["status"],
            "status": m.get("status"),
            "reason": m.get("reason") if isinstance(m.get("reason"), str) else None,
            "selected_by": m.get("selected_by") if isinstance(m.get("selected_by"), str)
            else None,
            "movements": moves,
            **{k: num(m.get(k)) for k in ("t0_s", "T_s", "t_peak_s", "T1_s", "T2_s", "A_m",
                                          "peak_speed_mps", "phi_ill_share")},
            "phi_status": m.get("phi_status"),
            "delta_phi_deg": None if num(m.get("delta_phi_rad")) is None
            else float(np.degrees(float(m["delta_phi_rad"]))),
            "hamps": r.hamps,
            **window_conditioning(r),
            "quality_failed": [str(c) for c in
                               r.quality.loc[~r.quality["passed"].astype(bool), "check"]],
            "rula_mean_in_window": {c: float(inside[c].mean()) for c, _ in RULA_PANELS},
            "rula_max_in_window": {c: int(inside[c].max()) for c, _ in RULA_PANELS},
        }
    return summary


def plot_handover(result: dict[str, HandoverRole]) -> Figure:
    """Speeds with every movement, the analysed one, phase boundary and segments; RULA."""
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
        for _, sub in r.submovements.iterrows():
            if np.isfinite([sub["t0_s"], sub["T_s"]]).all() and not sub["selected"]:
                ax.axvspan(sub["t0_s"], sub["t0_s"] + sub["T_s"], color="0.93", zorder=-2)
        if r.window_s is not None:
            ax.axvspan(*r.window_s, color="0.8", zorder=-1,
                       label=f"analysed movement ({r.movement.get('selected_by')})")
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
        if r.window_s is not None:
            ax2.axvspan(*r.window_s, color="0.8", zorder=-1)
        ax2.set_xlabel("t (s)")
        ax2.set_ylabel("RULA score")
        ax2.legend(fontsize=7, ncol=2)
    fig.suptitle("Real handover (KTH sample): every movement found (light grey) and the one "
                 "analysed (grey) of each person")
    return fig
