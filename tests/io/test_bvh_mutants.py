"""BVH reader/writer details pinned for the mutation run (the skeleton builder's arrays)."""

from __future__ import annotations

import numpy as np

from pipeline.io.bvh import make_skeleton

SIX = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")


def test_skeleton_arrays_have_the_documented_types_and_channel_columns():
    """Channel counts 6, 3, 1, 0 put each joint's first channel in frame-line columns
    0, 6, 9, 10 (by hand: running sums); integer offsets and end sites become float64."""
    sk = make_skeleton([("Hips", -1, (0, 0, 0), SIX),
                        ("Spine", 0, (0, 10, 0), ("Zrotation", "Xrotation", "Yrotation")),
                        ("Head", 1, (0, 5, 0), ("Zrotation",)),
                        ("RightArm", 1, (-3, 4, 0), ())],
                       {2: (0, 3, 0)})
    assert sk.names == ("Hips", "Spine", "Head", "RightArm")
    assert sk.channel_start.tolist() == [0, 6, 9, 10]
    assert sk.channel_start.dtype == np.int64 and sk.parents.dtype == np.int64
    assert sk.parents.tolist() == [-1, 0, 1, 1]
    assert sk.offsets.dtype == np.float64 and sk.offsets.shape == (4, 3)
    assert sk.offsets[3].tolist() == [-3.0, 4.0, 0.0]
    assert sk.end_sites[2].dtype == np.float64 and sk.end_sites[2].tolist() == [0.0, 3.0, 0.0]
    assert sk.channels[3] == ()
