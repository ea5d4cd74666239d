import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from pipeline.kinematics import swivel_angle, up_vector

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
