"""The pipeline's stages and their order.

Each stage module declares its ``STAGE`` (:mod:`pipeline.stages.base`): the tables and
columns it reads, a pure ``compute`` function, the tables it writes and its config
sections. ``REGISTRY`` is the literal, ordered list that :func:`pipeline.runner.run_stages`
runs: ingest (stage 0, recordings in) and then the analysis stages; ``STAGES`` is the
analysis part. ``tests/test_stages.py`` checks, from the declarations, that every table and
column a stage reads is written by an earlier stage.

The stage modules are imported on first use of these names, not with the package: a
process that only ingests (``hamp ingest``, a pool or Dask worker importing
:mod:`pipeline.stages.ingest`) does not pay for the analysis stages' imports
(statsmodels, scipy.stats: seconds at start-up).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pipeline.stages.base import IngestStage, Input, Recordings, Stage

if TYPE_CHECKING:
    INGEST: IngestStage
    STAGES: list[Stage]
    REGISTRY: tuple[IngestStage | Stage, ...]


def _registry() -> dict[str, Any]:
    from pipeline.stages import (
        durations,
        fitts,
        hamps,
        ingest,
        movements,
        mpcsi,
        posture,
        primitives,
    )

    stages = [
        movements.STAGE,
        primitives.STAGE,
        hamps.STAGE,
        mpcsi.STAGE,
        durations.STAGE,
        fitts.STAGE,
        posture.STAGE,
    ]
    return {"INGEST": ingest.STAGE, "STAGES": stages, "REGISTRY": (ingest.STAGE, *stages)}


def __getattr__(name: str) -> Any:
    if name in ("INGEST", "STAGES", "REGISTRY"):
        values = _registry()
        globals().update(values)  # once: later lookups find the module attributes
        return values[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["INGEST", "REGISTRY", "STAGES", "IngestStage", "Input", "Recordings", "Stage"]
