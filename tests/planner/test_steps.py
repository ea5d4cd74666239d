"""The planner's steps one by one (paper Fig. 7): R_d, Fig. 8, eq. 8–10 timing, re-timing,
and the sidecar the diagnostics serialise to."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.errors import PlanningError
from pipeline.model import Model, PhaseModel, Phases, RPhiBand
from pipeline.planner import plan_motion
from pipeline.planner.config import PlannerConfig
from pipeline.planner.decision import HampDecision, MovementRatios, decide_hamps, movement_ratios
from pipeline.planner.diagnostics import PlanDiagnostics, StaticReport
from pipeline.planner.kinematics import QD_LIMIT_RADPS
from pipeline.planner.plan import STRATEGIES
from pipeline.planner.timing import PhiRatios, Timing, allocate, draw_phi_ratios, retime
from pipeline.planner.trajectory import FlangePath, JointSolution, SampledMotion
from tests.paper_model import paper_model

PICKUP = ((0.55, -0.35, 0.2), (0.7, 0.0, 0.45))

#: every key of the JSON sidecar (docs: README "hamp plan", docs/decisions.md)
SIDECAR_KEYS = [
    "method", "task", "seed", "rate_hz", "duration_s", "fitts_duration_s", "T1_s", "T2_s",
    "hamp_whole", "hamp_1", "hamp_2", "decided_hamp_whole", "decided_hamp_1",
    "decided_hamp_2", "r_d", "r_d1", "r_d2", "r_phi1", "r_phi2", "T_phi1_s", "T_phi2_s",
    "phi_onset_s", "phi_duration_s", "stretch_factor", "max_joint_speed_ratio",
    "phi_start_rad", "phi_target_rad", "phi_human_like_rad", "phi_static_rad",
    "phi_projected_max_rad", "A_human_m", "human_scale", "global_configuration", "start",
    "target", "phi_least_error_rad", "phi_human_like_feasible",
    "global_configurations_rejected", "phi_static_error_rad", "phi_limited_by",
    "global_configuration_rank",
]


def phase(selected, saturation=None, plateau=None, lo=0.4, hi=0.6):
    band = RPhiBand(r_d=(0.0, 3.0), lo=(lo, lo), median=((lo + hi) / 2,) * 2, hi=(hi, hi),
                    saturation_r_d=saturation, saturation_r_phi=plateau)
    return PhaseModel(hamp_frequencies={}, connection_frequencies={}, mpcsi={},
                      selected=tuple(selected), r_phi_band=band)


# --- R_d (eq. 7) -------------------------------------------------------------------------

def test_movement_ratios_closed_form():
    """R_d = (|ΔΦ|/Φ_M)/(ΔP/P_M); each phase covers half the hand path."""
    ratios = movement_ratios((0.0, 0.3, 0.5), 0.4, 1.0, 0.5)
    assert ratios.r_d == pytest.approx((0.5 / 1.0) / (0.4 / 0.5), abs=1e-15)
    assert ratios.r_d1 == pytest.approx((0.3 / 1.0) / (0.2 / 0.5), abs=1e-15)
    assert ratios.r_d2 == pytest.approx((0.2 / 1.0) / (0.2 / 0.5), abs=1e-15)
    backwards = movement_ratios((0.5, 0.2, 0.0), 0.4, 1.0, 0.5)  # |ΔΦ|: the sign is no matter
    assert backwards == ratios
    assert np.isnan(movement_ratios((np.nan,) * 3, 0.4, 1.0, 0.5).r_d)


# --- Fig. 8 ------------------------------------------------------------------------------

def test_the_whole_movement_test_comes_first_and_uses_T():
    """R_d ≥ the whole band's threshold and (1 − 0.99)·T = 20 ms < 50 ms: ΦPO throughout,
    whatever the phases would say."""
    phases = Phases(whole=phase(["ΦPO-PO"], 1.0, 0.99), phase_1=phase(["PO-ΦPO"]),
                    phase_2=phase(["ΦPO-PO"]))
    ratios = MovementRatios(1.5, 0.2, 0.2)
    assert decide_hamps(phases, ratios, 2.0, 0.05) == HampDecision("ΦPO", "ΦPO", "ΦPO",
                                                                   ("whole",))
    # 60 ms without Φ over T = 6 s: not the whole movement; the phases decide
    assert decide_hamps(phases, ratios, 6.0, 0.05) == HampDecision(None, "PO-ΦPO", "ΦPO-PO",
                                                                   ())
    # below the threshold the whole-movement test does not fire, however short T
    below = MovementRatios(0.9, 0.2, 0.2)
    assert decide_hamps(phases, below, 0.5, 0.05).whole is None


def test_a_phase_test_uses_half_the_duration_and_is_reported():
    """Phase 1 saturated with R_Φ 0.99: over T1 = T/2 = 3 s it leaves 30 ms (< 50 ms) without
    Φ, over T = 6 s it would leave 60 ms."""
    phases = Phases(whole=phase(["ΦPO-PO"]), phase_1=phase(["PO-ΦPO"], 1.0, 0.99),
                    phase_2=phase(["ΦPO-PO"], 1.0, 0.99))
    decision = decide_hamps(phases, MovementRatios(0.5, 1.2, 0.8), 6.0, 0.05)
    assert decision == HampDecision(None, "ΦPO", "ΦPO-PO", ("1",))


# --- eq. 9–10 ----------------------------------------------------------------------------

def test_allocate_closed_form():
    """T1 = T/2; Φ from T1(1 − R_Φ1) for T1·R_Φ1 + T2·R_Φ2."""
    timing = allocate(2.0, PhiRatios(0.75, 0.5))
    assert timing == Timing(2.0, 1.0, 0.25, 1.25)
    assert timing.t2_s == 1.0
    assert allocate(2.0, None) == Timing(2.0, 1.0, None, None)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.1, 5.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_phi_window_ends_phase_1_and_starts_phase_2(duration_s, r_phi1, r_phi2):
    """Property: the window covers the last R_Φ1 of phase 1 and the first R_Φ2 of phase 2."""
    timing = allocate(duration_s, PhiRatios(r_phi1, r_phi2))
    assert timing.phi_onset_s + r_phi1 * timing.t1_s == pytest.approx(timing.t1_s, abs=1e-12)
    end = timing.phi_onset_s + timing.phi_duration_s
    assert end == pytest.approx(timing.t1_s + r_phi2 * timing.t2_s, abs=1e-12)


def test_a_phase_decided_phi_po_draws_nothing():
    """R_Φk = 1 without a draw for a ΦPO phase; the other draws first from the seed."""
    phases = Phases(whole=phase([]), phase_1=phase([], lo=0.2, hi=0.3),
                    phase_2=phase([], lo=0.5, hi=0.7))
    ratios = MovementRatios(1.0, 1.0, 1.0)
    got = draw_phi_ratios(phases, HampDecision(None, "ΦPO", "ΦPO-PO", ()), ratios, 9)
    assert got.r_phi1 == 1.0
    assert got.r_phi2 == np.random.default_rng(9).uniform(0.5, 0.7)
    both = draw_phi_ratios(phases, HampDecision(None, "PO-ΦPO", "ΦPO-PO", ()), ratios, 9)
    rng = np.random.default_rng(9)
    assert (both.r_phi1, both.r_phi2) == (rng.uniform(0.2, 0.3), rng.uniform(0.5, 0.7))


# --- re-timing ---------------------------------------------------------------------------

def ramp_sampler(peak_ratio: float, calls: list):
    """A plan whose joint 1 runs a ramp at ``peak_ratio`` × its limit over T = 1 s.

    Over T it moves a = peak_ratio·q̇_max·1 s at the constant speed a/T, so a uniform
    stretch s gives the speed ratio peak_ratio/s exactly.
    """
    amplitude = peak_ratio * QD_LIMIT_RADPS[0] * 1.0

    def sample(timing, previous):
        calls.append((timing, previous))
        t = np.arange(round(timing.duration_s * 100) + 1) / 100
        q = np.zeros((t.size, 7))
        q[:, 0] = amplitude * t / timing.duration_s
        path = FlangePath(timing.duration_s, t, np.zeros((t.size, 3)), np.zeros((t.size, 4)),
                          np.zeros((t.size, 4, 4)))
        return SampledMotion(path, JointSolution(q, (1, 1, 1)))
    return sample


def test_retime_stretches_by_the_excess_times_the_overshoot():
    """Speed ratio 2 at T = 1 s: one stretch by 2 × 1.03 = 2.06, then 2/2.06 < 1."""
    calls: list = []
    out = retime(ramp_sampler(2.0, calls), 1.0, 100.0, None, 4.0, PlannerConfig())
    assert out.stretch == pytest.approx(2.06, abs=1e-12)
    assert out.timing.duration_s == pytest.approx(2.06, abs=1e-12)
    assert out.speed_ratio == pytest.approx(2.0 / 2.06, rel=1e-9)
    assert len(calls) == 2
    assert calls[0][1] is None and calls[1][1].path.duration_s == 1.0  # the previous sampling
    faster = retime(ramp_sampler(2.0, []), 1.0, 100.0, None, 4.0,
                    PlannerConfig(retime_overshoot=1.2))
    assert faster.stretch == pytest.approx(2.4, abs=1e-12)
    within = retime(ramp_sampler(0.5, []), 1.0, 100.0, None, 4.0, PlannerConfig())
    assert within.stretch == 1.0 and within.speed_ratio == pytest.approx(0.5, rel=1e-9)


def test_retime_refuses_past_the_stretch_limit_or_the_attempts():
    with pytest.raises(PlanningError, match=r"2\.1× time stretch .*\(more than 2\.0×\)"):
        retime(ramp_sampler(2.0, []), 1.0, 100.0, None, 2.0, PlannerConfig())
    with pytest.raises(PlanningError, match="still exceeded after re-timing"):
        retime(ramp_sampler(2.0, []), 1.0, 100.0, None, 4.0, PlannerConfig(retime_attempts=1))


# --- the sidecar -------------------------------------------------------------------------

def diagnostics(decision, phi):
    return PlanDiagnostics(
        method="hmp", task="pickup", seed=3, rate_hz=100.0,
        timing=Timing(2.0, 0.8, 0.2, 1.2) if phi else Timing(2.0, 0.8), fitts_duration_s=1.9,
        hamps=("P-ΦP-P", "P-ΦP", "ΦP-P"), decision=decision,
        ratios=MovementRatios(0.5, np.nan, 0.25), phi=phi, stretch_factor=1.0,
        max_joint_speed_ratio=0.5, phi_start_rad=0.1, phi_target_rad=0.2,
        phi_human_like_rad=(0.1, 0.15, 0.2), phi_static_rad=(0.1, 0.15, np.nan),
        phi_projected_max_rad=0.0, A_human_m=0.4, human_scale=0.7,
        global_configuration=(1, -1, 1), start=(0.5, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0),
        target=(0.6, 0.1, 0.4, 1.0, 0.0, 0.0, 0.0),
        static=StaticReport((0.0, None, 0.1), (True, False, False), ("GC (1, 1, 1): x",)))


def test_diagnostics_serialise_to_the_sidecar_keys_and_values():
    info = diagnostics(HampDecision(None, "PO-ΦPO", "ΦPO-PO", ()),
                       PhiRatios(0.75, 0.25)).to_info()
    assert list(info) == SIDECAR_KEYS
    assert info["T1_s"] == 0.8 and info["T2_s"] == pytest.approx(1.2, abs=1e-15)
    assert info["T_phi1_s"] == pytest.approx(0.75 * 0.8, abs=1e-15)  # R_Φk · T_k
    assert info["T_phi2_s"] == pytest.approx(0.25 * 1.2, abs=1e-15)
    assert (info["phi_onset_s"], info["phi_duration_s"]) == (0.2, 1.2)
    assert (info["decided_hamp_whole"], info["decided_hamp_1"]) == (None, "PO-ΦPO")
    assert info["r_d1"] is None and info["phi_static_rad"] == [0.1, 0.15, None]  # NaN: null
    assert info["global_configuration"] == [1, -1, 1] and info["start"][3] == 1.0
    assert info["phi_least_error_rad"] == [0.0, None, 0.1]
    assert info["global_configurations_rejected"] == ["GC (1, 1, 1): x"]
    assert info["phi_static_error_rad"] is None and info["global_configuration_rank"] is None


def test_a_strategy_without_phi_timing_writes_nulls():
    info = diagnostics(None, None).to_info()
    for key in ("decided_hamp_whole", "decided_hamp_1", "decided_hamp_2", "r_phi1", "r_phi2",
                "T_phi1_s", "T_phi2_s", "phi_onset_s", "phi_duration_s"):
        assert info[key] is None, key


@pytest.mark.parametrize("method", ["hmp", "mtpe"])
def test_a_plan_writes_every_sidecar_key(method):
    info = plan_motion(paper_model(), "pickup", *PICKUP, method=method).info
    assert list(info) == SIDECAR_KEYS


# --- the arm-angle strategies and the config ---------------------------------------------

def test_the_methods_are_the_strategies():
    assert set(STRATEGIES) == {"hmp", "mtpe"}
    with pytest.raises(PlanningError, match="method must be 'hmp' or 'mtpe', got 'rrt'"):
        plan_motion(paper_model(), "pickup", *PICKUP, method="rrt")


def test_a_parsed_model_plans_the_same_motion():
    model = paper_model()
    for method in ("hmp", "mtpe"):
        from_dict = plan_motion(model, "pickup", *PICKUP, method=method, seed=2)
        parsed = plan_motion(Model.from_json(model), "pickup", *PICKUP, method=method, seed=2)
        np.testing.assert_array_equal(parsed.q_rad, from_dict.q_rad)
        assert parsed.info == from_dict.info


def test_each_strategy_reads_its_own_stretch_limit():
    """A fast Fitts law needs a stretch > 1 for both methods; each refuses past its limit."""
    model = paper_model()
    model["tasks"]["pickup"]["fitts"].update(a=0.2, b=0.05)
    hmp = plan_motion(model, "pickup", *PICKUP)
    mtpe = plan_motion(model, "pickup", *PICKUP, method="mtpe")
    assert hmp.info["stretch_factor"] > 1.0 and mtpe.info["stretch_factor"] > 1.0
    tight_hmp = PlannerConfig(max_stretch_factor=1.0)
    with pytest.raises(PlanningError, match=r"more than 1\.0×"):
        plan_motion(model, "pickup", *PICKUP, config=tight_hmp)
    again = plan_motion(model, "pickup", *PICKUP, method="mtpe", config=tight_hmp)
    np.testing.assert_array_equal(again.q_rad, mtpe.q_rad)
    with pytest.raises(PlanningError, match=r"more than 1\.0×"):
        plan_motion(model, "pickup", *PICKUP, method="mtpe",
                    config=PlannerConfig(max_stretch_factor_mtpe=1.0))


def test_the_feasible_margin_comes_from_the_config():
    """A start the iiwa cannot hold is moved to the margin inside the limit: a 2° margin
    moves it 2° − 0.25° further than the default (Φ = Φ° + ψ: degree for degree)."""
    model = paper_model()
    model["tasks"]["pickup"]["swivel_model"].update(intercept_rad=-0.35)
    default = plan_motion(model, "pickup", *PICKUP).info
    wide = plan_motion(model, "pickup", *PICKUP,
                       config=PlannerConfig(feasible_margin_rad=float(np.deg2rad(2.0)))).info
    assert default["global_configuration"] == wide["global_configuration"]
    extra = abs(wide["phi_static_error_rad"][0]) - abs(default["phi_static_error_rad"][0])
    assert extra == pytest.approx(np.deg2rad(2.0 - 0.25), abs=1e-6)
