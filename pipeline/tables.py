"""Table and column names of the DuckDB store, as plain strings, from :mod:`pipeline.schema`.

``X`` is the name of table ``X`` and ``X_COLUMNS`` its column names in order; the types,
units and meanings of the columns are in :mod:`pipeline.schema`, the one place they are
stated.
"""

from __future__ import annotations

from pipeline import schema

# --- ingest ---------------------------------------------------------------------------------
TRIALS = schema.TRIALS.name
TRIALS_COLUMNS: tuple[str, ...] = schema.TRIALS.column_names
ARM_FRAMES = schema.ARM_FRAMES.name
ARM_FRAMES_COLUMNS: tuple[str, ...] = schema.ARM_FRAMES.column_names
OBJECT_FRAMES = schema.OBJECT_FRAMES.name
OBJECT_FRAMES_COLUMNS: tuple[str, ...] = schema.OBJECT_FRAMES.column_names
TRIAL_QUALITY = schema.TRIAL_QUALITY.name
TRIAL_QUALITY_COLUMNS: tuple[str, ...] = schema.TRIAL_QUALITY.column_names

# --- bookkeeping ----------------------------------------------------------------------------
RUN_CONFIG = schema.RUN_CONFIG.name  # (key, value): the effective config as JSON, run metadata
STAGE_RUNS = schema.STAGE_RUNS.name  # (stage, input_hash, rows, duration_s, finished_at)

# --- analysis -------------------------------------------------------------------------------
MOVEMENTS = schema.MOVEMENTS.name
MOVEMENTS_COLUMNS: tuple[str, ...] = schema.MOVEMENTS.column_names
SUBMOVEMENTS = schema.SUBMOVEMENTS.name
SUBMOVEMENTS_COLUMNS: tuple[str, ...] = schema.SUBMOVEMENTS.column_names
FRAME_PRIMITIVES = schema.FRAME_PRIMITIVES.name
FRAME_PRIMITIVES_COLUMNS: tuple[str, ...] = schema.FRAME_PRIMITIVES.column_names
SEGMENTS = schema.SEGMENTS.name
SEGMENTS_COLUMNS: tuple[str, ...] = schema.SEGMENTS.column_names
ELEMENT_DURATIONS = schema.ELEMENT_DURATIONS.name
ELEMENT_DURATIONS_COLUMNS: tuple[str, ...] = schema.ELEMENT_DURATIONS.column_names
HAMPS = schema.HAMPS.name
HAMPS_COLUMNS: tuple[str, ...] = schema.HAMPS.column_names
HAMP_FREQUENCIES = schema.HAMP_FREQUENCIES.name
HAMP_FREQUENCIES_COLUMNS: tuple[str, ...] = schema.HAMP_FREQUENCIES.column_names
CONNECTION_FREQUENCIES = schema.CONNECTION_FREQUENCIES.name
CONNECTION_FREQUENCIES_COLUMNS: tuple[str, ...] = schema.CONNECTION_FREQUENCIES.column_names
MPCSI_MATRIX = schema.MPCSI_MATRIX.name
MPCSI_MATRIX_COLUMNS: tuple[str, ...] = schema.MPCSI_MATRIX.column_names
MPCSI_MEANS = schema.MPCSI_MEANS.name
MPCSI_MEANS_COLUMNS: tuple[str, ...] = schema.MPCSI_MEANS.column_names
DURATIONS = schema.DURATIONS.name
DURATIONS_COLUMNS: tuple[str, ...] = schema.DURATIONS.column_names
R_PHI_BANDS = schema.R_PHI_BANDS.name
R_PHI_BANDS_COLUMNS: tuple[str, ...] = schema.R_PHI_BANDS.column_names
R_PHI_SATURATION = schema.R_PHI_SATURATION.name  # one row per task and scope, fitted or not
R_PHI_SATURATION_COLUMNS: tuple[str, ...] = schema.R_PHI_SATURATION.column_names
FITTS = schema.FITTS.name
FITTS_COLUMNS: tuple[str, ...] = schema.FITTS.column_names
SWIVEL_MODEL = schema.SWIVEL_MODEL.name
SWIVEL_MODEL_COLUMNS: tuple[str, ...] = schema.SWIVEL_MODEL.column_names
SWIVEL_MODEL_FIT = schema.SWIVEL_MODEL_FIT.name  # one row per task: status and fit errors
SWIVEL_MODEL_FIT_COLUMNS: tuple[str, ...] = schema.SWIVEL_MODEL_FIT.column_names
