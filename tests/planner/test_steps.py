"""The planner's steps one by one (paper Fig. 7): R_d, Fig. 8, eq. 8–10 timing, re-timing,
and the sidecar the diagnostics serialise to."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.errors import ConfigError, PlanningError
from pipeline.model import Model, PhaseModel, Phases, RPhiBand
from pipeline.planner import plan_motion
from pipeline.planner.config import PLANNER_RANGES, PlannerConfig
from pipeline.planner.decision import HampDecision, MovementRatios, decide_hamps, movement_ratios
from pipeline.planner.diagnostics import PlanDiagnostics, StaticReport
from pipeline.planner.kinematics import QD_LIMIT_RADPS, QDD_LIMIT_RADPS2
from pipeline.planner.plan import STRATEGIES
from pipeline.planner.timing import (
    GRID_HEADROOM,
    PhiRatios,
    Timing,
    allocate,
    draw_phi_ratios,
    limit_stretch,
    retime,
)
from pipeline.planner.trajectory import (
    FlangePath,
    JointPath,
    JointSolution,
    SampledMotion,
    progress_grid,
    sample_times,
    smooth_over_progress,
)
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

def joint_path_of(q_of_progress, n: int = 1024) -> JointPath:
    """A JointPath whose joint 1 runs q1(τ) (the other joints still) on an n-interval grid."""
    progress = progress_grid(n)
    q = np.zeros((n + 1, 7))
    q[:, 0] = q_of_progress(progress)
    return JointPath(progress, q, (1, 1, 1), np.zeros_like)


def path_sampler(q_of_progress, rate_hz: float, calls: list, scale: float = 1.0):
    """Samples q1(t/T) at the rate (the last sample the first at or after T), × ``scale``."""

    def sample(timing):
        calls.append(timing)
        t = sample_times(timing.duration_s, rate_hz)
        q = np.zeros((t.size, 7))
        q[:, 0] = scale * q_of_progress(np.minimum(t / timing.duration_s, 1.0))
        path = FlangePath(timing.duration_s, t, np.zeros((t.size, 3)), np.zeros((t.size, 4)),
                          np.zeros((t.size, 4, 4)))
        return SampledMotion(path, JointSolution(q, (1, 1, 1)))
    return sample


def min_jerk(amplitude_rad: float):
    return lambda tau: amplitude_rad * tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


HEADROOM = 1.0 - GRID_HEADROOM


def test_limit_stretch_of_a_ramp_is_its_speed_over_the_margin():
    """q1 = a·τ runs at a/T: the stretch is a / (T · 0.95 · q̇_max) (headroom 1e-3)."""
    a = 3.0 * QD_LIMIT_RADPS[0]
    stretch, limited = limit_stretch(joint_path_of(lambda tau: a * tau).q_rad, 1.0, 0.95)
    assert stretch == pytest.approx(a / (0.95 * HEADROOM * QD_LIMIT_RADPS[0]), rel=1e-9)
    assert limited == "joint 1 speed"
    assert limit_stretch(joint_path_of(lambda tau: 0.1 * tau).q_rad, 1.0, 0.95) == (1.0, "")


def test_limit_stretch_of_a_minimum_jerk_move_closed_form():
    """q = a(10τ³ − 15τ⁴ + 6τ⁵): peak |dq/dτ| = 15a/8 at τ = ½, peak |d²q/dτ²| = 10a/√3 at
    τ = ½ ∓ √3/6; the grid and its peak refinement find both within 2e-5."""
    a = 1.0
    q = joint_path_of(min_jerk(a)).q_rad
    speed_stretch = 15 * a / 8 / (0.5 * HEADROOM * QD_LIMIT_RADPS[0])
    assert limit_stretch(q, 1.0, 0.5)[0] == pytest.approx(speed_stretch, rel=2e-5)
    # a small move: the acceleration sets it (speed ∝ a, acceleration ∝ a: s ∝ √a for it),
    # s² T² = (10a/√3) / q̈_max
    small = 0.05
    q = joint_path_of(min_jerk(small)).q_rad
    acc_stretch = np.sqrt(10 * small / np.sqrt(3) / (HEADROOM * QDD_LIMIT_RADPS2[0])) / 0.1
    stretch, limited = limit_stretch(q, 0.1, 1.0)
    assert stretch == pytest.approx(acc_stretch, rel=2e-5)
    assert limited == "joint 1 acceleration"


@pytest.mark.parametrize("rate_hz", [100.0, 120.0, 200.0, 250.0])
def test_retime_samples_the_continuous_stretch_at_any_rate(rate_hz):
    """The stretch comes from the continuous path, the same at every rate; the samples'
    differences then stay within 0.95 q̇_max and q̈_max."""
    a = 1.0
    calls: list = []
    out = retime(joint_path_of(min_jerk(a)), path_sampler(min_jerk(a), rate_hz, calls), 0.5,
                 rate_hz, None, 4.0, PlannerConfig())
    expected = 15 * a / 8 / (0.95 * HEADROOM * QD_LIMIT_RADPS[0]) / 0.5
    assert out.stretch == pytest.approx(expected, rel=2e-5)
    assert out.timing.duration_s == pytest.approx(0.5 * out.stretch, rel=1e-12)
    assert len(calls) == 1
    q = out.sampled.joints.q_rad
    assert np.max(np.abs(np.diff(q[:, 0]))) * rate_hz <= 0.95 * QD_LIMIT_RADPS[0]
    assert out.speed_ratio <= 0.95
    assert np.max(np.abs(np.diff(q[:, 0], 2))) * rate_hz**2 <= QDD_LIMIT_RADPS2[0]


def test_retime_stretches_again_when_the_samples_exceed_a_bound():
    """Samples 2 % faster than the path: one more sampling, stretched by that excess."""
    calls: list = []
    path = joint_path_of(min_jerk(1.0))
    out = retime(path, path_sampler(min_jerk(1.0), 100.0, calls, scale=1.02), 0.5, 100.0,
                 None, 4.0, PlannerConfig())
    first = limit_stretch(path.q_rad, 0.5, 0.95)[0]
    assert len(calls) == 2
    # by the sampled excess (≤ 2 %: the samples' differences are below the continuous peak)
    assert first * 1.02 * (1 - 2e-3) <= out.stretch <= first * 1.02 * (1 + GRID_HEADROOM)
    with pytest.raises(PlanningError, match="still exceeded after re-timing"):
        retime(path, path_sampler(min_jerk(1.0), 100.0, [], scale=1.02), 0.5, 100.0, None,
               4.0, PlannerConfig(retime_attempts=1))


def test_retime_refuses_past_the_stretch_limit():
    """Ramp at 2 q̇_max over T = 1 s: stretch 2/(0.95·0.999) = 2.107 > 2."""
    a = 2.0 * QD_LIMIT_RADPS[0]
    with pytest.raises(PlanningError,
                       match=r"2\.1× time stretch .*\(joint 1 speed; more than 2\.0×\)"):
        retime(joint_path_of(lambda tau: a * tau), path_sampler(lambda tau: a * tau, 100.0, []),
               1.0, 100.0, None, 2.0, PlannerConfig())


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


@pytest.mark.parametrize("changes, message", [
    ({"velocity_margin": 0.0}, r"velocity_margin must be > 0 and <= 1, got 0\.0"),
    ({"velocity_margin": 1.2}, r"velocity_margin must be > 0 and <= 1, got 1\.2"),
    ({"velocity_margin": float("nan")}, "velocity_margin must be > 0 and <= 1, got nan"),
    ({"velocity_margin": "0.9"}, "velocity_margin must be a number, got '0.9'"),
    ({"velocity_margin": True}, "velocity_margin must be a number, got True"),
    ({"max_stretch_factor": 0.5}, "max_stretch_factor must be >= 1 and <= 100"),
    ({"profile_intervals": 100.5}, "profile_intervals must be an integer, got 100.5"),
    ({"profile_intervals": 32}, "profile_intervals must be >= 64 and <= 16384, got 32"),
    ({"arm_angle_smoothing": 0.3}, r"arm_angle_smoothing must be > 0 and <= 0\.25"),
    ({"arm_angle_smoothing": 0.01}, r"arm_angle_smoothing × profile_intervals must be at "
                                    r"least 16, got 0\.01 × 1024"),
    ({"retime_attempts": 0}, "retime_attempts must be >= 1 and <= 20, got 0"),
    ({"feasible_margin_rad": -0.1}, "feasible_margin_rad must be >= 0"),
])
def test_planner_settings_are_checked(changes, message):
    """A setting outside its range is a one-line ConfigError naming it."""
    with pytest.raises(ConfigError, match=message) as info:
        PlannerConfig(**changes)
    assert "\n" not in str(info.value) and str(info.value).startswith("PlannerConfig.")


def test_every_planner_setting_has_a_range_and_the_defaults_are_inside():
    assert set(PLANNER_RANGES) == {f.name for f in fields(PlannerConfig)}
    assert PlannerConfig().velocity_margin == 0.95
    PlannerConfig(velocity_margin=1.0, profile_intervals=512, arm_angle_smoothing=0.05)


def test_the_velocity_margin_comes_from_the_config():
    """A lower margin stretches the same plan by the ratio of the margins (speed-limited)."""
    model = paper_model()
    default = plan_motion(model, "pickup", *PICKUP).info
    slower = plan_motion(model, "pickup", *PICKUP, config=PlannerConfig(velocity_margin=0.5)
                         ).info
    assert "speed" in limit_stretch_reason(model) and default["stretch_factor"] > 1.0
    assert slower["duration_s"] == pytest.approx(default["duration_s"] * 0.95 / 0.5, rel=1e-6)
    assert slower["max_joint_speed_ratio"] <= 0.5


def limit_stretch_reason(model):
    """What sets the PICKUP plan's stretch (from the refusal of a 1.0× limit)."""
    with pytest.raises(PlanningError) as info:
        plan_motion(model, "pickup", *PICKUP, config=PlannerConfig(max_stretch_factor=1.0))
    return str(info.value)


