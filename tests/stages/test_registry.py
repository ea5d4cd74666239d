"""The REGISTRY, from the stages' declarations: order, and every table and column a stage
reads is written by an earlier stage (ingest first, from files)."""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

from pipeline import schema, tables
from pipeline.config import Config
from pipeline.stages import REGISTRY, STAGES, IngestStage, Stage

PAPER_ORDER = ["movements", "primitives", "hamps", "mpcsi", "durations", "fitts", "posture"]
BOOKKEEPING = {tables.RUN_CONFIG, tables.STAGE_RUNS}  # written by the runner, not a stage


def test_ingest_is_stage_zero_and_reads_files():
    first, *rest = REGISTRY
    assert isinstance(first, IngestStage) and first.name == "ingest"
    assert first.reads == () and set(first.writes) == {
        tables.TRIALS, tables.ARM_FRAMES, tables.OBJECT_FRAMES, tables.TRIAL_QUALITY}
    assert all(isinstance(s, Stage) for s in rest)
    assert list(rest) == STAGES


def test_every_read_table_and_column_is_written_by_an_earlier_stage():
    written: dict[str, set[str]] = {}  # table -> the columns its writer gives it
    for stage in REGISTRY:
        for given in stage.inputs:
            assert given.table in written, (
                f"stage {stage.name} reads {given.table} before any stage writes it")
            missing = set(given.columns) - written[given.table]
            assert not missing, f"stage {stage.name} reads {given.table}.{sorted(missing)}"
            assert set(given.order_by) <= written[given.table], stage.name
        for name in stage.writes:
            written[name] = set(schema.table(name).column_names)


def test_names_unique_and_every_table_written_by_exactly_one_stage():
    names = [s.name for s in REGISTRY]
    assert len(names) == len(set(names))
    written = [t for s in REGISTRY for t in s.writes]
    assert sorted(written) == sorted({t.name for t in schema.TABLES} - BOOKKEEPING)


def test_order_follows_the_analysis():
    assert [s.name for s in STAGES] == PAPER_ORDER


def test_compute_takes_the_inputs_and_exactly_its_config_sections():
    """``compute(inputs, *sections)``: one parameter per declared section, of its type."""
    config = Config()
    for stage in STAGES:
        params = list(inspect.signature(stage.compute).parameters.values())
        assert len(params) == 1 + len(stage.config_sections), stage.name
        for param, section in zip(params[1:], stage.config_sections, strict=True):
            assert param.annotation == type(getattr(config, section)).__name__, stage.name
    sections = set(Config.__dataclass_fields__)
    assert all(set(s.config_sections) <= sections for s in REGISTRY)


def test_each_module_declares_its_stage():
    for stage in REGISTRY:
        module = importlib.import_module(f"pipeline.stages.{stage.name}")
        assert module.STAGE is stage
        assert isinstance(stage, IngestStage) or any(n.startswith("compute_")
                                                     for n in dir(module)), stage.name


def _imported_modules(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_bytes())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_analysis_stages_do_not_touch_the_database():
    """Their compute is pure: reading and writing is the runner's (pipeline.store)."""
    for stage in STAGES:
        module = importlib.import_module(stage.compute.__module__)
        assert module.__file__ is not None
        imported = _imported_modules(Path(module.__file__))
        assert not {m for m in imported if m.split(".")[0] == "duckdb"
                    or m == "pipeline.store"}, stage.name
