"""``hamp plan``: a human-like (or MTPE) iiwa trajectory from a model file.

``--start`` and ``--target`` are flange poses ``X,Y,Z[,QW,QX,QY,QZ]`` (base frame, metres);
``--start q=Q1,Q2,...,Q7`` gives a start joint vector (radians) instead. A value starting
with a minus sign is written with ``=`` (``--target=-0.1,0.5,0.4``) so that argparse does
not take it for an option. The model's ``content_sha256`` is checked
(``--ignore-checksum`` reads an edited file anyway). ``--format ros2-yaml`` writes ``--out``
as a ``trajectory_msgs/JointTrajectory``-shaped YAML instead of the CSV (same samples; joint
velocities and accelerations by finite differences of the positions, see
:func:`pipeline.planner.export.joint_derivatives`); the JSON sidecar is written either way.
"""

from __future__ import annotations

import argparse
import math

from pipeline.errors import PlanningError
from pipeline.model.io import load_model
from pipeline.planner.export import (
    write_joint_trajectory_yaml,
    write_robot_bvh,
    write_trajectory,
)
from pipeline.planner.plan import plan_motion
from pipeline.planner.request import check_rate_and_seed


def parse_pose_argument(text: str, name: str) -> list[float]:
    """``X,Y,Z[,QW,QX,QY,QZ]`` → floats; :class:`PlanningError` naming the argument."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise PlanningError(f"--{name} {text!r}: expected comma-separated numbers "
                            "X,Y,Z[,QW,QX,QY,QZ]") from None
    if len(values) not in (3, 7):
        raise PlanningError(f"--{name} {text!r}: expected 3 or 7 numbers, got {len(values)}")
    _check_finite(values, text, name)
    return values


def _check_finite(values: list[float], text: str, name: str) -> None:
    bad = [v for v in values if not math.isfinite(v)]
    if bad:
        raise PlanningError(f"--{name} {text!r}: every value must be a finite number, got "
                            f"{', '.join(map(str, bad))}")


def parse_joints_argument(text: str, name: str) -> list[float]:
    """``q=Q1,...,Q7`` (rad) → 7 floats; :class:`PlanningError` naming the argument."""
    try:
        values = [float(v) for v in text.removeprefix("q=").split(",")]
    except ValueError:
        raise PlanningError(f"--{name} {text!r}: expected q= and 7 comma-separated joint "
                            "angles (rad)") from None
    if len(values) != 7:
        raise PlanningError(f"--{name} {text!r}: expected 7 joint angles, got {len(values)}")
    _check_finite(values, text, name)
    return values


def cli_main(args: argparse.Namespace) -> int:
    """Plan, write ``--out`` (CSV or ``--format ros2-yaml``), its sidecar, maybe ``--bvh``.

    The arguments are checked before the model is read: ``--rate`` finite in
    :data:`~pipeline.planner.request.RATE_RANGE_HZ`, ``--seed`` in [0, 2³²), start and
    target finite numbers. The model's ``content_sha256`` must match its content unless
    ``--ignore-checksum`` is given.
    """
    check_rate_and_seed(args.rate, args.seed, "--rate", "--seed")
    start_pose, start_joints = None, None
    if args.start.startswith("q="):
        start_joints = parse_joints_argument(args.start, "start")
    else:
        start_pose = parse_pose_argument(args.start, "start")
    target = parse_pose_argument(args.target, "target")
    model = load_model(args.model,
                       verify_checksum=not getattr(args, "ignore_checksum", False))
    motion = plan_motion(model, args.task, start_pose, target, method=args.method,
                         rate_hz=args.rate, seed=args.seed, start_joints_rad=start_joints)
    if getattr(args, "format", "csv") == "ros2-yaml":
        write_joint_trajectory_yaml(motion, args.out)
    else:
        write_trajectory(motion, args.out)
    if args.bvh:
        write_robot_bvh(motion, args.bvh)
    return 0
