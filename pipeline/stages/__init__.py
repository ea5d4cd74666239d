"""The pipeline's stages and their order.

Each stage module exposes a pure ``compute_…`` function and a thin ``run(con, config)`` that
reads its input tables from DuckDB and writes its output tables. ``STAGES`` is the registry:
a literal, ordered list; ``tests/test_stages.py`` checks that every table a stage reads is
written by an earlier stage.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import duckdb

    from pipeline.config import Config


@dataclass(frozen=True)
class Stage:
    """One pipeline stage.

    Attributes
    ----------
    name
        Short name, printed and recorded in ``stage_runs``.
    reads, writes
        Table names (constants from :mod:`pipeline.tables`).
    config_sections
        The config sections whose values change the stage's output (hashed with its inputs).
    run
        ``run(con, config) -> {table: row count}``.
    """

    name: str
    reads: tuple[str, ...]
    writes: tuple[str, ...]
    config_sections: tuple[str, ...]
    run: Callable[[duckdb.DuckDBPyConnection, Config], dict[str, int]]


# The analysis stages in order (issue 4); ingest runs before them from files. Imported here,
# after ``Stage`` is defined, because each stage module builds its ``STAGE`` from it.
from pipeline.stages import (  # noqa: E402
    durations,
    fitts,
    hamps,
    movements,
    mpcsi,
    posture,
    primitives,
)

STAGES: list[Stage] = [
    movements.STAGE,
    primitives.STAGE,
    hamps.STAGE,
    mpcsi.STAGE,
    durations.STAGE,
    fitts.STAGE,
    posture.STAGE,
]
