"""The runner: stage order, skipping on unchanged inputs, --force, export from a database."""

from __future__ import annotations

import argparse
import dataclasses
import json

import duckdb
import pytest
from test_export import _analysis_tables

from pipeline import tables
from pipeline.config import Config, FittsConfig, config_json
from pipeline.errors import ConfigError, InputError
from pipeline.model import load_model
from pipeline.runner import cli_export, run_stages, store_run_config, table_fingerprint
from pipeline.stages import Stage


def _toy_stages(calls: list[str]) -> list[Stage]:
    def run_a(con, config):
        calls.append("a")
        con.execute("CREATE OR REPLACE TABLE a AS SELECT x + 1 AS x FROM src")
        return {"a": con.execute("SELECT count(*) FROM a").fetchone()[0]}

    def run_b(con, config):
        calls.append("b")
        con.execute("CREATE OR REPLACE TABLE b AS SELECT sum(x) AS total FROM a")
        return {"b": 1}

    return [Stage("a", ("src",), ("a",), (), run_a),
            Stage("b", ("a",), ("b",), ("fitts",), run_b)]


@pytest.fixture
def con():
    connection = duckdb.connect()
    connection.execute("CREATE TABLE src AS SELECT range AS x FROM range(5)")
    return connection


def test_unchanged_inputs_are_skipped_and_changes_propagate(con):
    calls: list[str] = []
    stages = _toy_stages(calls)
    config = Config()
    first = run_stages(con, config, stages)
    assert calls == ["a", "b"] and [r.skipped for r in first] == [False, False]
    assert first[0].rows == {"a": 5}
    second = run_stages(con, config, stages)
    assert calls == ["a", "b"] and all(r.skipped for r in second)
    assert second[0].rows == {"a": 5}  # counts reported for skipped stages too
    con.execute("UPDATE src SET x = 10 WHERE x = 4")  # same row count, one value changed
    run_stages(con, config, stages)
    assert calls == ["a", "b", "a", "b"]
    assert con.execute("SELECT total FROM b").fetchone()[0] == 1 + 2 + 3 + 4 + 11


def test_config_section_change_reruns_only_that_stage_and_force_reruns_all(con):
    calls: list[str] = []
    stages = _toy_stages(calls)
    run_stages(con, Config(), stages)
    changed = dataclasses.replace(Config(), fitts=FittsConfig(min_trials=9))
    run_stages(con, changed, stages)
    assert calls == ["a", "b", "b"]  # stage b hashes [fitts]; a does not depend on it
    unrelated = dataclasses.replace(changed, posture=dataclasses.replace(
        changed.posture, seed=3))
    run_stages(con, unrelated, stages)
    assert calls == ["a", "b", "b"]
    run_stages(con, unrelated, stages, force=True)
    assert calls == ["a", "b", "b", "a", "b"]


def test_dropped_output_is_rebuilt_and_runs_are_recorded(con):
    calls: list[str] = []
    stages = _toy_stages(calls)
    run_stages(con, Config(), stages)
    con.execute("DROP TABLE b")
    run_stages(con, Config(), stages)
    assert calls == ["a", "b", "b"]
    rows = con.execute(f"SELECT stage, rows FROM {tables.STAGE_RUNS} ORDER BY stage").fetchall()
    assert [(s, json.loads(r)) for s, r in rows] == [("a", {"a": 5}), ("b", {"b": 1})]


def test_reading_an_unwritten_table_is_an_input_error(con):
    stage = Stage("lonely", ("nowhere",), ("x",), (), lambda con, config: {})
    with pytest.raises(InputError, match="'lonely' reads table 'nowhere'"):
        run_stages(con, Config(), [stage], db_path="x.duckdb")


def test_fingerprint_is_order_free_and_value_sensitive(con):
    before = table_fingerprint(con, "src")
    con.execute("CREATE TABLE shuffled AS SELECT * FROM src ORDER BY x DESC")
    assert table_fingerprint(con, "shuffled") == before.replace("src", "shuffled")
    con.execute("UPDATE src SET x = x + 1 WHERE x = 0")
    assert table_fingerprint(con, "src") != before
    con.execute("CREATE TABLE dup AS SELECT * FROM (VALUES (1), (1)) t(x)")
    con.execute("CREATE TABLE nodup AS SELECT * FROM (VALUES (2), (2)) t(x)")
    assert table_fingerprint(con, "dup") != table_fingerprint(con, "nodup")


def _analysed_db(path, config=None):
    con = duckdb.connect(str(path))
    for name, frame in _analysis_tables().items():
        con.register("_f", frame)
        con.execute(f'CREATE TABLE "{name}" AS SELECT * FROM _f')
        con.unregister("_f")
    store_run_config(con, config or Config())
    con.close()


def test_cli_export_writes_the_model_with_the_stored_config(tmp_path, capsys):
    db = tmp_path / "hamp.duckdb"
    _analysed_db(db, dataclasses.replace(Config(), fitts=FittsConfig(min_trials=7)))
    args = argparse.Namespace(db=str(db), model=str(tmp_path / "m" / "model.json"), config=None)
    assert cli_export(args) == 0
    model = load_model(tmp_path / "m" / "model.json")
    assert model["provenance"]["config"]["fitts"]["min_trials"] == 7
    assert "pickup: ok" in capsys.readouterr().out


def test_cli_export_refuses_a_different_config_and_a_missing_db(tmp_path):
    db = tmp_path / "hamp.duckdb"
    _analysed_db(db)
    toml = tmp_path / "other.toml"
    toml.write_text("[fitts]\nmin_trials = 11\n")
    args = argparse.Namespace(db=str(db), model=str(tmp_path / "model.json"), config=str(toml))
    with pytest.raises(ConfigError, match="differs from the config"):
        cli_export(args)
    same = tmp_path / "same.toml"
    same.write_text("[fitts]\nmin_trials = 5\n")
    assert cli_export(argparse.Namespace(db=str(db), model=str(tmp_path / "model.json"),
                                         config=str(same))) == 0
    with pytest.raises(InputError, match="database not found"):
        cli_export(argparse.Namespace(db=str(tmp_path / "none.duckdb"),
                                      model=str(tmp_path / "m.json"), config=None))


def test_stored_config_is_canonical(con):
    store_run_config(con, Config(), raw_dir="/data")
    stored = dict(con.execute(f"SELECT key, value FROM {tables.RUN_CONFIG}").fetchall())
    assert stored["config"] == config_json(Config()) and stored["raw_dir"] == "/data"


def test_hamp_run_on_a_missing_folder_is_a_clear_error(tmp_path, capsys):
    from pipeline.cli import main

    missing = tmp_path / "nowhere"
    code = main(["run", "--raw", str(missing), "--db", str(tmp_path / "h.duckdb"),
                 "--model", str(tmp_path / "model.json"), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err
    assert str(missing) in err and "hamp run: error" in err
    assert not (tmp_path / "model.json").exists()
