"""``hamp run`` and ``hamp export``: every stage of the registry in order, the model file.

:func:`run_stages` is the one loop over the declared stages (:mod:`pipeline.stages.base`).
Stage 0, ingest, reads the run's recordings; it skips unchanged files itself (by their
``ingest_hash``) and records its runs in ``run_config`` (key ``ingest``). Every analysis
stage is run the same way — read its declared input columns, ``compute``, write all its
outputs and its ``stage_runs`` row in one transaction — unless its inputs did not change
since its last successful run: the input hash covers the content of every table it reads
(row count, column names and types, and the order-free sum of DuckDB's row hashes), its
config sections, its code and the pipeline version. ``--force`` reruns every stage. The
effective config is stored in ``run_config`` (key ``config``), from where ``hamp export``
takes the provenance. The same loop runs on an in-memory DuckDB for the held-out
comparison trials and the handover report (``duckdb.connect()`` and a
:class:`~pipeline.stages.base.Recordings` of the files).

The code key of a stage is the sha256 of the sorted (module name, sha256 of the file's bytes)
pairs of the module holding the stage's ``compute`` (ingest: its ``ingest`` function) and
of every ``pipeline`` module it depends on (among them :mod:`pipeline.stages.base` and
:mod:`pipeline.store`, which read and write its tables), transitively, by the static
import graph (:class:`ImportGraph`): every ``import`` and ``from … import`` statement in a
module, wherever it stands (module level, inside functions, under ``if TYPE_CHECKING``),
relative ones resolved; for ``from pkg import name`` both ``pkg`` and, when it is a
submodule, ``pkg.name``. So editing a helper that a stage imports from another module
reruns that stage (and the later stages whose input tables it changes), while editing a
module it does not reach leaves it skipped. Two deliberate gaps: parent packages are not
added implicitly (``import a.b`` depends on ``a.b``, not on ``a/__init__.py``, unless
``a`` is imported by name), and a package's ``__init__`` binding one of its own submodules
as a module (``from pipeline.stages import movements`` inside ``pipeline/stages/__init__.py``,
the stage registry) is not an edge: a module that uses a submodule imports it by name, and
following the registry would make every stage depend on every other. Code reached only
through such a binding, or through ``importlib``/``__import__`` calls, is not seen.
The graph is built once per :func:`run_stages` call, each file read and parsed once (about
25 ms for all the analysis stages, mostly the parsing).
"""

from __future__ import annotations

import argparse
import ast
import datetime as dt
import hashlib
import importlib.machinery
import importlib.util
import inspect
import json
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from importlib.machinery import ModuleSpec
from pathlib import Path
from typing import Any

import duckdb

from pipeline import __version__, tables
from pipeline.config import Config, config_json, config_to_dict, load_config
from pipeline.errors import ConfigError, InputError
from pipeline.export import export_model, stored_config
from pipeline.model.io import existing_model
from pipeline.parquet import FRAME_TABLES, export_parquet
from pipeline.stages import REGISTRY
from pipeline.stages.base import IngestStage, Recordings, Stage
from pipeline.stages.ingest import cli_executor, exit_on_sigterm, ingest_options
from pipeline.store import (
    dataset_paths,
    ensure_run_config,
    ensure_stage_runs,
    has_table,
    open_database,
    remove_stale_temps,
    store_run_config,
)


@dataclass(frozen=True)
class StageReport:
    """What happened to one stage in one run.

    ``summary`` is ingest's own account (its ``format()``); "" for the analysis stages.
    """

    name: str
    skipped: bool
    rows: dict[str, int]
    duration_s: float
    input_hash: str
    summary: str = ""


def content_fingerprint(con: duckdb.DuckDBPyConnection, name: str) -> str:
    """Content fingerprint of a table or view: columns, types, row count and Σ hash(row).

    Independent of row order and of how the rows are stored; any changed value, added or
    removed row changes it.
    """
    columns = _columns(con, name)
    count, total = con.execute(
        f'SELECT count(*), coalesce(sum(hash(t)::HUGEINT), 0) FROM "{name}" t').fetchone() \
        or (0, 0)
    return json.dumps([columns, int(count), str(total)])


def _columns(con: duckdb.DuckDBPyConnection, name: str) -> list[tuple[str, str]]:
    columns = con.execute(
        "SELECT column_name, data_type FROM information_schema.columns "
        "WHERE table_name = ? ORDER BY ordinal_position", [name]).fetchall()
    if not columns:
        raise KeyError(name)
    return columns


