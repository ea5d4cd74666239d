"""``hamp run`` and ``hamp export``: ingest, every analysis stage in order, the model file.

A stage is skipped when its inputs did not change since its last successful run: the input
hash covers the content of every table it reads (row count, column names and types, and the
order-free sum of DuckDB's row hashes), its config sections, the source of its module and the
pipeline version. Runs
are recorded in ``stage_runs``; ``--force`` reruns every stage. The effective config is
stored in ``run_config`` (key ``config``), from where ``hamp export`` takes the provenance.
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import inspect
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import duckdb

from pipeline import __version__, tables
from pipeline.config import Config, config_json, config_to_dict, load_config
from pipeline.errors import ConfigError, InputError
from pipeline.export import export_model, stored_config
from pipeline.stages import STAGES, Stage
from pipeline.store import ensure_run_config, store_run_config


@dataclass(frozen=True)
class StageReport:
    """What happened to one stage in one run."""

    name: str
    skipped: bool
    rows: dict[str, int]
    duration_s: float
    input_hash: str


def table_fingerprint(con: duckdb.DuckDBPyConnection, name: str) -> str:
    """Content fingerprint of a table: columns, types, row count and Σ hash(row).

    Independent of row order; any changed value, added or removed row changes it.
    """
    columns = con.execute(
        "SELECT column_name, data_type FROM information_schema.columns "
        "WHERE table_name = ? ORDER BY ordinal_position", [name]).fetchall()
    if not columns:
        raise KeyError(name)
    count, total = con.execute(
        f'SELECT count(*), coalesce(sum(hash(t)::HUGEINT), 0) FROM "{name}" t').fetchone() \
        or (0, 0)
    return json.dumps([columns, int(count), str(total)])


def _code_sha256(stage: Stage) -> str:
    """sha256 of the source file of the stage's ``run`` (a changed stage module reruns)."""
    source = inspect.getsourcefile(stage.run)
    if source is None:  # pragma: no cover - built-in or generated callables
        return ""
    return hashlib.sha256(Path(source).read_bytes()).hexdigest()


