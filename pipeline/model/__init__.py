"""The model file: JSON Schema, validation, deterministic atomic writing, version checks."""

from pipeline.model.io import (
    SCHEMA_VERSION,
    canonical_json,
    load_model,
    validate_model,
    write_model,
)

__all__ = ["SCHEMA_VERSION", "canonical_json", "load_model", "validate_model", "write_model"]
