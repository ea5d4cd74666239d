"""Fixtures shared by several test modules."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.cli import main


@pytest.fixture(scope="session")
def analysed_set(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A small virtual-participant set (2 + 2 people, with heldout/) analysed by ``hamp run``.

    Read-only for the tests that use it: the report, compare and notebook tests.
    """
    root = tmp_path_factory.mktemp("small-set")
    raw, db, model = root / "raw", root / "hamp.duckdb", root / "model.json"
    assert main(["synth", "--out", str(raw), "--preset", "demo", "--seed", "3", "--no-progress",
                 "--set", "pickup.n_participants=2", "--set", "delivery.n_participants=2",
                 "--set", "pickup.target_ids=1,11,21,31,41,51,61,71,81,91,101",
                 "--set", "delivery.target_ids=1,8,15"]) == 0
    assert main(["run", "--raw", str(raw), "--db", str(db), "--model", str(model),
                 "--workers", "1", "--no-progress"]) == 0
    return {"root": root, "raw": raw, "db": db, "model": model}
