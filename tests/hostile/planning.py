"""What the hostile model and plan-argument tests share: a model file and a `hamp plan` call."""

from __future__ import annotations

from pathlib import Path

from pipeline.cli import main

START, TARGET = "0.55,-0.35,0.2", "0.7,0.0,0.45"


def plan_cli(model: Path, out: Path, *extra: str, task: str = "pickup", start: str = START,
             target: str = TARGET) -> int:
    """Exit status of ``hamp plan`` for one reachable request (or the given start/target)."""
    return main(["plan", "--model", str(model), "--task", task, f"--start={start}",
                 f"--target={target}", "--out", str(out), *extra])
