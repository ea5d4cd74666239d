"""arm_frames values: the analysed span, the interpolated flag and Φ's conditioning
(docs/method.md §Filtering and speeds, §Swivel conditioning)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import tables
from pipeline.kinematics.arm_frames import arm_frame_columns, compute_arm_frames
from pipeline.kinematics.swivel import swivel_angle

RATE_HZ = 120.0
DT = 1.0 / RATE_HZ
UP = np.array([0.0, 1.0, 0.0])
OMEGA = 0.8  # rad/s: the planted swivel speed
S0 = np.array([0.1, 1.4, -0.2])


def _arm(n: int, *, phi: np.ndarray | None = None, radius: np.ndarray | None = None,
         sw: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """S fixed, W 0.5 m forward-left (SW horizontal along +z unless ``sw`` (N, 3) is given),
    E at ``radius`` (m, default 0.12) from SW's midpoint at swivel angle ``phi`` (rad,
    default OMEGA·t), F 0.08 m beyond W, the hand turning about +y at 0.5 rad/s."""
    t = np.arange(n) * DT
    phi = OMEGA * t if phi is None else phi
    radius = np.full(n, 0.12) if radius is None else radius
    s = np.tile(S0, (n, 1))
    sw = np.tile([0.0, 0.0, 0.5], (n, 1)) if sw is None else sw
    u = sw / np.linalg.norm(sw, axis=1, keepdims=True)
    down = -UP - (-UP @ u.T)[:, None] * u  # r_ref: −up projected ⟂ SW (docs/method.md)
    r_ref = down / np.linalg.norm(down, axis=1, keepdims=True)
    r_e = np.cos(phi)[:, None] * r_ref + np.sin(phi)[:, None] * np.cross(u, r_ref)
    e = s + 0.5 * sw + radius[:, None] * r_e
    w = s + sw
    f = w + 0.08 * u
    angle = 0.5 * t
    c, sn = np.cos(angle), np.sin(angle)
    rot = np.zeros((n, 3, 3))
    rot[:, 0, 0], rot[:, 0, 2], rot[:, 1, 1], rot[:, 2, 0], rot[:, 2, 2] = c, sn, 1, -sn, c
    return {"shoulder": s, "elbow": e, "wrist": w, "fingertip": f, "wrist_rotation": rot}


def _columns(arm: dict[str, np.ndarray], cutoff_hz: float | None = None,
             **kwargs: object) -> dict[str, np.ndarray]:
    return arm_frame_columns(arm["shoulder"], arm["elbow"], arm["wrist"], arm["fingertip"],
                             arm["wrist_rotation"], frame_time_s=DT, up=UP,
                             cutoff_hz=cutoff_hz, order=4, **kwargs)  # type: ignore[arg-type]


def test_columns_and_defaults():
    """The schema's columns in order; without span or thresholds nothing is excluded or
    interpolated and a bent, non-vertical arm is conditioned everywhere. Planted speeds
    (unfiltered): |dΦ/dt| = 0.8 rad/s, hand angular speed 0.5 rad/s, tolerance 1e-9."""
    cols = _columns(_arm(240))
    assert list(cols) == list(tables.ARM_FRAMES_COLUMNS[1:])
    for flag in ("excluded", "interpolated", "phi_conditioned"):
        assert cols[flag].dtype == np.bool_ and cols[flag].shape == (240,)
    assert not cols["excluded"].any() and not cols["interpolated"].any()
    assert cols["phi_conditioned"].all()
    np.testing.assert_allclose(cols["phi_speed_radps"], OMEGA, atol=1e-9)
    np.testing.assert_allclose(cols["o_speed_radps"], 0.5, atol=1e-9)


def test_interpolated_flag_is_stored_as_given():
    flags = np.zeros(50, dtype=bool)
    flags[[3, 4, 40]] = True
    np.testing.assert_array_equal(_columns(_arm(50), interpolated=flags)["interpolated"],
                                  flags)
    with pytest.raises(ValueError, match=r"interpolated has shape \(49,\), expected \(50,\)"):
        _columns(_arm(50), interpolated=flags[1:])


@pytest.mark.parametrize("span", [(-1, 10), (10, 3), (0, 50), (50, 50)])
def test_span_outside_the_frames_is_refused(span):
    """The span is (first, last), both included, inside the 50 frames."""
    with pytest.raises(ValueError, match=r"span .* must be \(first, last\) frames"):
        _columns(_arm(50), span=span)
    one = _columns(_arm(50), span=(7, 7))  # a single analysed frame: speeds 0 there
    assert np.flatnonzero(~one["excluded"]).tolist() == [7]
    assert one["p_speed_mps"][7] == 0.0 and np.isnan(np.delete(one["p_speed_mps"], 7)).all()


@settings(max_examples=25, deadline=None)
@given(lead=st.integers(0, 60), trail=st.integers(0, 60), jump=st.floats(0.2, 2.0))
def test_the_filter_sees_only_the_span(lead, trail, jump):
    """A leading and trailing rest pose (the whole arm shifted by ``jump`` m, Φ turned by
    ``jump`` rad) outside the span change none of the speeds inside it: they are those of
    the recording cut to the span (6 Hz low-pass; tolerance 1e-12). Outside: NULL speeds,
    ``excluded`` true; positions and Φ stored as given."""
    n_in = 180
    arm = _arm(lead + n_in + trail)
    rest = np.r_[np.arange(lead), lead + n_in + np.arange(trail)].astype(int)
    for key in ("shoulder", "elbow", "wrist", "fingertip"):
        arm[key][rest] += jump
    cols = _columns(arm, 6.0, span=(lead, lead + n_in - 1))  # first, last: both analysed
    inside = slice(lead, lead + n_in)
    cut = _columns({k: v[inside] for k, v in arm.items()}, 6.0)
    for name in ("p_speed_mps", "phi_speed_radps", "o_speed_radps"):
        np.testing.assert_allclose(cols[name][inside], cut[name], rtol=0, atol=1e-12)
        assert np.isnan(cols[name][rest]).all()
    np.testing.assert_array_equal(cols["excluded"], np.isin(np.arange(arm["wrist"].shape[0]),
                                                           rest))
    np.testing.assert_array_equal(cols["w_x"], arm["wrist"][:, 0])
    np.testing.assert_allclose(cols["phi_rad"],
                               swivel_angle(arm["shoulder"], arm["elbow"], arm["wrist"], UP),
                               atol=1e-12)


def _garbage_phi(n: int, bad: slice) -> np.ndarray:
    """Φ = OMEGA·t, but on ``bad`` frames jumping ±2 rad from frame to frame (what a
    nearly straight arm's or nearly vertical SW's Φ does with marker noise)."""
    phi = OMEGA * np.arange(n) * DT
    k = np.arange(bad.start, bad.stop)
    phi[k] += np.where(k % 2 == 0, 2.0, -2.0)
    return phi


@pytest.mark.parametrize("criterion", ["elbow", "tilt"])
def test_ill_conditioned_frames_do_not_feed_phi(criterion):
    """Frames 100-129 of 240 are ill-conditioned — the elbow 1 cm from SW (flexion 4.6°)
    or SW 5° from vertical — and their Φ jumps ±2 rad. With 15° thresholds they are gaps
    of Φ's filter: |dΦ/dt| is NULL there, and elsewhere the planted 0.8 rad/s (Φ bridged
    linearly; unfiltered: tolerance 1e-9; 6 Hz low-pass: 0.5 % 30 frames or more from the
    ends, where the forward–backward filter's start-up transients on a ramp have faded).
    Φ itself stays stored. With zero thresholds the jumps show as speeds over 100 rad/s."""
    n, bad = 240, slice(100, 130)
    phi = _garbage_phi(n, bad)
    if criterion == "elbow":
        radius = np.full(n, 0.12)
        radius[bad] = 0.01  # flexion 2·atan(0.01/0.25) = 4.6°
        arm = _arm(n, phi=phi, radius=radius)
    else:
        sw = np.tile([0.0, 0.0, 0.5], (n, 1))
        t5 = np.radians(5.0)
        sw[bad] = 0.5 * np.array([0.0, -np.cos(t5), np.sin(t5)])  # 5° from straight down
        arm = _arm(n, phi=phi, sw=sw)
    ill = np.zeros(n, dtype=bool)
    ill[bad] = True
    kwargs = {"min_elbow_flexion_deg": 15.0, "min_sw_tilt_deg": 15.0}

    raw = _columns(arm, None, **kwargs)
    np.testing.assert_array_equal(raw["phi_conditioned"], ~ill)
    assert np.isnan(raw["phi_speed_radps"][ill]).all()
    np.testing.assert_allclose(raw["phi_speed_radps"][~ill], OMEGA, atol=1e-9)
    # Φ is stored as today, garbage included (equal to the planted one modulo 2π: the stored
    # Φ is unwrapped across the jumps)
    np.testing.assert_allclose(np.angle(np.exp(1j * (raw["phi_rad"] - phi))), 0.0, atol=1e-9)
    assert np.isfinite(raw["p_speed_mps"]).all() and np.isfinite(raw["o_speed_radps"]).all()

    filtered = _columns(arm, 6.0, **kwargs)
    interior = ~ill & (np.arange(n) >= 30) & (np.arange(n) < n - 30)
    np.testing.assert_allclose(filtered["phi_speed_radps"][interior], OMEGA, rtol=5e-3)
    assert np.isnan(filtered["phi_speed_radps"][ill]).all()

    loose = _columns(arm, None)
    assert loose["phi_conditioned"].all()
    assert np.nanmax(loose["phi_speed_radps"][ill]) > 100.0


def test_phi_is_bridged_the_short_way_across_an_ill_conditioned_stretch():
    """Over frames 100-129 the (ill-conditioned) elbow spins once round SW, so the stored,
    unwrapped Φ is 2π higher after the stretch than the planted OMEGA·t. Φ's filter sees Φ
    unwrapped over the conditioned frames only: the bridge is OMEGA·t, and |dΦ/dt| next to
    the stretch is the planted 0.8 rad/s (unfiltered; tolerance 1e-9), not 2π / 0.25 s."""
    n, bad = 240, slice(100, 130)
    t = np.arange(n) * DT
    spin = np.zeros(n)
    spin[bad] = np.linspace(0.0, 2 * np.pi, 32)[1:-1]  # steps of 0.2 rad: unwrap follows
    spin[bad.stop:] = 2 * np.pi
    radius = np.full(n, 0.12)
    radius[bad] = 0.01
    arm = _arm(n, phi=OMEGA * t + spin, radius=radius)
    cols = _columns(arm, None, min_elbow_flexion_deg=15.0, min_sw_tilt_deg=0.0)
    np.testing.assert_allclose(cols["phi_rad"][bad.stop:], OMEGA * t[bad.stop:] + 2 * np.pi,
                               atol=1e-9)
    np.testing.assert_allclose(cols["phi_speed_radps"][[99, 130]], OMEGA, atol=1e-9)


def test_undefined_phi_gets_no_speed_even_without_thresholds():
    """An exactly straight arm (E on SW) on frames 50-59: Φ NaN, not conditioned, speed
    NULL; the other frames keep the planted speed (tolerance 1e-9)."""
    n = 120
    radius = np.full(n, 0.12)
    radius[50:60] = 0.0
    cols = _columns(_arm(n, radius=radius))
    assert np.isnan(cols["phi_rad"][50:60]).all()
    assert not cols["phi_conditioned"][50:60].any() and cols["phi_conditioned"][:50].all()
    assert np.isnan(cols["phi_speed_radps"][50:60]).all()
    np.testing.assert_allclose(np.delete(cols["phi_speed_radps"], np.s_[50:60]), OMEGA,
                               atol=1e-9)


def test_no_conditioned_frame_gives_no_phi_speed():
    cols = _columns(_arm(60, radius=np.zeros(60)), 6.0)
    assert not cols["phi_conditioned"].any() and np.isnan(cols["phi_speed_radps"]).all()
    assert np.isfinite(cols["p_speed_mps"]).all()


def test_compute_arm_frames_passes_the_new_settings():
    arm = _arm(80)
    flags = np.arange(80) % 7 == 0
    frame = compute_arm_frames(arm["shoulder"], arm["elbow"], arm["wrist"], arm["fingertip"],
                               arm["wrist_rotation"], frame_time_s=DT, up=UP, cutoff_hz=6.0,
                               order=4, trial_id="t1", span=(10, 69), interpolated=flags,
                               min_elbow_flexion_deg=15.0, min_sw_tilt_deg=15.0)
    assert list(frame.columns) == list(tables.ARM_FRAMES_COLUMNS)
    np.testing.assert_array_equal(frame["excluded"], (np.arange(80) < 10) | (np.arange(80) >= 70))
    np.testing.assert_array_equal(frame["interpolated"], flags)
    assert frame["phi_conditioned"].all()
    assert frame["p_speed_mps"].isna().sum() == 20
