"""The runner: stage order, skipping on unchanged inputs, --force, one transaction per stage,
the registry on an in-memory DuckDB, export from a database."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import json
import sys
from pathlib import Path

import duckdb
import pandas as pd
import pytest

from pipeline import runner, schema, tables
from pipeline.config import Config, FittsConfig, config_json
from pipeline.errors import ConfigError, InputError
from pipeline.model import load_model
from pipeline.runner import (
    ImportGraph,
    cli_export,
    content_fingerprint,
    run_stages,
    stage_code_sha256,
    store_run_config,
    table_fingerprint,
)
from pipeline.schema import Column, Table
from pipeline.stages import REGISTRY, STAGES, Input, Recordings, Stage
from pipeline.store import copy_database
from tests.test_export import _analysis_tables

# toy tables, added to the schema for these tests only
TOY_TABLES = (Table("src", "row", "toy input", (Column("x", "BIGINT"),)),
              Table("a", "row", "x + 1", (Column("x", "BIGINT"),)),
              Table("b", "row", "sum of a", (Column("total", "BIGINT"),)))


def _toy_stages(calls: list[str]) -> list[Stage]:
    def compute_a(inputs):
        calls.append("a")
        return {"a": inputs["src"].assign(x=inputs["src"]["x"] + 1)}

    def compute_b(inputs, fitts):
        calls.append("b")
        return {"b": pd.DataFrame({"total": [int(inputs["a"]["x"].sum())]})}

    return [Stage("a", (Input("src", ("x",)),), ("a",), (), compute_a),
            Stage("b", (Input("a", ("x",)),), ("b",), ("fitts",), compute_b)]


@pytest.fixture
def con(monkeypatch):
    for toy in TOY_TABLES:
        monkeypatch.setitem(schema.BY_NAME, toy.name, toy)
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
    stage = Stage("lonely", (Input("nowhere", ("x",)),), ("x",), (), lambda inputs: {})
    with pytest.raises(InputError, match="'lonely' reads table 'nowhere'"):
        run_stages(con, Config(), [stage], db_path="x.duckdb")


def test_a_stage_writes_all_its_outputs_and_its_run_in_one_transaction(con):
    """The second output has a column the schema does not know: nothing of the run stays."""
    calls: list[str] = []
    stages = _toy_stages(calls)
    run_stages(con, Config(), stages)
    before = {name: table_fingerprint(con, name) for name in ("a", "b", tables.STAGE_RUNS)}

    def broken(inputs):
        return {"a": inputs["src"].assign(x=100), "b": pd.DataFrame({"wrong": [1]})}

    both = Stage("a", (Input("src", ("x",)),), ("a", "b"), (), broken)
    with pytest.raises(ValueError, match="b: frame columns"):
        run_stages(con, Config(), [both], force=True)
    assert {name: table_fingerprint(con, name) for name in before} == before


def test_compute_must_return_exactly_the_declared_outputs(con):
    extra = Stage("a", (Input("src", ("x",)),), ("a",), (),
                  lambda inputs: {"a": inputs["src"], "b": inputs["src"]})
    with pytest.raises(ValueError, match=r"compute returned \['a', 'b'\], declared \['a'\]"):
        run_stages(con, Config(), [extra])
    assert "a" not in {n for (n,) in con.execute("SELECT table_name FROM "
                                                 "information_schema.tables").fetchall()}


def test_compute_gets_its_declared_columns_in_order_and_its_config_sections(con):
    seen = {}

    def compute(inputs, fitts, posture):
        seen.update(frame=inputs["src"], sections=(fitts, posture))
        return {"a": inputs["src"]}

    con.execute("INSERT INTO src VALUES (-1)")
    stage = Stage("a", (Input("src", ("x",), order_by=("x",)),), ("a",), ("fitts", "posture"),
                  compute)
    config = dataclasses.replace(Config(), fitts=FittsConfig(min_trials=9))
    run_stages(con, config, [stage])
    assert seen["frame"]["x"].tolist() == [-1, 0, 1, 2, 3, 4]
    assert seen["sections"] == (config.fitts, config.posture)


def test_the_ingest_stage_needs_recordings():
    with pytest.raises(InputError, match="'ingest' needs recordings"):
        run_stages(duckdb.connect(), Config(), REGISTRY[:1])


def test_the_registry_on_an_in_memory_duckdb_gives_the_tables_of_hamp_run(analysed_set):
    """One loop, any connection: ingest of the data set's files and every stage in memory."""
    with duckdb.connect() as memory:
        reports = run_stages(memory, Config(), recordings=Recordings(analysed_set["raw"]),
                             workers=1, progress=False)
        assert [r.name for r in reports] == [s.name for s in REGISTRY]
        assert reports[0].summary.startswith("ingest: ")
        names = [t.name for t in schema.TABLES if t not in (schema.RUN_CONFIG,
                                                              schema.STAGE_RUNS)]
        got = {name: content_fingerprint(memory, name) for name in names}
    with duckdb.connect(str(analysed_set["db"]), read_only=True) as stored:
        assert got == {name: content_fingerprint(stored, name) for name in names}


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


