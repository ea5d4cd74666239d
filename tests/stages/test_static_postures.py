"""The posture stage's static postures: the frame at or just before t0 and t0 + T."""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.stages.posture import static_postures

JOINTS = ["s_x", "s_y", "s_z", "e_x", "e_y", "e_z", "w_x", "w_y", "w_z"]
TOLERANCE_S = 1e-6  # a posture time may pass its frame's by this much (rounding)


def _picked(times: list[float], t: float) -> float:
    """The documented rule, by hand: clamp t to the recording, then the last frame time
    not after it (plus the tolerance)."""
    clamped = min(max(t, times[0]), times[-1])
    return max(s for s in times if s <= clamped + TOLERANCE_S)


trial = st.tuples(
    st.lists(st.integers(0, 400), min_size=1, max_size=25, unique=True).map(sorted),
    st.floats(-1.0, 5.0), st.floats(0.0, 5.0), st.sampled_from(["ok", "no_peak"]))


@settings(max_examples=60, deadline=None)
@given(trials=st.lists(trial, min_size=1, max_size=5), shuffle_seed=st.integers(0, 2**16))
def test_each_ok_movement_gets_its_start_and_end_frame(trials, shuffle_seed):
    """Frames given in any row order (the stage reads them by trial and frame)."""
    frames, movements = [], []
    for i, (ticks, t0, duration, status) in enumerate(trials):
        tid = f"t{i:02d}"
        times = [k / 120.0 for k in ticks]  # 120 Hz frame times, some frames missing
        frames += [{"trial_id": tid, "t_s": s, **dict.fromkeys(JOINTS, s)} for s in times]
        movements.append({"trial_id": tid, "task": "pickup", "status": status, "t0_s": t0,
                          "T_s": duration})
    trial_rows = pd.DataFrame({"trial_id": [m["trial_id"] for m in movements], "up_axis": "+z",
                               "fwd_x": 1.0, "fwd_y": 0.0, "fwd_z": 0.0})
    shuffled = pd.DataFrame(frames).sample(frac=1.0, random_state=shuffle_seed)
    got = static_postures(pd.DataFrame(movements), trial_rows, shuffled)

    expected = []
    for (ticks, t0, duration, status), m in zip(trials, movements, strict=True):
        if status != "ok":
            continue
        times = [k / 120.0 for k in ticks]
        expected += [(m["trial_id"], "start", _picked(times, t0)),
                     (m["trial_id"], "end", _picked(times, t0 + duration))]
    assert list(zip(got["trial_id"], got["pose"], got["t_s"], strict=True)) == expected
    # the joints are those of the picked frame (each frame's joints equal its time here)
    np.testing.assert_array_equal(got[JOINTS].to_numpy(), np.repeat(got[["t_s"]], 9, axis=1))
    assert (got["up_axis"] == "+z").all()
