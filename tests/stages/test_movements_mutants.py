"""The choice of the analysed movement at its edges (docs/method.md §Movements of a recording).

The region boundary between two movements is the dip, the middle one of the frames sharing
the minimum speed; a pick-up's reach is, of the candidates ending within
``carry_distance_m`` of the object (bound included, as for the carried path), the one that
approaches it most, else the one ending nearest. Speed traces are the planted minimum-jerk
bells of :mod:`tests.stages.test_submovements`.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.stages import movements
from tests.stages.test_submovements import analyse, object_rows, reach_frames, trial_rows

PICKUP = trial_rows(["t"], task="pickup", object_path="obj.csv")


@pytest.mark.parametrize(("before", "plateau"), [(0, 1), (2, 3), (2, 5), (4, 7), (1, 9)])
def test_dip_is_the_middle_frame_of_a_flat_minimum(before, plateau):
    """``before`` falling frames, ``plateau`` frames at the minimum (an odd count: one
    middle), then rising: the dip is frame before + (plateau - 1)/2."""
    v = np.r_[np.linspace(1.0, 0.5, before + 1)[:-1] if before else [],
              np.full(plateau, 0.2), [0.6, 0.9]]
    assert movements._dip(v) == before + (plateau - 1) // 2


def test_pickup_takes_the_later_reach_when_it_approaches_most():
    """A fast 6 cm movement, then the 20 cm reach to the object at y = 0.48 m; both end
    within grasp (0.22 m and 0.02 m of it), the reach approaches it by 0.22 - 0.02 =
    0.20 m, the first by 0.28 - 0.22 = 0.06 m: the reach (the later) is chosen although the
    first is the faster (1.875·0.06/0.3 = 0.375 against 1.875·0.2/1.2 = 0.31 m/s)."""
    bells = [(0.5, 0.3, 0.06), (1.5, 1.2, 0.2)]
    frames = reach_frames(bells, 3.2, p_start=(0.0, 0.2, 0.0),
                          directions=[(0, 1, 0), (0, 1, 0)])
    obj = np.tile([0.0, 0.48, 0.0], (len(frames), 1))
    mv, sub = analyse(frames, trials=PICKUP, objects=object_rows(frames, obj))
    np.testing.assert_allclose(sub["object_distance_m"], [0.22, 0.02], atol=1e-3)
    np.testing.assert_allclose(sub["object_approach_m"], [0.06, 0.20], atol=1e-3)
    assert list(sub["selected"]) == [False, True]
    assert mv["selected_by"].iloc[0] == "object_nearest"
    # the fastest rule alone would take the first
    _, sub = analyse(frames, objects=object_rows(frames, obj))
    assert list(sub["selected"]) == [True, False]


def _fast_then_near():
    """A fast 0.3 m reach along +x to (0.3, 0, 0) (0.94 m/s), then a slower 0.4 m one along
    +y to (0.3, 0.4, 0) (0.75 m/s); the object 5 cm beyond the second end point."""
    frames = reach_frames([(0.5, 0.6, 0.3), (2.0, 1.0, 0.4)], 3.5,
                          directions=[(1, 0, 0), (0, 1, 0)])
    obj = np.tile([0.3, 0.45, 0.0], (len(frames), 1))
    return frames, obj


def test_pickup_without_a_reach_within_grasp_takes_the_one_ending_nearest():
    """carry_distance_m = 1 cm: neither end (0.45 m, 0.05 m from the object) is within
    grasp; the one ending nearest is the second, not the first or the fastest."""
    frames, obj = _fast_then_near()
    mv, sub = analyse(frames, trials=PICKUP, objects=object_rows(frames, obj),
                      carry_distance_m=0.01)
    np.testing.assert_allclose(sub["object_distance_m"], [0.45, 0.05], atol=1e-3)
    assert list(sub["selected"]) == [False, True]
    assert mv["selected_by"].iloc[0] == "object_nearest"


def test_pickup_with_the_object_missing_at_the_reach_start_takes_the_nearest():
    """The object is seen only from 2.3 s on: the first movement (ends 1.1 s) has no
    distance, the second (2.0-3.0 s) ends 5 cm from it but has no approach (no O(t0)). The
    approach rule has nothing to compare; the one ending nearest is chosen, no error."""
    frames, obj = _fast_then_near()
    obj[frames["t_s"].to_numpy() < 2.3] = np.nan
    mv, sub = analyse(frames, trials=PICKUP, objects=object_rows(frames, obj))
    assert np.isnan(sub["object_distance_m"].iloc[0])
    np.testing.assert_allclose(sub["object_distance_m"].iloc[1], 0.05, atol=1e-3)
    assert sub["object_approach_m"].isna().all()
    assert list(sub["selected"]) == [False, True]
    assert (mv["status"].iloc[0], mv["selected_by"].iloc[0]) == ("ok", "object_nearest")


def test_a_reach_ending_exactly_at_carry_distance_is_within_grasp():
    """The 0.4 m reach ending 6 cm short of the object, then a 4 cm correction ending 2 cm
    from it (approach 0.40 m against 0.04 m). With carry_distance_m set to the reach's own
    end distance the reach is still within grasp (the bound is included) and is chosen."""
    bells = [(0.5, 1.0, 0.4), (2.0, 0.4, 0.04)]
    frames = reach_frames(bells, 3.0, directions=[(0, 1, 0), (0, 1, 0)])
    obj = object_rows(frames, np.tile([0.0, 0.46, 0.0], (len(frames), 1)))
    _, sub = analyse(frames, trials=PICKUP, objects=obj)
    reach_end = float(sub["object_distance_m"].iloc[0])
    np.testing.assert_allclose(reach_end, 0.06, atol=1e-3)
    mv, sub = analyse(frames, trials=PICKUP, objects=obj, carry_distance_m=reach_end)
    assert list(sub["selected"]) == [True, False]
    assert mv["selected_by"].iloc[0] == "object_nearest"
    # just below it only the correction is within grasp
    _, sub = analyse(frames, trials=PICKUP, objects=obj,
                     carry_distance_m=float(np.nextafter(reach_end, 0.0)))
    assert list(sub["selected"]) == [False, True]
