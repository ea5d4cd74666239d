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
from pipeline.reports.handover import analyse_handover, handover_summary, plot_handover
from tests.shared_data import SHARED_DATA

SAMPLE = SHARED_DATA / "motive-csv" / "kth-handover-sample"

# found on 2026-12-17 with the default config (4th-order 6 Hz Butterworth, movements
# separated at a dip below 0.5 x the lower peak, the baton as each person's object):
# (selected_by, t0_s, T_s, t_peak_s, HAMP phase 1, HAMP phase 2)
PINNED = {
    "giver": ("object_carried", 1.683, 1.690, 2.572, "ΦPO", "ΦPO"),
    "taker": ("object_nearest", 1.748, 1.268, 2.386, "ΦPO", "ΦPO"),
}
TIME_TOL_S = 0.05  # six frames at 120 Hz
DURATION_RTOL = 0.05
GRIP_N = 5.0  # a hand holds the baton while its force sensor reads more than this


def _grip(person: str) -> tuple[np.ndarray, np.ndarray]:
    """Time (s, 120 Hz rows) and grip force |F| (N) of a person's force/torque sensor."""
    rows = np.loadtxt(SAMPLE / f"Wrench_{person}_saved.csv", delimiter=",", skiprows=1)
    return np.arange(len(rows)) / 120.0, np.linalg.norm(rows[:, :3], axis=1)


@pytest.fixture(scope="module")
def handover() -> dict:
    if not SAMPLE.is_dir():
        pytest.skip(f"shared data not present: {SAMPLE} (the KTH handover sample)")
    return analyse_handover(SAMPLE, Config())


def test_real_handover_findings(handover: dict) -> None:
    summary = handover_summary(handover)
    for role, (how, t0, duration, t_peak, hamp1, hamp2) in PINNED.items():
        found = summary[role]
        assert (found["status"], found["selected_by"]) == ("ok", how), (role, found["reason"])
        assert found["t0_s"] == pytest.approx(t0, abs=TIME_TOL_S), role
        assert found["T_s"] == pytest.approx(duration, rel=DURATION_RTOL), role
        assert found["t_peak_s"] == pytest.approx(t_peak, abs=TIME_TOL_S), role
        assert (found["hamps"]["1"], found["hamps"]["2"]) == (hamp1, hamp2), role
        assert found["phi_status"] == "ok" and found["trial_status"] == "ok", role
        # phases split at the peak fingertip speed (docs/method.md §Phases)
        assert found["T1_s"] == pytest.approx(found["t_peak_s"] - found["t0_s"], abs=1e-9)
        # more than one movement was found in each take
        assert sum(m["status"] == "ok" for m in found["movements"]) >= 4, role


def test_giver_delivers_while_holding_the_baton(handover: dict) -> None:
    """The giver's grip sensor: held until ~0.75 s, re-grasped from 1.91 s (> 5 N), released
    at 3.47 s (< 5 N). The analysed delivery carries the baton: it ends before the release,
    holds the grip over most of its duration, peaks while holding, and is not the faster
    empty-hand withdrawal after the release (3.66–4.57 s, 1.64 m/s)."""
    t, grip = _grip("giver")
    found = handover_summary(handover)["giver"]
    start, end = found["t0_s"], found["t0_s"] + found["T_s"]
    holding = grip > GRIP_N
    release = t[np.flatnonzero(holding & (t > 2.0))[-1]]
    assert release == pytest.approx(3.467, abs=0.01)
    assert end < release
    inside = (t >= start) & (t <= end)
    assert holding[inside].mean() > 0.8
    assert grip[np.argmin(np.abs(t - found["t_peak_s"]))] > 15.0
    withdrawal = [m for m in found["movements"] if m["t0_s"] is not None
                  and abs(m["t0_s"] - 3.66) < 0.05]
    assert len(withdrawal) == 1 and not withdrawal[0]["selected"]
    assert withdrawal[0]["peak_speed_mps"] > found["peak_speed_mps"]
    # the baton travels with the hand: within carry distance, > 0.5 m of its path
    chosen = next(m for m in found["movements"] if m["selected"])
    assert chosen["object_carried_m"] > 0.5 and chosen["object_distance_m"] < 0.3


def test_taker_reaches_to_the_baton_before_grasping_it(handover: dict) -> None:
    """The taker's sensor reads > 5 N from 3.30 s (the grasp); the analysed pick-up ends
    with the fingertip within 0.15 m of the baton's centre before that."""
    t, grip = _grip("taker")
    grasp = t[np.flatnonzero(grip > GRIP_N)[0]]
    assert grasp == pytest.approx(3.30, abs=0.01)
    found = handover_summary(handover)["taker"]
    chosen = next(m for m in found["movements"] if m["selected"])
    assert chosen["object_distance_m"] < 0.15
    assert 0.0 < grasp - (found["t0_s"] + found["T_s"]) < 0.4


def test_real_handover_rula_and_figure(handover: dict, tmp_path: Path) -> None:
    for role in ("giver", "taker"):
        rula = handover[role].rula
        assert len(rula) == len(handover[role].frames) == 801
        assert rula["upper_arm"].between(1, 6).all() and rula["total"].between(3, 13).all()
    fig = plot_handover(handover)
    path = tmp_path / "handover.png"
    fig.savefig(path)
    assert path.stat().st_size > 20_000