def table_fingerprint(con: duckdb.DuckDBPyConnection, name: str) -> str:
    """The fingerprint of a stage's input table: changes whenever its content does.

    :func:`content_fingerprint`, except for a per-frame view over Parquet files
    (:func:`pipeline.store.dataset_paths`): its columns and sorted file list, without
    reading a row (each file is named by the sha256 of its bytes, so the list changes
    whenever a row does).
    """
    paths = dataset_paths(con, name)
    if paths is None:
        return content_fingerprint(con, name)
    return json.dumps([_columns(con, name), "parquet",
                       hashlib.sha256(json.dumps(paths).encode()).hexdigest()])


def _module_source(path: str) -> bytes:
    """The bytes of a module's file (one place, so a test can show the graph a changed file)."""
    return Path(path).read_bytes()


def _absolute_name(module: str | None, level: int, package: str) -> str | None:
    """Absolute name of ``from {'.' * level}{module} import …`` written in ``package``."""
    if level == 0:
        return module
    parts = package.split(".") if package else []
    if level - 1 >= len(parts):
        return None  # beyond the top-level package: an error at import time
    base = ".".join(parts[:len(parts) - (level - 1)])
    return f"{base}.{module}" if module else base


def _statements(body: list[ast.stmt]) -> Iterator[ast.stmt]:
    """Every statement in ``body`` and in the blocks nested in it, depth first.

    Functions, classes, if, try/except, with, loops and match cases are entered; expressions
    are not (an import is always a statement), which halves the walk against ``ast.walk``.
    """
    todo = list(reversed(body))
    while todo:
        node = todo.pop()
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            block = getattr(node, field, None)
            if isinstance(block, list):
                todo.extend(reversed(block))


#: import statements of each module file parsed so far, by the sha256 of its bytes
_IMPORT_STATEMENTS: dict[str, tuple[ast.Import | ast.ImportFrom, ...]] = {}


def _import_statements(key: str, source: bytes, origin: str
                       ) -> tuple[ast.Import | ast.ImportFrom, ...]:
    """The ``import`` and ``from … import`` statements of a module's source, at any depth.

    ``key`` is the sha256 of ``source``. Parsed once per file content in a process: a stage's
    code key is asked for on every run, and parsing is most of its cost.
    """
    if key not in _IMPORT_STATEMENTS:
        try:
            tree = ast.parse(source, filename=origin)
        except SyntaxError:
            tree = ast.Module(body=[], type_ignores=[])
        _IMPORT_STATEMENTS[key] = tuple(node for node in _statements(tree.body)
                                        if isinstance(node, ast.Import | ast.ImportFrom))
    return _IMPORT_STATEMENTS[key]


