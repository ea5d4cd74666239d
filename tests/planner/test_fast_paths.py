"""The planner's shortcuts compute what the plain computations do (bit for bit where stated).

Each shortcut (several bisection steps per feasibility test, the smoothing kernel's rows
built once, HAMPs read per label run, norms without numpy's wrapper, the first frames of
the forward kinematics only) is checked against the plain computation written out here,
and against an independent reference where there is one (joint limits read from the
inverse kinematics' joints; the smoothing formula summed term by term).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.domain.patterns import hamp_of_labels
from pipeline.planner.ik import (
    _bisect,
    _clip_unit,
    _compact,
    _feasible,
    _norm,
    _take,
    arm_angle_coefficients,
    inverse_kinematics,
)
from pipeline.planner.kinematics import Q_LIMIT_RAD, forward_kinematics, link_frames
from pipeline.planner.plan import _hamp
from pipeline.planner.trajectory import (
    SmoothingKernel,
    grid_smoothing_kernel,
    progress_grid,
    smooth_over_progress,
)

GC = (1, 1, 1)


def boundary_pairs(n_poses: int, seed: int):
    """Poses (in GC) and, per pose, a feasible and an infeasible arm angle one 1° apart.

    Feasibility read from the IK's joints against the limits (not from ``_feasible``).
    """
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.8, 0.8, (4 * n_poses, 7)) * Q_LIMIT_RAD
    q[:, [1, 3, 5]] = np.abs(q[:, [1, 3, 5]]) + 0.2  # GC (1, 1, 1), away from q = 0
    poses = forward_kinematics(q)
    grid = np.deg2rad(np.arange(-180.0, 180.0, 1.0))
    out_poses, inside, outside = [], [], []
    for pose in poses:
        joints = inverse_kinematics(np.repeat(pose[None], grid.size, 0), grid, GC,
                                    check_limits=False)
        ok = np.all(np.abs(joints) <= Q_LIMIT_RAD, axis=1)
        change = np.flatnonzero(ok[:-1] != ok[1:])
        if change.size:
            j = change[0]
            out_poses.append(pose)
            inside.append(grid[j] if ok[j] else grid[j + 1])
            outside.append(grid[j + 1] if ok[j] else grid[j])
        if len(out_poses) == n_poses:
            break
    return np.array(out_poses), np.array(inside), np.array(outside)


@pytest.mark.parametrize("n_poses, n_steps", [(1, 30), (24, 16), (300, 30), (5, 3)])
def test_bisection_batches_equal_one_step_at_a_time(n_poses, n_steps):
    """Bit-identical ends; the feasible end stays feasible, the other not (IK's joints)."""
    poses, inside, outside = boundary_pairs(n_poses, seed=n_poses)
    coef = _compact(arm_angle_coefficients(poses, GC))
    lo, hi = inside.copy(), outside.copy()
    for _ in range(n_steps):  # the plain bisection
        mid = 0.5 * (lo + hi)
        f = _feasible(coef, mid)
        lo, hi = np.where(f, mid, lo), np.where(f, hi, mid)
    got_in, got_out = _bisect(coef, inside.copy(), outside.copy(), n_steps)
    np.testing.assert_array_equal(got_in, lo)
    np.testing.assert_array_equal(got_out, hi)
    np.testing.assert_allclose(np.abs(got_out - got_in),
                               np.abs(outside - inside) / 2.0**n_steps, rtol=1e-9,
                               atol=4e-15)  # the midpoints round to ψ's ulp
    q_in = inverse_kinematics(poses, got_in, GC, check_limits=False)
    q_out = inverse_kinematics(poses, got_out, GC, check_limits=False)
    assert np.all(np.abs(q_in) <= Q_LIMIT_RAD, axis=1).all()
    assert not np.all(np.abs(q_out) <= Q_LIMIT_RAD, axis=1).any()


def test_bisection_of_a_subset_of_rows():
    poses, inside, outside = boundary_pairs(12, seed=4)
    coef = _compact(arm_angle_coefficients(poses, GC))
    rows = np.array([1, 5, 6, 11])
    alone, _ = _bisect(_take(coef, rows), inside[rows], outside[rows], 20)
    together, _ = _bisect(coef, inside, outside, 20)
    np.testing.assert_array_equal(alone, together[rows])


def smooth_by_the_formula(values, width, tau):
    """S(τ) of smooth_over_progress' docstring, summed term by term over the mirrored grid."""
    n = values.size - 1
    k = np.arange(-n, 2 * n + 1)  # grid points mirrored about τ = 0 and τ = 1
    mirrored = values[np.where(k < 0, -k, np.where(k > n, 2 * n - k, k))]

    def kernel(u):
        return np.where(np.abs(u) < 1.0, (1.0 - u**2) ** 3, 0.0)

    def mean(t):
        w = kernel((t - k / n) / width)
        return float(np.sum(w * mirrored) / np.sum(w))

    s0, s1 = mean(0.0), mean(1.0)
    return np.array([mean(t) + (values[0] - s0) * kernel(t / width)
                     + (values[-1] - s1) * kernel((1.0 - t) / width) for t in tau])


@pytest.mark.parametrize("n, width", [(64, 0.25), (256, 0.08), (1000, 0.03)])
def test_smoothing_kernel_is_the_formula(n, width):
    rng = np.random.default_rng(n)
    values = np.cumsum(rng.normal(size=n + 1))
    tau = np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 40), progress_grid(n)[::7]])
    np.testing.assert_allclose(smooth_over_progress(values, width, tau),
                               smooth_by_the_formula(values, width, tau), atol=1e-12)
    # S keeps the end values and a constant stays constant (docstring)
    ends = smooth_over_progress(values, width, np.array([0.0, 1.0]))
    np.testing.assert_allclose(ends, values[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(smooth_over_progress(np.full(n + 1, 2.5), width, tau), 2.5,
                               atol=1e-12)


def test_kernel_rows_reused_from_the_grid_are_the_computed_ones():
    n, width = 1024, 0.03
    at = progress_grid(n) * 1.7 / 1.7  # a path's t/T: the grid up to rounding at some points
    at[[3, 500, 1024]] = [0.00301, 0.4999, 1.0]
    assert 0 < np.count_nonzero(at != progress_grid(n)) < at.size
    reused = SmoothingKernel.of(n, width, at)
    fresh = SmoothingKernel._compute(n, width, at)
    for name in ("index", "weight", "end_index", "end_weight", "bump0", "bump1"):
        np.testing.assert_array_equal(getattr(reused, name), getattr(fresh, name))
    values = np.sin(np.linspace(0, 3, n + 1))
    np.testing.assert_array_equal(reused(values), fresh(values))


def test_the_grid_kernel_is_built_once_and_read_only():
    kernel = grid_smoothing_kernel(256, 0.08)
    assert grid_smoothing_kernel(256, 0.08) is kernel
    assert SmoothingKernel.of(256, 0.08, progress_grid(256)) is kernel
    with pytest.raises(ValueError):
        kernel.weight[0, 0] = 1.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from(["ΦPO", "PO", "P", "ΦP"]), min_size=1, max_size=40))
