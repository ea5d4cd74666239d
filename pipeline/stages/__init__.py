"""The pipeline's stages and their order.

Each stage module declares its ``STAGE`` (:mod:`pipeline.stages.base`): the tables and
columns it reads, a pure ``compute`` function, the tables it writes and its config
sections. ``REGISTRY`` is the literal, ordered list that :func:`pipeline.runner.run_stages`
runs: ingest (stage 0, recordings in) and then the analysis stages; ``STAGES`` is the
analysis part. ``tests/test_stages.py`` checks, from the declarations, that every table and
column a stage reads is written by an earlier stage.
"""

from __future__ import annotations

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
from pipeline.stages.base import IngestStage, Input, Recordings, Stage

INGEST: IngestStage = ingest.STAGE

STAGES: list[Stage] = [
    movements.STAGE,
    primitives.STAGE,
    hamps.STAGE,
    mpcsi.STAGE,
    durations.STAGE,
    fitts.STAGE,
    posture.STAGE,
]

REGISTRY: tuple[IngestStage | Stage, ...] = (INGEST, *STAGES)

__all__ = ["INGEST", "REGISTRY", "STAGES", "IngestStage", "Input", "Recordings", "Stage"]