FAKE = "hamp_fake_pkg"  # a package made on tmp_path, its own name so nothing else clashes
FAKE_FILES = {
    # the __init__ binds its submodules (a registry): not an edge, like pipeline.stages
    "__init__.py": f"from {FAKE} import stage_mod, unrelated\n",
    "stage_mod.py": (f"from {FAKE} import helper\n"
                     "def compute(inputs):\n"
                     "    from .late import VALUE  # function-level, relative\n"
                     "    return {'x': helper.twice(VALUE)}\n"),
    "helper.py": f"from {FAKE}.deep import K\n\ndef twice(x):\n    return 2 * x + K\n",
    "deep.py": "K = 0\n",
    "late.py": "VALUE = 1\n",
    "unrelated.py": "import os\nimport numpy\n",
}


@pytest.fixture
def fake_package(tmp_path, monkeypatch):
    """``FAKE`` on ``tmp_path`` (removed from ``sys.modules`` afterwards)."""
    root = tmp_path / FAKE
    root.mkdir()
    for name, text in FAKE_FILES.items():
        (root / name).write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield root
    for name in [m for m in sys.modules if m == FAKE or m.startswith(FAKE + ".")]:
        del sys.modules[name]


def _fake_code_hash() -> str:
    module = importlib.import_module(f"{FAKE}.stage_mod")
    return stage_code_sha256(Stage("fake", (), ("x",), (), module.compute), ImportGraph(FAKE))


def test_import_graph_follows_helpers_function_level_and_relative_imports(fake_package):
    graph = ImportGraph(FAKE)
    closure = graph.closure(f"{FAKE}.stage_mod")
    # read off FAKE_FILES: stage_mod -> pkg, helper (-> deep), late; not unrelated
    assert closure == {f"{FAKE}{m}" for m in ("", ".stage_mod", ".helper", ".deep", ".late")}
    assert graph.imports(FAKE) == frozenset()  # the registry bindings are no edges


@pytest.mark.parametrize(("edited", "changes"), [
    ("helper.py", True), ("deep.py", True), ("late.py", True), ("stage_mod.py", True),
    ("__init__.py", True), ("unrelated.py", False)])
def test_editing_a_dependency_changes_the_code_hash_and_nothing_else_does(
        fake_package, edited, changes):
    before = _fake_code_hash()
    assert _fake_code_hash() == before  # deterministic
    path = fake_package / edited
    path.write_text(path.read_text() + "\n# edited\n")
    assert (_fake_code_hash() != before) is changes


