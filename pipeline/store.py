"""Bookkeeping tables of the DuckDB store shared by ingest and the runner."""

from __future__ import annotations

import duckdb

from pipeline import __version__, tables
from pipeline.config import Config, config_json


def ensure_run_config(con: duckdb.DuckDBPyConnection) -> None:
    """Create ``run_config`` (key, value) if it is not there."""
    con.execute(f"CREATE TABLE IF NOT EXISTS {tables.RUN_CONFIG} "
                "(key VARCHAR PRIMARY KEY, value VARCHAR)")


def store_run_config(con: duckdb.DuckDBPyConnection, config: Config, **metadata: str) -> None:
    """Store the effective config (canonical JSON) and run metadata in ``run_config``."""
    ensure_run_config(con)
    values = {"config": config_json(config), "pipeline_version": __version__} | metadata
    for key, value in values.items():
        con.execute(f"INSERT OR REPLACE INTO {tables.RUN_CONFIG} VALUES (?, ?)", [key, value])
