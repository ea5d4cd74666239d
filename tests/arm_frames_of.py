"""Test helper: the ``arm_frames`` DataFrame of an :class:`ArmRecording` under a config."""

from __future__ import annotations

import pandas as pd

from pipeline.config import Config
from pipeline.errors import InputError
from pipeline.io.recording import ArmRecording
from pipeline.kinematics.arm_frames import compute_arm_frames
from pipeline.kinematics.swivel import up_vector


def arm_frames_of(arm: ArmRecording, config: Config | None = None, trial_id: str = ""
                  ) -> pd.DataFrame:
    """``compute_arm_frames`` of the recording's arrays with ``[filter]`` and ``[swivel]``.

    ``kind = "none"`` is no filtering (``cutoff_hz=None``); a cutoff at or above the
    Nyquist frequency is an :class:`InputError` naming the recording, as in ingest. The
    recording is taken as clean (no span, nothing interpolated).
    """
    config = config or Config()
    f, swivel = config.filter, config.swivel
    try:
        return compute_arm_frames(
            arm.shoulder, arm.elbow, arm.wrist, arm.fingertip, arm.wrist_rotation,
            frame_time_s=arm.frame_time_s, up=up_vector(arm.up_axis),
            cutoff_hz=None if f.kind == "none" else f.cutoff_hz, order=f.order,
            trial_id=trial_id, min_elbow_flexion_deg=swivel.min_elbow_flexion_deg,
            min_sw_tilt_deg=swivel.min_sw_tilt_deg)
    except ValueError as exc:
        raise InputError(arm.path, str(exc)) from exc
