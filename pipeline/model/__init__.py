"""The model file: JSON Schema, validation, deterministic atomic writing, version checks.

:mod:`.types` holds the typed, frozen view of a model (:class:`Model` and its parts) that
readers such as the planner parse once with :meth:`Model.from_json`.
"""

from pipeline.model.io import (
    SCHEMA_VERSION,
    canonical_json,
    load_model,
    validate_model,
    write_model,
)
from pipeline.model.types import (
    Fitts,
    Model,
    PhaseModel,
    Phases,
    Provenance,
    Ranges,
    RPhiBand,
    SwivelModel,
    TaskModel,
)

__all__ = ["SCHEMA_VERSION", "Fitts", "Model", "PhaseModel", "Phases", "Provenance",
           "RPhiBand", "Ranges", "SwivelModel", "TaskModel", "canonical_json", "load_model",
           "validate_model", "write_model"]
