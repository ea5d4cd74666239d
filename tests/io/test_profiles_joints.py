"""Skeleton profiles name joints their files have (docs/method.md §Up axis, §Left arm).

The up axis takes head − the feet's mean point over the foot joints a profile names; a name
the skeleton lacks silently drops that foot. Expected joint names are read off the shared
files' SOURCES.md (skeleton and right-arm chain columns).
"""

from __future__ import annotations

import pytest

from pipeline.io.bvh import read_bvh
from pipeline.io.profiles import PROFILES
from tests.io.test_profiles import BVH_DIR, EXPECTED, needs_shared


@needs_shared
@pytest.mark.parametrize("rel", sorted(EXPECTED))
def test_every_joint_the_profile_names_is_in_its_shared_file(rel: str) -> None:
    """Both arms' S, E, W, the head, the pelvis and each foot of the file's profile
    (SOURCES.md) are joints of its skeleton."""
    profile = PROFILES[EXPECTED[rel][0]]
    names = set(read_bvh(BVH_DIR / rel).skeleton.names)
    named = (profile.shoulder, profile.elbow, profile.wrist, profile.left_shoulder,
             profile.left_elbow, profile.left_wrist, profile.head, profile.pelvis,
             *profile.feet)
    assert [n for n in named if n not in names] == []
    assert len(profile.feet) == 2


@pytest.mark.parametrize("name", ["cmu-max", "mocapbank"])
def test_collar_profiles_read_the_3ds_max_joint_names(name: str) -> None:
    """SOURCES.md: RightCollar → RightShoulder → RightElbow → RightWrist (the left arm its
    mirror), root Hips, legs *Hip/*Knee/*Ankle, the head joint Head."""
    p = PROFILES[name]
    assert (p.shoulder, p.elbow, p.wrist) == ("RightShoulder", "RightElbow", "RightWrist")
    assert (p.left_shoulder, p.left_elbow, p.left_wrist) == ("LeftShoulder", "LeftElbow",
                                                             "LeftWrist")
    assert (p.head, p.pelvis, p.feet) == ("Head", "Hips", ("LeftAnkle", "RightAnkle"))
