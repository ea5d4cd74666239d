"""Fixtures of the hostile-input tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.model.io import write_model
from tests.paper_model import paper_model


@pytest.fixture
def model_file(tmp_path: Path) -> Path:
    """The paper-number model written as a model file (checksum stamped)."""
    path = tmp_path / "model.json"
    write_model(paper_model(), path)
    return path