class ImportGraph:
    """Static import graph of the modules of one package, each file read and parsed once.

    Module files are found with :func:`importlib.util.find_spec` for the top-level package
    and :meth:`importlib.machinery.PathFinder.find_spec` on the parent's search path for
    submodules, so that resolving a name never imports (runs) a module. The rule for the
    edges is in the module docstring.

    Parameters
    ----------
    root
        Top-level package whose modules are followed; imports outside it are ignored.
    """

    def __init__(self, root: str = "pipeline") -> None:
        self.root = root
        self._specs: dict[str, ModuleSpec | None] = {}
        self._origins: dict[str, str | None] = {}
        self._edges: dict[str, frozenset[str]] = {}
        self._digests: dict[str, str] = {}

    def _in_root(self, name: str) -> bool:
        return name == self.root or name.startswith(self.root + ".")

    def spec(self, name: str) -> ModuleSpec | None:
        """The module's spec, or None when ``name`` is not a module (e.g. a class)."""
        if name not in self._specs:
            parent = name.rpartition(".")[0]
            found: ModuleSpec | None = None
            if not parent:
                try:
                    found = importlib.util.find_spec(name)
                except (ImportError, ValueError):
                    found = None
            else:
                parent_spec = self.spec(parent)
                locations = None if parent_spec is None else \
                    parent_spec.submodule_search_locations
                if locations is not None:
                    found = importlib.machinery.PathFinder.find_spec(name, list(locations))
            self._specs[name] = found
        return self._specs[name]

    def _origin(self, name: str) -> str | None:
        if name not in self._origins:
            spec = self.spec(name)
            self._origins[name] = spec.origin if spec is not None and spec.has_location \
                else None
        return self._origins[name]

    def imports(self, name: str) -> frozenset[str]:
        """The modules of ``root`` that module ``name`` imports directly."""
        if name in self._edges:
            return self._edges[name]
        origin = self._origin(name)
        edges: set[str] = set()
        if origin is not None and origin.endswith(".py"):
            is_package = Path(origin).name == "__init__.py"
            package = name if is_package else name.rpartition(".")[0]

            def own_submodule(candidate: str) -> bool:
                return is_package and candidate.rpartition(".")[0] == name

            source = _module_source(origin)
            digest = hashlib.sha256(source).hexdigest()
            self._digests.setdefault(name, digest)  # read once for both
            for node in _import_statements(digest, source, origin):
                if isinstance(node, ast.Import):
                    edges.update(a.name for a in node.names
                                 if self._in_root(a.name) and not own_submodule(a.name))
                elif isinstance(node, ast.ImportFrom):
                    base = _absolute_name(node.module, node.level, package)
                    if base is None or not self._in_root(base):
                        continue
                    edges.add(base)
                    for alias in node.names:
                        sub = f"{base}.{alias.name}"
                        if alias.name != "*" and not own_submodule(sub) \
                                and self.spec(sub) is not None:
                            edges.add(sub)
        edges.discard(name)
        self._edges[name] = frozenset(edges)
        return self._edges[name]

    def closure(self, name: str, origin: str | None = None) -> frozenset[str]:
        """``name`` and every module of ``root`` it depends on, transitively.

        ``origin`` is the start module's file when it is not found on the import path (a
        module run as a script, a test module).
        """
        if origin is not None:
            self._origins.setdefault(name, origin)
        seen = {name}
        todo = [name]
        while todo:
            for dep in self.imports(todo.pop()):
                if dep not in seen:
                    seen.add(dep)
                    todo.append(dep)
        return frozenset(seen)

    def module_sha256(self, name: str) -> str:
        """sha256 of one module's file bytes ("" for a module without a file)."""
        if name not in self._digests:
            origin = self._origin(name)
            self._digests[name] = "" if origin is None else \
                hashlib.sha256(_module_source(origin)).hexdigest()
        return self._digests[name]

    def code_sha256(self, name: str, origin: str | None = None) -> str:
        """sha256 of the sorted (module name, file sha256) pairs of :meth:`closure`."""
        pairs = sorted((m, self.module_sha256(m)) for m in self.closure(name, origin))
        return hashlib.sha256(json.dumps(pairs).encode()).hexdigest()


def stage_code_sha256(stage: Stage | IngestStage, graph: ImportGraph | None = None) -> str:
    """Code key of a stage: its function's module and every ``pipeline`` module it imports."""
    function = stage.ingest if isinstance(stage, IngestStage) else stage.compute
    module = inspect.getmodule(function)
    if module is None:  # pragma: no cover - built-in or generated callables
        return ""
    graph = graph if graph is not None else ImportGraph()
    return graph.code_sha256(module.__name__, getattr(module, "__file__", None))