def stage_input_hash(stage: Stage, fingerprints: dict[str, str], config: Config) -> str:
    """sha256 of a stage's name, code, the pipeline version, its inputs' and config's content."""
    payload = {
        "stage": stage.name, "pipeline_version": __version__, "code": _code_sha256(stage),
        "reads": {t: fingerprints[t] for t in stage.reads},
        "config": {s: config_json(config, s) for s in stage.config_sections},
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def _ensure_bookkeeping(con: duckdb.DuckDBPyConnection) -> None:
    con.execute(f"CREATE TABLE IF NOT EXISTS {tables.STAGE_RUNS} (stage VARCHAR PRIMARY KEY, "
                "input_hash VARCHAR, rows VARCHAR, duration_s DOUBLE, finished_at TIMESTAMP)")
    ensure_run_config(con)


def _existing_tables(con: duckdb.DuckDBPyConnection) -> set[str]:
    return {n for (n,) in con.execute("SELECT table_name FROM information_schema.tables"
                                      ).fetchall()}


def run_stages(con: duckdb.DuckDBPyConnection, config: Config,
               stages: Sequence[Stage] = STAGES, *, force: bool = False, db_path: str = "",
               log: Callable[[str], None] | None = None) -> list[StageReport]:
    """Run ``stages`` in order, skipping those whose input hash matches their last run.

    Raises
    ------
    InputError
        When a stage reads a table that neither ingest nor an earlier stage wrote.
    """
    _ensure_bookkeeping(con)
    last = dict(con.execute(f"SELECT stage, input_hash FROM {tables.STAGE_RUNS}").fetchall())
    fingerprints: dict[str, str] = {}
    reports: list[StageReport] = []
    for stage in stages:
        existing = _existing_tables(con)
        for name in stage.reads:
            if name not in existing:
                raise InputError(db_path, f"stage {stage.name!r} reads table {name!r}, "
                                          "which neither ingest nor an earlier stage wrote")
            if name not in fingerprints:
                fingerprints[name] = table_fingerprint(con, name)
        digest = stage_input_hash(stage, fingerprints, config)
        outputs_present = all(name in existing for name in stage.writes)
        if not force and last.get(stage.name) == digest and outputs_present:
            rows = {n: int((con.execute(f'SELECT count(*) FROM "{n}"').fetchone() or (0,))[0])
                    for n in stage.writes}
            report = StageReport(stage.name, True, rows, 0.0, digest)
        else:
            start = time.perf_counter()
            rows = stage.run(con, config)
            elapsed = time.perf_counter() - start
            con.execute(f"INSERT OR REPLACE INTO {tables.STAGE_RUNS} VALUES (?, ?, ?, ?, ?)",
                        [stage.name, digest, json.dumps(rows, sort_keys=True), elapsed,
                         dt.datetime.now(tz=dt.UTC).replace(tzinfo=None)])
            report = StageReport(stage.name, False, rows, elapsed, digest)
        for name in stage.writes:  # their content may have changed
            fingerprints.pop(name, None)
        reports.append(report)
        if log is not None:
            log(format_report(report))
    return reports


def format_report(report: StageReport) -> str:
    """One printed line per stage: name, time or 'skipped', rows per written table."""
    rows = ", ".join(f"{name} {count:,}" for name, count in report.rows.items())
    when = "skipped (inputs unchanged)" if report.skipped else f"{report.duration_s:7.2f} s"
    return f"  {report.name:<11} {when:<27} {rows}"


def _format_summary(summary: Any, duration_s: float) -> str:
    """The ingest summary's own text (``IngestSummary.format``), timed here."""
    text = summary.format() if hasattr(summary, "format") else str(summary)
    return f"  {'ingest':<11} {duration_s:7.2f} s   {text}"


def cli_run(args: argparse.Namespace) -> int:
    """``hamp run``: ingest ``--raw`` into ``--db``, run every stage, export ``--model``."""
    from pipeline.stages.ingest import run_ingest  # the heaviest import, only when run

    config = load_config(args.config)
    db = Path(args.db)
    db.parent.mkdir(parents=True, exist_ok=True)
    with duckdb.connect(str(db)) as con:
        start = time.perf_counter()
        summary = run_ingest(Path(args.raw), con, config, workers=args.workers,
                             progress=not args.no_progress)
        print(_format_summary(summary, time.perf_counter() - start))
        store_run_config(con, config, raw_dir=str(Path(args.raw).resolve()))
        run_stages(con, config, force=args.force, db_path=str(db), log=print)
        model = export_model(con, args.model, config_to_dict(config), db)
    _print_model_summary(model, args.model)
    return 0


def _print_model_summary(model: dict[str, Any], path: str | Path) -> None:
    prov = model["provenance"]
    print(f"model {path}: {prov['n_trials']} trials, {prov['n_skipped']} skipped")
    for reason, count in sorted(prov.get("skipped_reasons", {}).items()):
        print(f"  skipped {count}: {reason}")
    if not model["tasks"]:
        print("  no pick-up or delivery movements: the model has no tasks "
              "(does the data set have a manifest.csv naming the tasks?)")
    for task, entry in model["tasks"].items():
        print(f"  {task}: {entry['status']}" + "".join(f"\n    - {r}" for r in entry["reasons"]))


def cli_export(args: argparse.Namespace) -> int:
    """``hamp export``: write the model file from an analysed database.

    The provenance config is the one ``hamp run`` stored; a ``--config`` that differs from
    it is refused (the tables were computed with the stored one).
    """
    db = Path(args.db)
    if not db.exists():
        raise InputError(str(db), "database not found: run `hamp run` first")
    with duckdb.connect(str(db), read_only=True) as con:
        stored = stored_config(con)
        if args.config is not None:
            given = config_to_dict(load_config(args.config))
            if stored is not None and stored != given:
                raise ConfigError(f"{args.config}: differs from the config the database "
                                  f"{db} was analysed with; rerun `hamp run --config`")
            stored = stored or given
        model = export_model(con, args.model, stored or config_to_dict(Config()), db)
    _print_model_summary(model, args.model)
    return 0
