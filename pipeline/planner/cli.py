"""``hamp plan``: a human-like (or MTPE) iiwa trajectory from a model file."""

from __future__ import annotations

import argparse

from pipeline.errors import PlanningError
from pipeline.model.io import load_model
from pipeline.planner.export import write_robot_bvh, write_trajectory
from pipeline.planner.plan import plan_motion


def parse_pose_argument(text: str, name: str) -> list[float]:
    """``X,Y,Z[,QW,QX,QY,QZ]`` → floats; :class:`PlanningError` naming the argument."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise PlanningError(f"--{name} {text!r}: expected comma-separated numbers "
                            "X,Y,Z[,QW,QX,QY,QZ]") from None
    if len(values) not in (3, 7):
        raise PlanningError(f"--{name} {text!r}: expected 3 or 7 numbers, got {len(values)}")
    return values


def cli_main(args: argparse.Namespace) -> int:
    """Plan, write ``--out`` (CSV), its ``.json`` sidecar and optionally ``--bvh``."""
    model = load_model(args.model)
    motion = plan_motion(model, args.task, parse_pose_argument(args.start, "start"),
                         parse_pose_argument(args.target, "target"), method=args.method,
                         rate_hz=args.rate, seed=args.seed)
    write_trajectory(motion, args.out)
    if args.bvh:
        write_robot_bvh(motion, args.bvh)
    return 0
