"""The STAGES registry: order, and every table a stage reads is written before it runs."""

from __future__ import annotations

import importlib

from pipeline import tables
from pipeline.config import Config
from pipeline.stages import STAGES

INGEST_WRITES = {tables.TRIALS, tables.ARM_FRAMES}
PAPER_ORDER = ["movements", "primitives", "hamps", "mpcsi", "durations", "fitts", "posture"]


def test_every_read_table_is_written_by_ingest_or_an_earlier_stage():
    available = set(INGEST_WRITES)
    for stage in STAGES:
        missing = set(stage.reads) - available
        assert not missing, f"stage {stage.name} reads {sorted(missing)} before they exist"
        available |= set(stage.writes)


def test_names_unique_and_each_table_written_by_one_stage():
    names = [s.name for s in STAGES]
    assert len(names) == len(set(names))
    written = [t for s in STAGES for t in s.writes]
    assert len(written) == len(set(written))
    assert not INGEST_WRITES & set(written)


def test_order_follows_the_analysis():
    names = [s.name for s in STAGES]
    assert names == [n for n in PAPER_ORDER if n in names]
    assert {"movements", "durations", "fitts", "posture"} <= set(names)


def test_config_sections_exist_and_modules_have_a_pure_entry():
    sections = set(Config.__dataclass_fields__)
    for stage in STAGES:
        assert set(stage.config_sections) <= sections, stage.name
        module = importlib.import_module(f"pipeline.stages.{stage.name}")
        assert module.STAGE is stage
        assert any(n.startswith("compute_") for n in dir(module)), stage.name