# --- the continuous profile: smoothing over the progress ---------------------------------

def test_smoothing_rounds_a_corner_with_the_kernels_closed_form():
    """f = s·max(0, τ − ½) smoothed by the triweight (1 − u²)³ of half-width w: f'' at the
    corner is s·K(0)/(w ∫K) = s·35/(32 w) (∫₋₁¹ (1 − u²)³ du = 32/35); far from the corner
    (more than w) f is kept exactly, and the smoothed f is twice differentiable."""
    n, width, slope = 4096, 0.05, 2.0
    knots = slope * np.maximum(progress_grid(n) - 0.5, 0.0)
    h = 1e-4
    tau = np.array([0.5 - h, 0.5, 0.5 + h])
    s = smooth_over_progress(knots, width, tau)
    second = (s[0] - 2 * s[1] + s[2]) / h**2
    assert second == pytest.approx(slope * 35 / (32 * width), rel=1e-3)
    far = np.array([0.1, 0.3, 0.7, 0.9])
    np.testing.assert_allclose(smooth_over_progress(knots, width, far),
                               slope * np.maximum(far - 0.5, 0.0), atol=1e-12)
    fine = np.linspace(0.4, 0.6, 2001)
    curvature = np.diff(smooth_over_progress(knots, width, fine), 2) / (fine[1] - fine[0])**2
    assert np.max(np.abs(np.diff(curvature))) < 0.01 * np.max(np.abs(curvature))  # no jump


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=8, max_size=8), st.floats(0.02, 0.25))
def test_smoothing_keeps_the_ends_at_rest_and_stays_within_the_values(coarse, width):
    """Property: S(0) = v₀ and S(1) = vₙ (to rounding), S′ = 0 there (the motion starts and ends at
    rest: S(ε) − S(0) = O(ε²)), a weighted mean between the ends (within the values' range
    up to the end correction), and a constant stays that constant."""
    n = 256
    values = np.interp(progress_grid(n), np.linspace(0, 1, 8), coarse)
    at = np.array([0.0, 1e-4, 1.0 - 1e-4, 1.0])
    s = smooth_over_progress(values, width, at)
    span = max(np.ptp(values), 1e-9)
    assert s[0] == pytest.approx(values[0], abs=1e-12 * (1 + span))  # to rounding
    assert s[-1] == pytest.approx(values[-1], abs=1e-12 * (1 + span))
    assert abs(s[1] - s[0]) <= 1e-5 * span and abs(s[2] - s[3]) <= 1e-5 * span
    inner = smooth_over_progress(values, width, np.linspace(width, 1 - width, 50))
    assert np.all(inner >= values.min() - 1e-12) and np.all(inner <= values.max() + 1e-12)
    np.testing.assert_allclose(smooth_over_progress(np.full(n + 1, 1.25), width, at), 1.25,
                               atol=1e-12)
