"""The comparison's default human trials: held out from the fitted data when possible.

``hamp synth`` writes extra virtual participants per task into ``RAW/heldout/`` with their
own ``manifest.csv`` (never named by ``RAW/manifest.csv``, so never analysed). Without
``--trial``, ``hamp compare`` and ``hamp report`` run the registry's ingest and movements
stages on those files through the runner, into an in-memory DuckDB (with the config the
main database was analysed with), and take one trial per task from there (``--all``: every
ok trial, :func:`ok_trials`). Without that folder (a user's own recordings) they fall back
to a trial of the analysed database and say that it was part of the data the model was
fitted on.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import duckdb

from pipeline import tables
from pipeline.config import Config, config_from_dict
from pipeline.errors import InputError
from pipeline.io.manifest import HELDOUT_DIR


@dataclass(frozen=True)
class HumanChoice:
    """Which human trial a comparison uses, where it comes from, and whether it is held out."""

    task: str
    trial_id: str
    participant: str
    held_out: bool
    origin: str  # the held-out folder, or the analysed database
    note: str  # one sentence for the command's output and the report

    def as_dict(self) -> dict[str, Any]:
        """JSON-able fields."""
        return asdict(self)


def heldout_folder(raw_dir: str | Path) -> Path | None:
    """``RAW/heldout`` when it has a ``manifest.csv``, else None."""
    folder = Path(raw_dir) / HELDOUT_DIR
    return folder if (folder / "manifest.csv").is_file() else None


def analysis_config(con: duckdb.DuckDBPyConnection) -> Config:
    """The config ``hamp run`` stored in the database (defaults when none is stored)."""
    from pipeline.export import stored_config

    stored = stored_config(con)
    return Config() if stored is None else config_from_dict(stored, "run_config of the database")


def open_heldout(folder: str | Path, config: Config) -> duckdb.DuckDBPyConnection:
    """An in-memory DuckDB with ``trials``, ``arm_frames`` and ``movements`` of ``folder``.

    The registry's ingest (one process) and movements stages through
    :func:`pipeline.runner.run_stages`, as ``hamp run`` runs them, on the held-out
    manifest's recordings only.
    """
    from pipeline.runner import run_stages
    from pipeline.stages import INGEST, Recordings
    from pipeline.stages.movements import STAGE as MOVEMENTS

    con = duckdb.connect(":memory:")
    try:
        run_stages(con, config, (INGEST, MOVEMENTS), recordings=Recordings(Path(folder)),
                   workers=1, progress=False)
    except BaseException:
        con.close()
        raise
    return con


def first_ok_trial(con: duckdb.DuckDBPyConnection, task: str) -> tuple[str, str] | None:
    """(trial_id, participant) of the comparison's trial of a task, or None.

    The participant whose id sorts last, its first ok movement by start, target, repetition
    and trial id (on the held-out set: the held-out participant of the task).
    """
    row = con.execute(
        f"SELECT t.trial_id, t.participant FROM {tables.TRIALS} t "
        f"JOIN {tables.MOVEMENTS} m USING (trial_id) WHERE m.status = 'ok' AND t.task = ? "
        "ORDER BY t.participant DESC, t.start_id, t.target_id, t.repetition, t.trial_id "
        "LIMIT 1", [task]).fetchone()
    return None if row is None else (str(row[0]), str(row[1]))


def ok_trials(con: duckdb.DuckDBPyConnection, task: str) -> list[tuple[str, str]]:
    """(trial_id, participant) of every ok movement of a task.

    Ordered by participant, start, target, repetition and trial id.
    """
    rows = con.execute(
        f"SELECT t.trial_id, t.participant FROM {tables.TRIALS} t "
        f"JOIN {tables.MOVEMENTS} m USING (trial_id) WHERE m.status = 'ok' AND t.task = ? "
        "ORDER BY t.participant, t.start_id, t.target_id, t.repetition, t.trial_id",
        [task]).fetchall()
    return [(str(trial_id), str(pid)) for trial_id, pid in rows]


def participants(con: duckdb.DuckDBPyConnection) -> set[str]:
    """Distinct participant ids of the ``trials`` table."""
    return {str(p) for (p,) in con.execute(
        f"SELECT DISTINCT participant FROM {tables.TRIALS} WHERE participant IS NOT NULL"
    ).fetchall()}


class HumanTrials:
    """Default human trials per task; a context manager owning the held-out database.

    Parameters
    ----------
    con
        The analysed (main) database.
    raw_dir
        The data-set root; its ``heldout/`` folder is used when it has a manifest.
    source
        Name of the main database in messages.
    """

    def __init__(self, con: duckdb.DuckDBPyConnection, raw_dir: str | Path, source: str = ""
                 ) -> None:
        self.con = con
        self.raw_dir = Path(raw_dir)
        self.source = source
        self.folder = heldout_folder(raw_dir)
        self.heldout_con: duckdb.DuckDBPyConnection | None = None

    def __enter__(self) -> HumanTrials:
        if self.folder is not None:
            self.heldout_con = open_heldout(self.folder, analysis_config(self.con))
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self.heldout_con is not None:
            self.heldout_con.close()
            self.heldout_con = None

    def trials_con(self, task: str) -> tuple[duckdb.DuckDBPyConnection, str]:
        """The connection the task's human trials come from, and its name in messages.

        The held-out set when it has an ok movement of ``task``, else the analysed database.
        """
        if self.heldout_con is not None and first_ok_trial(self.heldout_con, task):
            return self.heldout_con, str(self.folder)
        return self.con, self.source

    def choose(self, task: str) -> tuple[duckdb.DuckDBPyConnection, HumanChoice]:
        """The connection holding the task's human trial and what was chosen.

        Raises
        ------
        InputError
            When neither the held-out set nor the database has an ok movement of ``task``.
        """
        why_not = f"no {self.raw_dir / HELDOUT_DIR / 'manifest.csv'}"
        if self.heldout_con is not None:
            found = first_ok_trial(self.heldout_con, task)
            if found is not None:
                trial_id, pid = found
                fitted = pid in participants(self.con)
                note = (f"held-out participant {pid} ({self.folder}): not in the analysed "
                        "database, so not part of the data the model was fitted on")
                if fitted:
                    note = (f"participant {pid} of {self.folder} is also in the analysed "
                            "database: this trial's person was part of the fitted data")
                return self.heldout_con, HumanChoice(task, trial_id, pid, not fitted,
                                                     str(self.folder), note)
            why_not = f"{self.folder} has no ok {task} movement"
        found = first_ok_trial(self.con, task)
        if found is None:
            raise InputError(self.source, f"no ok {task} movement in the database ({why_not})")
        trial_id, pid = found
        return self.con, HumanChoice(
            task, trial_id, pid, False, self.source or "the analysed database",
            f"NOT held out: {why_not}, so trial {trial_id} (participant {pid}) is taken from "
            "the analysed database and was part of the data the model was fitted on")


def given_trial(con: duckdb.DuckDBPyConnection, trial_id: str, source: str) -> HumanChoice:
    """The choice record of a trial named with ``--trial`` (from the analysed database)."""
    row = con.execute(f"SELECT task, participant FROM {tables.TRIALS} WHERE trial_id = ?",
                      [trial_id]).fetchone()
    task, pid = ("", "") if row is None else (str(row[0]), str(row[1]))
    return HumanChoice(task, trial_id, pid, False, source or "the analysed database",
                       f"trial {trial_id} given with --trial, from the analysed database: "
                       "part of the data the model was fitted on")
