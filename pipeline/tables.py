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
    "tip_source",  # how F was found: "end_site" | "finger_chain" | "finger_joint" |
    #                "hand_length" (Motive CSV) | "wrist" (no fingertip: F = W)
    "notes",  # warnings that did not stop the trial ("; "-joined), else NULL
    "ingest_hash",  # sha256 of file hash + manifest row + ingest config: unchanged -> skip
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
    "trial_id", "participant", "task", "target_width_m",
    "status",  # "ok" | "too_few_frames" | "no_movement" | "no_peak" | "incomplete"
    "reason",  # why, when status != "ok"
    "window_method",  # "fit" (minimum-jerk least squares) | "corrected" (threshold, analytic)
    "peak_speed_mps",
    "t0_s", "T_s", "t_peak_s", "T1_s", "T2_s", "A_m",
    "p0_x", "p0_y", "p0_z", "p1_x", "p1_y", "p1_z", "pf_x", "pf_y", "pf_z",  # P(t0, t_peak, t0+T)
    "phi0_rad", "phi1_rad", "phif_rad",  # Φ at t0, t0 + T1, t0 + T
    "delta_phi_rad", "delta_phi1_rad", "delta_phi2_rad",
    "delta_p_m", "delta_p1_m", "delta_p2_m",
)
FRAME_PRIMITIVES = "frame_primitives"
FRAME_PRIMITIVES_COLUMNS: tuple[str, ...] = (
    "trial_id", "frame", "t_s", "phase", "phi_active", "p_active", "o_active",
    "primitive",  # raw per-frame type ("ΦPO" ...), NULL when no element is active
)
SEGMENTS = "segments"
SEGMENTS_COLUMNS: tuple[str, ...] = (
    "trial_id", "scope", "seq", "primitive", "t_start_s", "t_end_s", "duration_s",
)
ELEMENT_DURATIONS = "element_durations"
ELEMENT_DURATIONS_COLUMNS: tuple[str, ...] = (
    "trial_id", "T_phi_s", "T_p_s", "T_o_s",
    "T_phi1_s", "T_phi2_s", "T_p1_s", "T_p2_s", "T_o1_s", "T_o2_s",
    "phi_onset_s", "phi_offset_s",  # first Φ onset, last Φ offset, relative to t0
)
HAMPS = "hamps"
HAMPS_COLUMNS: tuple[str, ...] = (
    "trial_id", "participant", "task", "scope", "hamp", "n_primitives",
    "durations_s",  # DOUBLE[]: duration of each primitive of the HAMP, in order
    "duration_s",  # of the whole scope window
)
HAMP_FREQUENCIES = "hamp_frequencies"
HAMP_FREQUENCIES_COLUMNS: tuple[str, ...] = (
    "task", "scope", "hamp", "count", "frequency", "rank", "n_distinct", "n_trials",
)
CONNECTION_FREQUENCIES = "connection_frequencies"
CONNECTION_FREQUENCIES_COLUMNS: tuple[str, ...] = ("task", "scope", "connection", "frequency")
MPCSI_MATRIX = "mpcsi_matrix"
MPCSI_MATRIX_COLUMNS: tuple[str, ...] = ("task", "phase", "target", "original", "value")
MPCSI_MEANS = "mpcsi_means"
MPCSI_MEANS_COLUMNS: tuple[str, ...] = (
    "task", "phase", "hamp", "frequency", "mean_mpcsi", "similarity_mean", "selected",
)
DURATIONS = "durations"
DURATIONS_COLUMNS: tuple[str, ...] = (
    "trial_id", "participant", "task", "status", "reason",
    "r_phi", "r_p", "r_o", "r_phi1", "r_phi2",
    "delta_phi_rad", "delta_phi1_rad", "delta_phi2_rad",
    "delta_p_m", "delta_p1_m", "delta_p2_m",
    "phi_M_rad", "p_M_m", "r_d", "r_d1", "r_d2",
)
R_PHI_BANDS = "r_phi_bands"
R_PHI_BANDS_COLUMNS: tuple[str, ...] = ("task", "scope", "knot", "r_d", "lo", "median", "hi")
R_PHI_SATURATION = "r_phi_saturation"  # one row per task and scope, fitted or not
R_PHI_SATURATION_COLUMNS: tuple[str, ...] = (
    "task", "scope", "status", "reason", "n",
    "saturation_r_d", "saturation_r_d_lo", "saturation_r_d_hi",  # breakpoint, 95 % bootstrap
    "saturation_r_phi", "slope", "p_value",  # plateau level, rise per unit R_d, F-test
    "n_outliers",  # trials left out of the refit (robust residual test)
)
FITTS = "fitts"
FITTS_COLUMNS: tuple[str, ...] = (
    "task", "status", "reason", "a", "b", "a_lo", "a_hi", "b_lo", "b_hi", "r2", "n", "W_m",
)
SWIVEL_MODEL = "swivel_model"
SWIVEL_MODEL_COLUMNS: tuple[str, ...] = ("task", "term", "coefficient_rad")
SWIVEL_MODEL_FIT = "swivel_model_fit"  # one row per task: status and errors of the fit
SWIVEL_MODEL_FIT_COLUMNS: tuple[str, ...] = (
    "task", "status", "reason", "n", "n_heldout", "arm_length_m",
    "rms_error_deg", "heldout_rms_error_deg",
)