def stage_input_hash(stage: Stage, fingerprints: dict[str, str], config: Config,
                     graph: ImportGraph | None = None) -> str:
    """sha256 of a stage's name, code, the pipeline version, its inputs' and config's content.

    ``graph`` is the run's import graph (a new one when not given).
    """
    payload = {
        "stage": stage.name, "pipeline_version": __version__,
        "code": stage_code_sha256(stage, graph),
        "reads": {t: fingerprints[t] for t in stage.reads},
        "config": {s: config_json(config, s) for s in stage.config_sections},
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def _existing_tables(con: duckdb.DuckDBPyConnection) -> set[str]:
    return {n for (n,) in con.execute("SELECT table_name FROM information_schema.tables"
                                      ).fetchall()}


def _row_counts(con: duckdb.DuckDBPyConnection, names: Sequence[str]) -> dict[str, int]:
    return {n: int((con.execute(f'SELECT count(*) FROM "{n}"').fetchone() or (0,))[0])
            for n in names}


def _ingest(stage: IngestStage, con: duckdb.DuckDBPyConnection, config: Config,
            recordings: Recordings | None, workers: int | None, progress: bool,
            db_path: str, options: Mapping[str, Any]) -> StageReport:
    """Stage 0 on the run's recordings (it skips unchanged files by itself)."""
    if recordings is None:
        raise InputError(db_path, f"stage {stage.name!r} needs recordings: give the run "
                                  "a Recordings (hamp run --raw)")
    start = time.perf_counter()
    summary = stage.ingest(recordings, con, config, workers=workers, progress=progress,
                           **options)
    elapsed = time.perf_counter() - start
    return StageReport(stage.name, False, _row_counts(con, stage.writes), elapsed, "",
                       summary.format())


class _Run:
    """The state of one :func:`run_stages` call: stored hashes, table fingerprints, graph."""

    def __init__(self, con: duckdb.DuckDBPyConnection, config: Config, force: bool,
                 db_path: str) -> None:
        self.con, self.config, self.force, self.db_path = con, config, force, db_path
        ensure_stage_runs(con)
        ensure_run_config(con)
        self.last = dict(con.execute(f"SELECT stage, input_hash FROM {tables.STAGE_RUNS}"
                                     ).fetchall())
        self.graph = ImportGraph()  # read once per run: an edit between runs is seen next
        self.fingerprints: dict[str, str] = {}

    def input_hash(self, stage: Stage) -> str:
        """The stage's input hash; InputError when it reads a table nobody wrote."""
        existing = _existing_tables(self.con)
        for name in stage.reads:
            if name not in existing:
                raise InputError(self.db_path, f"stage {stage.name!r} reads table {name!r}, "
                                               "which neither ingest nor an earlier stage "
                                               "wrote")
            if name not in self.fingerprints:
                self.fingerprints[name] = table_fingerprint(self.con, name)
        return stage_input_hash(stage, self.fingerprints, self.config, self.graph)

    def stage(self, stage: Stage) -> StageReport:
        """Skip the stage when unchanged, else run it and record the run.

        Unchanged: its hash is the stored one and its outputs exist. Run: inputs read,
        computed, outputs and its ``stage_runs`` row written in one transaction.
        """
        digest = self.input_hash(stage)
        present = set(stage.writes) <= _existing_tables(self.con)
        if not self.force and self.last.get(stage.name) == digest and present:
            return StageReport(stage.name, True, _row_counts(self.con, stage.writes), 0.0,
                               digest)
        start = time.perf_counter()

        def record(rows: dict[str, int]) -> None:
            self.con.execute(
                f"INSERT OR REPLACE INTO {tables.STAGE_RUNS} VALUES (?, ?, ?, ?, ?)",
                [stage.name, digest, json.dumps(rows, sort_keys=True),
                 time.perf_counter() - start, dt.datetime.now(tz=dt.UTC).replace(tzinfo=None)])

        rows = stage.run(self.con, self.config, before_commit=record)
        return StageReport(stage.name, False, rows, time.perf_counter() - start, digest)

    def written(self, stage: Stage | IngestStage) -> None:
        """Forget the fingerprints of the tables the stage wrote (their content may differ)."""
        for name in stage.writes:
            self.fingerprints.pop(name, None)


def run_stages(con: duckdb.DuckDBPyConnection, config: Config,
               stages: Sequence[Stage | IngestStage] = REGISTRY, *,
               recordings: Recordings | None = None, force: bool = False,
               db_path: str = "", log: Callable[[str], None] | None = None,
               workers: int | None = None, progress: bool = True,
               ingest_options: Mapping[str, Any] | None = None) -> list[StageReport]:
    """Run ``stages`` in order: ingest from ``recordings``, the others skipped when unchanged.

    Parameters
    ----------
    con
        The database; ``duckdb.connect()`` for an in-memory run.
    stages
        Stages of the registry, in order (default: all of :data:`pipeline.stages.REGISTRY`).
    recordings
        Ingest's input; needed when ``stages`` holds the ingest stage.
    workers, progress
        Ingest's process pool size (default ``[ingest] workers``) and progress bar.
    ingest_options
        Further keyword arguments of the ingest stage's function (for the registry's:
        ``allow_outside_raw``, ``prune``, ``max_removed_share``, ``require_recordings`` of
        :func:`pipeline.stages.ingest.ingest_recordings`).

    Raises
    ------
    InputError
        When a stage reads a table that neither ingest nor an earlier stage wrote, or the
        ingest stage is given no recordings.
    """
    run = _Run(con, config, force, db_path)
    reports: list[StageReport] = []
    for stage in stages:
        if isinstance(stage, IngestStage):
            report = _ingest(stage, con, config, recordings, workers, progress, db_path,
                             ingest_options or {})
        else:
            report = run.stage(stage)
        run.written(stage)
        reports.append(report)
        if log is not None:
            log(format_report(report))
    return reports


def format_report(report: StageReport) -> str:
    """One printed line per stage: name, time or 'skipped', rows per written table.

    Ingest prints its time and its own summary instead of the row counts.
    """
    if report.summary:
        return f"  {report.name:<11} {report.duration_s:7.2f} s   {report.summary}"
    rows = ", ".join(f"{name} {count:,}" for name, count in report.rows.items())
    when = "skipped (inputs unchanged)" if report.skipped else f"{report.duration_s:7.2f} s"
    return f"  {report.name:<11} {when:<27} {rows}"


def cli_run(args: argparse.Namespace) -> int:
    """``hamp run``: every stage (ingest of ``--raw`` first) into ``--db``, then ``--model``.

    Refused with nothing changed (:class:`~pipeline.errors.HampError`, exit 2): a ``--model``
    that names a file other than a model, a ``--db`` that is not a DuckDB database or is in
    use, a ``--raw`` without recordings or one that would remove too many stored trials
    (``--prune``, ``--max-removed-share``). A model with tasks is not replaced by one
    without unless ``--force``. Temporary files of interrupted writes of the database and
    model are removed once the database is open (and so locked).
    """
    config = load_config(args.config)
    db = Path(args.db)
    raw = Path(args.raw)
    existing_model(args.model)  # a file that is not a model: refused before any work
    with exit_on_sigterm(), cli_executor(args, config) as executor:
        db.parent.mkdir(parents=True, exist_ok=True)
        with open_database(db) as con:
            for path in (db, Path(args.model)):
                remove_stale_temps(path)
            run_stages(con, config, recordings=Recordings(raw), force=args.force,
                       db_path=str(db), log=print, workers=executor.workers,
                       progress=not args.no_progress,
                       ingest_options={**ingest_options(args), "executor": executor})
            store_run_config(con, config, raw_dir=str(raw.resolve()))
            choices = movement_choices(con)
            model = export_model(con, args.model, config_to_dict(config), db,
                                 force=args.force)
    if choices:
        print(choices)
    _print_model_summary(model, args.model)
    return 0


def movement_choices(con: duckdb.DuckDBPyConnection) -> str | None:
    """One line: how the analysed movement was chosen where a recording had several.

    From ``movements.selected_by`` of the trials with more than one candidate movement
    (docs/method.md §Movements of a recording); None when no recording had several.
    """
    if not has_table(con, tables.MOVEMENTS):
        return None
    rows = con.execute(f"SELECT selected_by, count(*) FROM {tables.MOVEMENTS} "
                       "WHERE n_submovements > 1 GROUP BY selected_by ORDER BY 2 DESC, 1"
                       ).fetchall()
    if not rows:
        return None
    total = sum(int(n) for _, n in rows)
    counts = ", ".join(f"{how} {n}" for how, n in rows)
    return (f"movements: {total} recordings with several movements, the analysed one chosen "
            f"by {counts} (table submovements, movements.selected_by)")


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

    With ``--parquet DIR`` also every table as Parquet (:mod:`pipeline.parquet`).

    The provenance config is the one ``hamp run`` stored; a ``--config`` that differs from
    it is refused (the tables were computed with the stored one).
    """
    db = Path(args.db)
    if not db.exists():
        raise InputError(str(db), "database not found: run `hamp run` first")
    existing_model(args.model)
    with open_database(db, read_only=True) as con:
        stored = stored_config(con)
        if args.config is not None:
            given = config_to_dict(load_config(args.config))
            if stored is not None and stored != given:
                raise ConfigError(f"{args.config}: differs from the config the database "
                                  f"{db} was analysed with; rerun `hamp run --config`")
            stored = stored or given
        model = export_model(con, args.model, stored or config_to_dict(Config()), db,
                             force=bool(getattr(args, "force", False)))
        parquet = getattr(args, "parquet", None)
        rows = export_parquet(con, parquet) if parquet else None
    _print_model_summary(model, args.model)
    if rows is not None:
        frames = sum(rows.get(t, 0) for t in FRAME_TABLES)
        print(f"parquet {parquet}: {len(rows)} tables, {frames:,} per-frame rows "
              "(partitioned by task and participant)")
    return 0
