"""The schema (pipeline.schema) is the one statement of the tables: the README's reference,
the database ``hamp run`` writes and the typed writes all agree with it."""

from __future__ import annotations

from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pytest

from pipeline import schema, tables
from pipeline.schema import Column, Table, typed
from pipeline.store import create_tables, write_tables

README = Path(__file__).resolve().parents[1] / "README.md"


def _readme_reference() -> list[str]:
    """The table lines of the README's "The database" section."""
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## The database"):]
    section = section[:section.index("\n## ", 1)]
    return [line for line in section.splitlines() if line.startswith("|")]


def _parse_columns(cell: str) -> list[tuple[str, str]]:
    """(name, unit) of a README columns cell: runs split by ';', unit after its run."""
    out = []
    for run in cell.split(";"):
        run = run.strip()
        unit = ""
        if run.endswith(")"):
            run, _, unit = run[:-1].rpartition(" (")
        out += [(name.strip().strip("`"), unit) for name in run.split(",")]
    return out


def test_readme_table_reference_is_the_schema():
    """Regenerate with ``python -m pipeline.schema`` when this fails."""
    assert _readme_reference() == schema.markdown_reference().splitlines()


def test_readme_reference_parses_back_to_every_column_and_unit():
    rows = {}
    for line in _readme_reference()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0].strip("`")] = _parse_columns(cells[3])
    assert rows == {t.name: [(c.name, c.unit) for c in t.columns] for t in schema.TABLES}


def test_tables_names_come_from_the_schema():
    for t in schema.TABLES:
        constant = t.name.upper()
        assert getattr(tables, constant) == t.name
        if hasattr(tables, f"{constant}_COLUMNS"):
            assert getattr(tables, f"{constant}_COLUMNS") == t.column_names


def test_hamp_run_writes_every_table_with_the_schema_columns_and_types(analysed_set):
    with duckdb.connect(str(analysed_set["db"]), read_only=True) as con:
        found: dict[str, list[tuple[str, str]]] = {}
        for name, column, dtype in con.execute(
                "SELECT table_name, column_name, data_type FROM information_schema.columns "
                "ORDER BY table_name, ordinal_position").fetchall():
            found.setdefault(name, []).append((column, dtype))
        keys = con.execute("SELECT table_name, constraint_column_names FROM "
                           "duckdb_constraints() WHERE constraint_type = 'PRIMARY KEY'"
                           ).fetchall()
    assert found == {t.name: [(c.name, c.duckdb_type) for c in t.columns]
                     for t in schema.TABLES}
    assert sorted((t, k[0]) for t, k in keys) == [("run_config", "key"), ("stage_runs", "stage"),
                                                 ("trials", "trial_id")]


def test_an_empty_or_all_null_frame_is_written_with_the_schema_types():
    """Object columns of None only would be typed "NULL"/INTEGER by DuckDB on their own."""
    con = duckdb.connect()
    empty = pd.DataFrame({c: pd.Series(dtype=object) for c in tables.HAMPS_COLUMNS})
    nulls = pd.DataFrame({c: [None] for c in tables.FITTS_COLUMNS})
    assert write_tables(con, {tables.HAMPS: empty, tables.FITTS: nulls}) == {
        tables.HAMPS: 0, tables.FITTS: 1}
    for t in (schema.HAMPS, schema.FITTS):
        got = con.execute("SELECT column_name, data_type FROM information_schema.columns "
                          "WHERE table_name = ? ORDER BY ordinal_position", [t.name]).fetchall()
        assert got == [(c.name, c.duckdb_type) for c in t.columns]


def test_frame_columns_are_inserted_by_name_not_position():
    con = duckdb.connect()
    frame = pd.DataFrame({"coefficient_rad": [0.5], "term": ["up"], "task": ["pickup"]})
    write_tables(con, {tables.SWIVEL_MODEL: frame})
    assert con.execute(f"SELECT * FROM {tables.SWIVEL_MODEL}").fetchall() == [
        ("pickup", "up", 0.5)]


@pytest.mark.parametrize("columns", [("task", "term"), ("task", "term", "coefficient_rad",
                                                        "extra")])
def test_a_frame_with_other_columns_than_the_schema_is_refused(columns):
    con = duckdb.connect()
    frame = pd.DataFrame({c: ["x"] for c in columns})
    with pytest.raises(ValueError, match="swivel_model: frame columns"):
        write_tables(con, {tables.SWIVEL_MODEL: frame})
    assert con.execute("SELECT count(*) FROM information_schema.tables").fetchone() == (0,)


def test_ingest_tables_are_created_from_the_schema_ddl():
    con = duckdb.connect()
    create_tables(con)
    con.execute(f"INSERT INTO {tables.TRIALS} (trial_id) VALUES ('a')")
    with pytest.raises(duckdb.ConstraintException):  # trial_id is the primary key
        con.execute(f"INSERT INTO {tables.TRIALS} (trial_id) VALUES ('a')")
    got = con.execute("SELECT data_type FROM information_schema.columns WHERE table_name = ? "
                      "ORDER BY ordinal_position", [tables.ARM_FRAMES]).fetchall()
    assert [g[0] for g in got] == ["VARCHAR", "INTEGER"] + ["DOUBLE"] * 21 + ["BOOLEAN"] * 3
    for table in (tables.OBJECT_FRAMES, tables.TRIAL_QUALITY):  # created with the others
        assert con.execute(f'SELECT count(*) FROM "{table}"').fetchone() == (0,)


def test_typed_gives_the_pandas_dtypes_of_the_schema_types():
    frame = pd.DataFrame({"task": [None], "status": ["ok"], "reason": [None], "n": [3.0],
                          **{c: [None] for c in ("a", "b", "a_lo", "a_hi", "b_lo", "b_hi",
                                                 "r2", "W_m")}})
    out = typed(frame, schema.FITTS)
    assert str(out["task"].dtype) == "string" and out["task"].isna().all()
    assert str(out["n"].dtype) == "Int64" and out["n"].iloc[0] == 3
    assert out["a"].dtype == np.float64 and np.isnan(out["a"].iloc[0])


def test_a_column_unit_must_be_a_known_one_and_ddl_names_the_key():
    with pytest.raises(ValueError, match="unknown unit 'metre'"):
        Column("x_m", "DOUBLE", "metre")
    t = Table("t", "row", "test", (Column("k", "VARCHAR"), Column("v", "DOUBLE", "m")), "k")
    assert t.ddl(if_not_exists=True) == \
        'CREATE TABLE IF NOT EXISTS "t" ("k" VARCHAR PRIMARY KEY, "v" DOUBLE)'
    assert t.ddl(replace=True).startswith('CREATE OR REPLACE TABLE "t"')
    with pytest.raises(KeyError, match="t has no column 'w'"):
        t.column("w")
