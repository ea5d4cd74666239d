"""MTPE's link heights of joints given in single or half precision: read as float64."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.planner.kinematics import Q_LIMIT_RAD, link_frames
from pipeline.planner.mtpe import LINK_COM_M, LINK_MASS_KG, link_com_heights, potential_energy_j


@pytest.mark.parametrize("dtype", [np.float32, np.float16])
def test_heights_of_low_precision_joints_are_those_of_the_same_numbers_in_float64(dtype):
    """Joints stored as float32 or float16 (e.g. read from a compact file): every such number
    is exact in float64, so the centre-of-mass heights are those of the full DH frames
    (``link_frames`` with the link COM offsets, another computation) of the same numbers,
    to float64 rounding (1e-12 m); a cos/sin taken in the low precision is off by ~1e-8 m
    (float32) or ~1e-4 m (float16). The energy follows: m g z summed (1e-9 J)."""
    rng = np.random.default_rng(11)
    q = (rng.uniform(-1.0, 1.0, (40, 7)) * Q_LIMIT_RAD).astype(dtype)
    exact = q.astype(np.float64)
    frames = link_frames(exact)
    com = np.einsum("nlij,lj->nli", frames[..., :3, :3], LINK_COM_M) + frames[..., :3, 3]
    heights = link_com_heights(q)
    assert heights.dtype == np.float64 and heights.shape == (40, 7)
    np.testing.assert_allclose(heights, com[..., 2], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(potential_energy_j(q), 9.81 * com[..., 2] @ LINK_MASS_KG,
                               rtol=0.0, atol=1e-9)
