"""The real KTH handover through the analysis: what was found is pinned here.

A change in the reader, the filter, the movement fit or the primitive typing shows up as a
failure of ``test_real_handover_findings``; update the pinned values only after checking the
new result on the figure (``hamp report`` → handover.png).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.config import Config
from pipeline.reports.handover import (
    compute_handover,
    find_reach,
    handover_summary,
    plot_handover,
    read_handover,
)
from tests.shared_data import SHARED_DATA

SAMPLE = SHARED_DATA / "motive-csv" / "kth-handover-sample"

# found on 2026-12-13 with the default config (4th-order 6 Hz Butterworth, reach fraction
# 0.2): (t0_s, T_s, t_peak_s, HAMP phase 1, HAMP phase 2)
PINNED = {
    "giver": (3.662, 0.903, 4.200, "PO-ΦPO", "ΦPO"),
    "taker": (1.748, 1.268, 2.389, "ΦPO", "ΦPO"),
}
GIVER_ELBOW_MIN_DEG = 8.3  # the giver's arm is almost straight at the exchange
TIME_TOL_S = 0.05  # six frames at 120 Hz
DURATION_RTOL = 0.05


def test_find_reach_picks_the_fastest_bump() -> None:
    """Two bell-shaped bumps; the faster (0.9 m/s at 3 s) is the reach, bounded by the dips."""
    t = np.arange(0.0, 5.0, 1 / 120)
    speed = 0.4 * np.exp(-((t - 1.0) / 0.25) ** 2) + 0.9 * np.exp(-((t - 3.0) / 0.3) ** 2)
    start, end = find_reach(t, speed, reach_fraction=0.2, margin_s=0.5)
    # 0.2 · 0.9 is crossed at 3 ± 0.3·√ln(5) = 3 ± 0.38 s; the slowest frames within 0.5 s
    # further out are the dip between the bumps (≈ 1.9 s) and 0.5 s past the crossing
    assert 1.8 < start < 2.62
    assert end == pytest.approx(3.0 + 0.3 * np.sqrt(np.log(5.0)) + 0.5, abs=1 / 60)
    assert speed[(t >= start) & (t <= end)].max() == pytest.approx(0.9, rel=1e-3)


def test_find_reach_whole_recording_when_never_slow() -> None:
    t = np.linspace(0.0, 1.0, 121)
    speed = 1.0 + 0.1 * np.sin(2 * np.pi * t)
    assert find_reach(t, speed) == (0.0, 1.0)


@pytest.fixture(scope="module")
def handover() -> dict:
    if not SAMPLE.is_dir():
        pytest.skip(f"shared data not present: {SAMPLE} (the KTH handover sample)")
    config = Config()
    return compute_handover(read_handover(SAMPLE, config), config)


def test_real_handover_findings(handover: dict) -> None:
    summary = handover_summary(handover)
    for role, (t0, duration, t_peak, hamp1, hamp2) in PINNED.items():
        found = summary[role]
        assert found["status"] == "ok", (role, found["reason"])
        assert found["t0_s"] == pytest.approx(t0, abs=TIME_TOL_S), role
        assert found["T_s"] == pytest.approx(duration, rel=DURATION_RTOL), role
        assert found["t_peak_s"] == pytest.approx(t_peak, abs=TIME_TOL_S), role
        assert (found["hamps"]["1"], found["hamps"]["2"]) == (hamp1, hamp2), role
        # the movement window lies inside the reach that was cut out for it
        assert found["reach_s"][0] <= found["t0_s"]
        assert found["t0_s"] + found["T_s"] <= found["reach_s"][1] + 1e-9
        # the arm is near-straight / near-vertical at some point of each reach (Φ there is
        # ill-conditioned; the report says so)
        assert min(found["elbow_flexion_min_deg"], found["sw_from_vertical_min_deg"]) < 20.0
        # phases split at the peak fingertip speed (docs/method.md §Movement window)
        assert found["T1_s"] == pytest.approx(found["t_peak_s"] - found["t0_s"], abs=1e-9)


def test_giver_reaches_with_an_almost_straight_arm(handover: dict) -> None:
    found = handover_summary(handover)["giver"]
    assert found["elbow_flexion_min_deg"] == pytest.approx(GIVER_ELBOW_MIN_DEG, abs=2.0)


def test_real_handover_rula_and_figure(handover: dict, tmp_path: Path) -> None:
    for role in ("giver", "taker"):
        rula = handover[role].rula
        assert len(rula) == len(handover[role].frames) == 801
        assert rula["upper_arm"].between(1, 6).all() and rula["total"].between(3, 13).all()
    fig = plot_handover(handover)
    path = tmp_path / "handover.png"
    fig.savefig(path)
    assert path.stat().st_size > 20_000
