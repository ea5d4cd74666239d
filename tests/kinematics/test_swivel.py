import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.kinematics import swivel_angle, up_vector
from pipeline.kinematics.swivel import phi_conditioned, swivel_conditioning

UP = np.array([0.0, 1.0, 0.0])


def test_elbow_lowest_is_zero():
    # arm horizontal along -x, elbow hanging straight down below the midpoint
    s, w, e = np.zeros(3), np.array([-0.5, 0, 0]), np.array([-0.25, -0.1, 0])
    np.testing.assert_allclose(swivel_angle(s, e, w, UP), 0.0, atol=1e-12)


def test_quarter_turns_follow_right_hand_rule():
    s, w = np.zeros(3), np.array([0.0, 0, 0.5])  # u = +z, r_ref = -y
    e_plus = np.array([0.1, 0, 0.25])  # (-y) x (+x) = +z: +90 deg about u
    np.testing.assert_allclose(swivel_angle(s, e_plus, w, UP), np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(swivel_angle(s, -e_plus * [1, 0, -1], w, UP), -np.pi / 2,
                               atol=1e-12)


def test_vertical_sw_line_is_nan():
    s, w, e = np.zeros(3), np.array([0, -0.5, 0]), np.array([0.1, -0.25, 0])
    assert np.isnan(swivel_angle(s, e, w, UP))


def test_unwrap_over_time():
    angles = np.linspace(0, 4 * np.pi, 200)
    s = np.zeros((200, 3))
    w = np.tile([0.0, 0, 0.5], (200, 1))
    e = np.stack([0.1 * np.sin(angles), -0.1 * np.cos(angles), np.full(200, 0.25)], axis=1)
    np.testing.assert_allclose(swivel_angle(s, e, w, UP), angles, atol=1e-9)


@given(st.floats(-3.0, 3.0), st.floats(0.05, 0.3), st.floats(0.2, 0.8))
def test_invariant_to_translation_and_scale(phi, radius, along):
    s = np.array([0.3, 1.4, -0.2])
    w = s + np.array([0.0, 0.0, 0.5])
    e = s + np.array([radius * np.sin(phi), -radius * np.cos(phi), along * 0.5])
    got = swivel_angle(s, e, w, UP)
    np.testing.assert_allclose(np.angle(np.exp(1j * (got - phi))), 0.0, atol=1e-9)
    np.testing.assert_allclose(swivel_angle(2 * s, 2 * e, 2 * w, UP), got, atol=1e-9)


def test_up_vector_labels():
    np.testing.assert_array_equal(up_vector("+z"), [0, 0, 1])
    np.testing.assert_array_equal(up_vector("-y"), [0, -1, 0])


# --- conditioning: elbow flexion and SW tilt (docs/method.md §Swivel conditioning) ---------

def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _orthonormal_pair(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two orthonormal vectors spanning a plane through a (Gram–Schmidt with b)."""
    x = _unit(a)
    y = b - (b @ x) * x
    return x, _unit(y)


vectors = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.asarray).filter(
    lambda v: np.linalg.norm(v) > 0.1)


@given(theta=st.floats(0.0, 180.0), upper=st.floats(0.05, 0.6), fore=st.floats(0.05, 0.6),
       a=vectors, b=vectors, origin=vectors)
def test_flexion_of_a_planted_elbow_angle(theta, upper, fore, a, b, origin):
    """The angle at E between ES and EW is θ (planted in a random plane): flexion is
    180° − θ. Tolerance 1e-6° (float64 on metre-sized vectors)."""
    if abs(np.cross(_unit(a), _unit(b))).max() < 0.1:  # a, b too close to parallel
        return
    x, y = _orthonormal_pair(a, b)
    e = origin
    s = e + upper * x
    t = np.radians(theta)
    w = e + fore * (np.cos(t) * x + np.sin(t) * y)
    flexion, _ = swivel_conditioning(s, e, w, UP)
    np.testing.assert_allclose(flexion, 180.0 - theta, atol=1e-6)


@given(tau=st.floats(0.0, 180.0), azimuth=st.floats(0.0, 360.0), length=st.floats(0.05, 1.0),
       up_axis=st.sampled_from(["+x", "+y", "+z", "-x", "-y", "-z"]))
def test_tilt_of_a_planted_sw_direction(tau, azimuth, length, up_axis):
    """SW at angle τ from +up (τ = 180°: pointing down) at any azimuth: the tilt is τ folded
    to [0, 90], min(τ, 180° − τ). Tolerance 1e-6°."""
    up = up_vector(up_axis)
    h1 = np.roll(up, 1)  # perpendicular to a coordinate axis
    h2 = np.cross(up, h1)
    t, az = np.radians(tau), np.radians(azimuth)
    sw = length * (np.cos(t) * up + np.sin(t) * (np.cos(az) * h1 + np.sin(az) * h2))
    s = np.array([0.2, 1.3, -0.1])
    e = s + 0.5 * sw + 0.1 * h1  # the elbow plays no part in the tilt
    _, tilt = swivel_conditioning(s, e, s + sw, up)
    np.testing.assert_allclose(tilt, min(tau, 180.0 - tau), atol=1e-6)


@settings(max_examples=60)
@given(s=vectors, e=vectors, w=vectors, angle=st.floats(-np.pi, np.pi),
       pivot=vectors, scale=st.floats(0.01, 100.0))
def test_conditioning_invariant_to_turning_about_up_and_scaling(s, e, w, angle, pivot, scale):
    """Rotating the arm about the vertical through any pivot and scaling it (units) change
    neither angle. Tolerance 1e-6° (arctan2 of norms: relative rounding only)."""
    if min(np.linalg.norm(e - s), np.linalg.norm(w - e), np.linalg.norm(w - s)) < 1e-3:
        return
    up = np.array([0.0, 0.0, 1.0])
    c, sn = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])  # about +z = up

    def moved(p: np.ndarray) -> np.ndarray:
        return scale * (rot @ (p - pivot) + pivot)

    before = swivel_conditioning(s, e, w, up)
    after = swivel_conditioning(moved(s), moved(e), moved(w), up)
    np.testing.assert_allclose(after, before, atol=1e-6)
    # and the up vector's length does not matter
    np.testing.assert_allclose(swivel_conditioning(s, e, w, 7.5 * up), before, atol=1e-9)


def test_conditioning_singular_and_degenerate_cases():
    """Straight arm: flexion 0; fully folded: 180; vertical SW up or down: tilt 0,
    horizontal: 90; zero-length segments and non-finite points: NaN."""
    s = np.zeros(3)
    straight = swivel_conditioning(s, [0.3, 0, 0], [0.6, 0, 0], UP)
    np.testing.assert_allclose(straight, (0.0, 90.0), atol=1e-12)
    folded, _ = swivel_conditioning(s, [0.3, 0, 0], [0.1, 0, 0], UP)
    np.testing.assert_allclose(folded, 180.0, atol=1e-12)
    for w in ([0, 0.5, 0], [0, -0.5, 0]):
        np.testing.assert_allclose(swivel_conditioning(s, [0.1, 0.2, 0], w, UP)[1], 0.0,
                                   atol=1e-12)
    flexion, tilt = swivel_conditioning(s, s, [0.5, 0, 0], UP)  # S = E
    assert np.isnan(flexion) and tilt == 90.0
    flexion, tilt = swivel_conditioning(s, [0.2, -0.2, 0], s, UP)  # S = W
    assert np.isfinite(flexion) and np.isnan(tilt)
    flexion, tilt = swivel_conditioning(s, [np.nan, 0, 0], [0.5, 0, 0], UP)  # E missing
    assert np.isnan(flexion) and tilt == 90.0
    assert np.isnan(swivel_conditioning(s, [0.2, 0, 0], [np.nan, 0, 0], UP)).all()


def test_conditioning_is_vectorised_over_frames_and_up_vectors():
    """(N, 3) frames give the per-frame (3,) values; a per-frame (N, 3) up as well."""
    rng = np.random.default_rng(3)
    s, e, w = (rng.normal(size=(50, 3)) for _ in range(3))
    ups = rng.normal(size=(50, 3))
    flexion, tilt = swivel_conditioning(s, e, w, ups)
    assert flexion.shape == tilt.shape == (50,)
    for i in range(50):
        np.testing.assert_allclose(swivel_conditioning(s[i], e[i], w[i], ups[i]),
                                   (flexion[i], tilt[i]), rtol=1e-12)


def test_phi_conditioned_thresholds_and_undefined_frames():
    """Planted arms: elbow flexion 10° and 20° with a horizontal SW, SW tilt 10° and 20°
    with a right-angle elbow. With 15° thresholds only the 20° ones are conditioned; with 0
    thresholds only the exactly straight arm and the exactly vertical SW are not."""
    def arm(flexion_deg: float, tilt_deg: float) -> tuple[np.ndarray, ...]:
        # SW of length 0.5 tilted from +y towards +x; E in the plane of SW and +z at the
        # elbow angle θ = 180° − flexion, equal upper arm and forearm
        t = np.radians(tilt_deg)
        u = np.array([np.sin(t), np.cos(t), 0.0])
        half = np.radians(180.0 - flexion_deg) / 2  # half the angle at E
        length = 0.25 / np.sin(half)  # |ES| = |EW|
        e = 0.25 * u + (0.0 if flexion_deg == 0 else  # exactly on SW when straight
                        length * np.cos(half)) * np.array([0.0, 0.0, 1.0])
        return np.zeros(3), e, 0.5 * u

    cases = [(10, 90), (20, 90), (90, 10), (90, 20), (0, 90), (90, 0)]
    pts = [arm(f, t) for f, t in cases]
    s, e, w = (np.stack([p[k] for p in pts]) for k in range(3))
    flexion, tilt = swivel_conditioning(s, e, w, UP)
    np.testing.assert_allclose(flexion, [c[0] for c in cases], atol=1e-9)
    np.testing.assert_allclose(tilt, [c[1] for c in cases], atol=1e-9)
    strict = phi_conditioned(s, e, w, UP, min_elbow_flexion_deg=15, min_sw_tilt_deg=15)
    np.testing.assert_array_equal(strict, [False, True, False, True, False, False])
    loose = phi_conditioned(s, e, w, UP, min_elbow_flexion_deg=0, min_sw_tilt_deg=0)
    np.testing.assert_array_equal(loose, [True, True, True, True, False, False])
    # where Φ is undefined the frame is never conditioned
    assert np.isnan(swivel_angle(s[4:], e[4:], w[4:], UP, unwrap=False)).all()
