"""The exploration notebook runs top to bottom on a small generated data set (nbclient).

The data set (2 virtual participants per task, 82 trials) takes a few seconds to make and
analyse; the notebook itself runs in well under a minute.
"""

from __future__ import annotations

import json
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "01-explore.ipynb"


def test_notebook_is_committed_without_outputs() -> None:
    cells = json.loads(NOTEBOOK.read_text(encoding="utf-8"))["cells"]
    code = [c for c in cells if c["cell_type"] == "code"]
    assert code and all(not c["outputs"] and c["execution_count"] is None for c in code)


def test_notebook_executes(analysed_set: dict[str, Path], monkeypatch: pytest.MonkeyPatch
                           ) -> None:
    monkeypatch.setenv("HAMP_DB", str(analysed_set["db"]))
    monkeypatch.setenv("HAMP_MODEL", str(analysed_set["model"]))
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    client = NotebookClient(notebook, timeout=120, kernel_name="python3",
                            resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    client.execute()
    outputs = [o for c in notebook.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 3  # speeds with segments, two HAMP frequency panels
