"""Table and column names of the DuckDB store: the one place they are spelt.

Units are in the column names where they are not obvious; positions are metres in the
world axes of the recording (the up axis is recorded per trial in ``trials.up_axis``).
"""

from __future__ import annotations

# --- ingest (issue 2) ---------------------------------------------------------------
TRIALS = "trials"
TRIALS_COLUMNS: tuple[str, ...] = (
    "trial_id",  # stable id: sha256 of the path relative to the dataset root, 16 hex digits
    "path",  # relative to the dataset root
    "sha256",  # of the file bytes (a changed file is re-read)
    "participant",
    "task",  # "pickup" | "delivery" | NULL (unknown: no manifest)
    "start_id",
    "target_id",
    "repetition",
    "target_width_m",
    "source_format",  # "bvh" | "motive-csv"
    "profile",  # skeleton profile name
    "unit_scale_m",  # metres per file unit
    "up_axis",  # "+y", "+z", ...
    "fwd_x", "fwd_y", "fwd_z",  # body forward, unit horizontal vector (docs/architecture.md)
    "n_frames",
    "frame_time_s",
    "status",  # "ok" | "skipped"
    "error",  # reason when skipped, else NULL
)

ARM_FRAMES = "arm_frames"
ARM_FRAMES_COLUMNS: tuple[str, ...] = (
    "trial_id",
    "frame",
    "t_s",
    "s_x", "s_y", "s_z",  # shoulder joint S (m)
    "e_x", "e_y", "e_z",  # elbow E (m)
    "w_x", "w_y", "w_z",  # wrist W (m)
    "f_x", "f_y", "f_z",  # fingertip F = P (m)
    "q_w", "q_x", "q_y", "q_z",  # hand orientation O, unit quaternion, sign-continuous
    "phi_rad",  # swivel angle, unwrapped
    "p_speed_mps",
    "phi_speed_radps",
    "o_speed_radps",
)

RUN_CONFIG = "run_config"  # (key, value): the effective config as JSON, and run metadata
STAGE_RUNS = "stage_runs"  # (stage, input_hash, rows, duration_s, finished_at)

# --- analysis (issue 4) -------------------------------------------------------------
MOVEMENTS = "movements"
MOVEMENTS_COLUMNS: tuple[str, ...] = (
    "trial_id", "status", "reason",
    "t0_s", "T_s", "t_peak_s", "T1_s", "T2_s", "A_m",
)
FRAME_PRIMITIVES = "frame_primitives"
SEGMENTS = "segments"
HAMPS = "hamps"
HAMP_FREQUENCIES = "hamp_frequencies"
CONNECTION_FREQUENCIES = "connection_frequencies"
MPCSI_MATRIX = "mpcsi_matrix"
MPCSI_MEANS = "mpcsi_means"
DURATIONS = "durations"
R_PHI_BANDS = "r_phi_bands"
FITTS = "fitts"
SWIVEL_MODEL = "swivel_model"