def test_the_graph_is_read_once_per_run(fake_package):
    module = importlib.import_module(f"{FAKE}.stage_mod")
    stage = Stage("fake", (), ("x",), (), module.compute)
    graph = ImportGraph(FAKE)
    first = stage_code_sha256(stage, graph)
    (fake_package / "helper.py").write_text("def twice(x):\n    return x\n")
    assert stage_code_sha256(stage, graph) == first  # same run: the cached graph
    assert stage_code_sha256(stage, ImportGraph(FAKE)) != first  # next run sees the edit


def test_a_file_is_parsed_once_per_content_across_runs(fake_package, monkeypatch):
    """Later runs reuse the parse of an unchanged file; an edited one is parsed again."""
    parsed: list[str] = []
    real_parse = ast.parse

    def counting_parse(source, filename="<unknown>", *args, **kwargs):
        parsed.append(Path(filename).name)
        return real_parse(source, filename, *args, **kwargs)

    monkeypatch.setattr(runner.ast, "parse", counting_parse)
    # a comment no other test writes, so no earlier parse of this content is cached
    (fake_package / "deep.py").write_text("K = 0\n# parsed-once test\n")
    first = _fake_code_hash()
    assert parsed.count("deep.py") == 1
    assert _fake_code_hash() == first and parsed.count("deep.py") == 1  # a new run: reused
    (fake_package / "deep.py").write_text(f"from {FAKE} import late\nK = 0\n")
    assert _fake_code_hash() != first
    assert parsed.count("deep.py") == 2  # the new content, once
    assert f"{FAKE}.late" in ImportGraph(FAKE).imports(f"{FAKE}.deep")  # and its new edge


def test_editing_a_module_primitives_imports_reruns_the_stages_that_reach_it(
        analysed_set, tmp_path, monkeypatch):
    db = tmp_path / "hamp.duckdb"
    copy_database(analysed_set["db"], db)
    by_name = {s.name: s for s in STAGES}
    graph = ImportGraph()
    reach = {s.name: graph.closure(s.compute.__module__) for s in STAGES}
    own = by_name["primitives"].compute.__module__
    helpers = sorted(reach["primitives"] - {own, "pipeline"})
    outside = [m for m in helpers if m not in reach["movements"]]
    target = (outside or helpers)[0]
    spec = graph.spec(target)
    assert spec is not None and spec.origin is not None
    target_file = Path(spec.origin)
    with duckdb.connect(str(db)) as con:
        # as `hamp run` left it (the analysis stages: ingest reads files, not tables)
        assert all(r.skipped for r in run_stages(con, Config(), STAGES))
        original = runner._module_source

        def edited(path: str) -> bytes:
            data = original(path)
            return data + b"\n# edited\n" if Path(path) == target_file else data

        monkeypatch.setattr(runner, "_module_source", edited)
        reports = run_stages(con, Config(), STAGES)
    rerun = {r.name for r in reports if not r.skipped}
    assert "primitives" in rerun
    assert rerun == {name for name, modules in reach.items() if target in modules}
    assert ("movements" in rerun) is (target in reach["movements"])


def test_movement_choices_counts_the_recordings_with_several_movements() -> None:
    """The line hamp run prints: only trials with more than one candidate are counted."""
    import pandas as pd

    from pipeline.runner import movement_choices
    from pipeline.store import write_tables

    db = duckdb.connect()
    assert movement_choices(db) is None  # no movements table yet
    rows = pd.DataFrame({c: [None] * 4 for c in tables.MOVEMENTS_COLUMNS})
    rows["trial_id"] = ["a", "b", "c", "d"]
    rows["selected_by"] = ["only", "fastest", "object_carried", "fastest"]
    rows["n_submovements"] = [1, 3, 2, 2]
    write_tables(db, {tables.MOVEMENTS: rows})
    assert movement_choices(db) == (
        "movements: 3 recordings with several movements, the analysed one chosen by "
        "fastest 2, object_carried 1 (table submovements, movements.selected_by)")
    rows["n_submovements"] = 1
    write_tables(db, {tables.MOVEMENTS: rows})
    assert movement_choices(db) is None
