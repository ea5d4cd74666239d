"""The ``hamp`` command line: one sub-command per job, each dispatching to its module.

Sub-commands import their module only when called, so ``hamp --help`` stays fast and a
problem in one part of the toolkit does not stop the others.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys
from collections.abc import Sequence

from pipeline import __version__
from pipeline.domain.vocabulary import TASKS
from pipeline.errors import HampError, printable

# command -> "module:function"; the function takes the parsed namespace, returns an exit code
COMMANDS: dict[str, str] = {
    "ingest": "pipeline.stages.ingest:cli_main",
    "synth": "pipeline.synth.cli:cli_main",
    "run": "pipeline.runner:cli_run",
    "export": "pipeline.runner:cli_export",
    "plan": "pipeline.planner.cli:cli_main",
    "rula": "pipeline.evaluation.cli:cli_rula",
    "compare": "pipeline.reports.cli:cli_compare",
    "report": "pipeline.reports.cli:cli_main",
}

DEFAULT_DB = "data/processed/hamp.duckdb"
DEFAULT_MODEL = "data/processed/model.json"


def _share(text: str) -> float:
    """``--max-removed-share``: a number in [0, 1] (NaN and ±inf refused)."""
    from pipeline.config import Range

    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not Range(0.0, 1.0).contains(value):
        raise argparse.ArgumentTypeError(f"a share from 0 to 1, got {text!r}")
    return value


def _workers(text: str) -> int:
    """``--workers``: the pool size, inside the ``[ingest] workers`` range of the config."""
    from pipeline.config import RANGES

    allowed = RANGES[("ingest", "workers")]
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a whole number, got {text!r}") from None
    if not allowed.contains(value):
        raise argparse.ArgumentTypeError(f"must be {allowed.rule()} (0 = one per CPU), got {value}")
    return value


def _add_raw_guard_flags(p: argparse.ArgumentParser) -> None:
    """The ingest flags that guard the raw folder and the stored trials."""
    p.add_argument("--allow-outside-raw", action="store_true",
                   help="read manifest paths that resolve outside --raw (links, ../, /abs)")
    p.add_argument("--prune", action="store_true",
                   help="let the run remove trials: an empty --raw, or more than "
                        "--max-removed-share of the stored trials")
    p.add_argument("--max-removed-share", type=_share, default=0.5, metavar="SHARE",
                   help="largest share of the stored trials a run may remove without "
                        "--prune (default 0.5)")


def _add_executor_flags(p: argparse.ArgumentParser) -> None:
    """Where ingest reads the recordings: this machine, or a Dask cluster (docs/cluster.md)."""
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local: a process pool of --workers (default); dask: a Dask cluster, "
                        "the one of --scheduler or a local one of --workers processes")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="--executor dask: address of a running Dask scheduler "
                        "(tcp://host:8786); without it a local cluster is started")


def _usage_error(args: argparse.Namespace) -> str | None:
    """A combination of flags the parser cannot refuse by itself, or None."""
    if getattr(args, "scheduler", None) is not None and getattr(args, "executor",
                                                                "local") != "dask":
        return f"--scheduler {printable(args.scheduler, 200)} needs --executor dask"
    return None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = argparse.ArgumentParser(prog="hamp", description=__doc__)
    parser.add_argument("--version", action="version", version=f"hamp {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("ingest", help="read BVH / Motive CSV recordings into DuckDB arm tables")
    p.add_argument("--raw", default="data/raw", help="dataset root (manifest.csv + files)")
    p.add_argument("--db", default=DEFAULT_DB)
    p.add_argument("--config", default=None, help="TOML config file")
    p.add_argument("--workers", type=_workers, default=None, help="process-pool size (0 = CPUs)")
    _add_executor_flags(p)
    p.add_argument("--no-progress", action="store_true")
    _add_raw_guard_flags(p)

    p = sub.add_parser("synth", help="generate virtual participants with planted truth")
    p.add_argument("--out", required=True)
    p.add_argument("--preset", choices=("demo", "paper"), default="demo")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--noise-mm", type=float, default=None)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a planted parameter (repeatable)")
    p.add_argument("--no-bvh", action="store_true", help="write manifest and truth only")
    p.add_argument("--no-progress", action="store_true")

    p = sub.add_parser("run", help="run every stage in order and export the model")
    p.add_argument("--raw", default="data/raw")
    p.add_argument("--db", default=DEFAULT_DB)
    p.add_argument("--model", default=DEFAULT_MODEL)
    p.add_argument("--config", default=None)
    p.add_argument("--workers", type=_workers, default=None,
                   help="ingest's process-pool size or local Dask cluster (0 = CPUs)")
    _add_executor_flags(p)
    p.add_argument("--force", action="store_true",
                   help="rerun stages whose inputs did not change; replace a model with tasks "
                        "by one without")
    p.add_argument("--no-progress", action="store_true")
    _add_raw_guard_flags(p)

    p = sub.add_parser("export", help="write the model file from an analysed database")
    p.add_argument("--db", default=DEFAULT_DB)
    p.add_argument("--model", default=DEFAULT_MODEL)
    p.add_argument("--config", default=None)
    p.add_argument("--force", action="store_true",
                   help="replace a model with tasks by one without")
    p.add_argument("--parquet", default=None, metavar="DIR",
                   help="also write every table as Parquet into DIR (per-frame tables "
                        "partitioned by task and participant)")

    p = sub.add_parser("plan", help="plan a human-like iiwa joint trajectory from a model file")
    p.add_argument("--model", default=DEFAULT_MODEL)
    p.add_argument("--task", choices=TASKS, required=True)
    p.add_argument("--start", required=True,
                   help="X,Y,Z[,QW,QX,QY,QZ] (base frame, m), or q=Q1,...,Q7 (joints, rad)")
    p.add_argument("--target", required=True, help="X,Y,Z[,QW,QX,QY,QZ] (base frame, m)")
    p.add_argument("--method", choices=("hmp", "mtpe"), default="hmp")
    p.add_argument("--rate", type=float, default=120.0, help="samples per second")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True,
                   help="trajectory file, CSV or --format (a .json sidecar is written)")
    p.add_argument("--format", choices=("csv", "ros2-yaml"), default="csv",
                   help="--out as CSV or as a ROS 2 trajectory_msgs/JointTrajectory YAML")
    p.add_argument("--bvh", default=None, help="also write the motion as a BVH of the arm")
    p.add_argument("--ignore-checksum", action="store_true",
                   help="read a model whose content_sha256 does not match (an edited file)")

    p = sub.add_parser("rula", help="per-frame RULA scores of a human trial or a robot CSV")
    p.add_argument("--db", default=DEFAULT_DB)
    p.add_argument("--trial", default=None, help="trial_id in the database")
    p.add_argument("--robot-csv", default=None, help="a trajectory CSV written by hamp plan")
    p.add_argument("--robot-down", default="0,0,-1", help="robot mounting: base-frame down")
    p.add_argument("--robot-forward", default="1,0,0", help="robot mounting: base-frame forward")
    p.add_argument("--out", default=None, help="CSV of scores (default: stdout)")

    p = sub.add_parser("compare", help="human trial vs both planners: RULA, joints, Φ and P")
    p.add_argument("--db", default=DEFAULT_DB)
    p.add_argument("--model", default=DEFAULT_MODEL)
    p.add_argument("--trial", default=None,
                   help="trial_id in the database (default: a held-out trial of RAW/heldout)")
    p.add_argument("--raw", default="data/raw",
                   help="dataset root whose heldout/ folder holds the held-out participants")
    p.add_argument("--task", choices=TASKS, default=None)
    p.add_argument("--all", action="store_true",
                   help="every held-out reach of RAW/heldout with both methods: "
                        "OUT/comparison_trials.csv and OUT/comparison_summary.json (paired "
                        "statistics HMP - MTPE per task)")
    p.add_argument("--placement", choices=("fitted", "shoulder"), default="fitted",
                   help="human -> robot mapping: the shoulder placement and scale fitted per "
                        "task to the iiwa's dexterous region (default), or the human shoulder "
                        "on joint 2 at scale 1")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the plans' R_phi draws and of the bootstrap intervals")
    p.add_argument("--out", default="reports")
    p.add_argument("--workers", type=_workers, default=None,
                   help="--all: processes planning the trials (default and 0: one per CPU)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--ignore-checksum", action="store_true",
                   help="read a model whose content_sha256 does not match (an edited file)")

    p = sub.add_parser("report", help="figures and index.html of the analysis")
    p.add_argument("--db", default=DEFAULT_DB)
    p.add_argument("--model", default=DEFAULT_MODEL)
    p.add_argument("--out", default="reports")
    p.add_argument("--raw", default="data/raw",
                   help="dataset root whose heldout/ folder holds the comparison's human trials")
    p.add_argument("--no-animation", action="store_true")
    p.add_argument("--handover", default=None,
                   help="Motive handover sample folder (default: ../shared/data/motive-csv/"
                        "kth-handover-sample next to the project)")
    p.add_argument("--seed", type=int, default=0, help="seed of the comparison's plans")
    p.add_argument("--ignore-checksum", action="store_true",
                   help="read a model whose content_sha256 does not match (an edited file)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hamp`` script."""
    args = build_parser().parse_args(argv)
    usage = _usage_error(args)
    if usage is not None:  # before any module is imported or file touched
        print(f"hamp {args.command}: error: {usage}", file=sys.stderr)
        return 2
    module_name, func_name = COMMANDS[args.command].split(":")
    func = getattr(importlib.import_module(module_name), func_name)
    try:
        return int(func(args) or 0)
    except HampError as exc:
        print(f"hamp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hamp {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        if isinstance(exc, OSError) and exc.errno in _ENVIRONMENT_ERRNOS:
            where = f"{printable(str(exc.filename), 200)}: " if exc.filename else ""
            print(f"hamp {args.command}: error: {where}{exc.strerror}; the file being "
                  "written was not replaced", file=sys.stderr)
            return 2
        if "duckdb" in sys.modules:  # a database error of a command that did not name it
            from pipeline.store import database_error

            known = database_error("", exc)
            if known is not None:
                print(f"hamp {args.command}: error: {known}", file=sys.stderr)
                return 2
        print(f"hamp {args.command}: internal error: {type(exc).__name__}: "
              f"{printable(str(exc), 300)}; rerun with --debug for the traceback",
              file=sys.stderr)
        return 1


#: OS errors of the machine, not of the toolkit: one line, exit 2
_ENVIRONMENT_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES,
                                 errno.EPERM})