def test_hamp_from_label_runs_is_the_hamp_of_every_label(labels):
    arr = np.asarray(labels, dtype=np.str_)
    assert _hamp(arr) == hamp_of_labels(labels)


def test_norm_and_clip_are_numpys():
    rng = np.random.default_rng(8)
    v = rng.normal(size=(500, 3)) * rng.uniform(1e-6, 1e3, (500, 1))
    np.testing.assert_array_equal(_norm(v)[:, 0], np.linalg.norm(v, axis=-1))
    x = rng.normal(size=1000) * 1.5
    x[::9] = np.nan
    np.testing.assert_array_equal(_clip_unit(x), np.clip(x, -1.0, 1.0))


def test_first_frames_only_are_the_first_of_all():
    rng = np.random.default_rng(9)
    q = rng.uniform(-1, 1, (50, 7)) * Q_LIMIT_RAD
    for n in (1, 3, 5):
        np.testing.assert_array_equal(link_frames(q, n), link_frames(q)[:, :n])


def test_the_heap_pad_is_set_once_and_left_to_the_environment():
    """glibc's M_TOP_PAD: set by the first plan (where glibc is there), not where
    MALLOC_TOP_PAD_ is set; page faults of a plan drop to a few (subprocesses: the setting
    is process-wide)."""
    import subprocess
    import sys

    code = ("import resource, sys; sys.path.insert(0, '.');"
            "from pipeline.planner.memory import keep_heap_pad;"
            "from pipeline.planner import plan_motion;"
            "from tests.paper_model import paper_model;"
            "from pipeline.model.types import Model;"
            "m = Model.from_json(paper_model());"
            "[plan_motion(m, 'delivery', (0.7, 0, 0.45), (0.6, 0.35, 0.75)) for _ in range(3)];"
            "r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt;"
            "[plan_motion(m, 'delivery', (0.7, 0, 0.45), (0.6, 0.35, 0.75)) for _ in range(5)];"
            "r1 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt;"
            "print(keep_heap_pad.cache_info().currsize, keep_heap_pad(), (r1 - r0) / 5)")
    env = {k: v for k, v in __import__("os").environ.items() if not k.startswith("MALLOC_")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env).stdout.split()
    assert out[0] == "1"  # called by the plans, once
    if out[1] == "True":  # glibc: the pad keeps the freed arrays' pages
        assert float(out[2]) < 100  # ~580 without it
    env["MALLOC_TOP_PAD_"] = "1048576"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env).stdout.split()
    assert out[1] == "False"


def test_feasibility_at_the_boundary_is_the_ik_joints_reading():
    """At arm angles within ulps of a limit, ``_feasible`` is the limit test of the IK joints.

    The ends of a 44-step bisection (2^-44 of 1°) and the ulps around them: where the
    fast test of ``_feasible`` cannot tell, it reads the angles (atan2, arccos) as the IK
    does; the reference is the IK's own joints against the limits.
    """
    poses, inside, outside = boundary_pairs(120, seed=11)
    coef = _compact(arm_angle_coefficients(poses, GC))
    lo, hi = _bisect(coef, inside.copy(), outside.copy(), 44)
    for psi in (lo, hi, np.nextafter(lo, hi), np.nextafter(hi, lo), np.nextafter(lo, -hi)):
        joints = inverse_kinematics(poses, psi, GC, check_limits=False)
        np.testing.assert_array_equal(_feasible(coef, psi),
                                      np.all(np.abs(joints) <= Q_LIMIT_RAD, axis=1))
