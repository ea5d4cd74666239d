"""The model file from the analysed tables: ``hamp export`` and ``hamp run``'s end.

:func:`build_model` is pure — DataFrames of the analysis tables in, the model mapping out —
and :func:`export_model` reads the tables from DuckDB and writes the file with
:func:`pipeline.model.write_model` (schema-validated, atomic, deterministic bytes). The
provenance and each task are built as the typed model objects readers parse
(:mod:`pipeline.model.types`) and written with their ``to_json``.

Choices the paper leaves open (docs/decisions.md, "Duration laws, Fitts, posture, export"):
``ranges`` are the medians over participants of their Φ_M and P_M (participants with at
least two ok trials of the task); ``provenance.dataset_sha256`` is the sha256 of the sorted
file hashes of every trial row, one per line; ``n_trials`` counts the trials read,
``n_skipped`` those skipped at ingest. A task the data cannot support says so in ``status``
(``ok``, ``partial``, ``insufficient_data``) and ``reasons``; unfitted numbers are null.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import duckdb
import pandas as pd

from pipeline import __version__, tables
from pipeline.domain.vocabulary import SCOPES, TASKS, analysed_statuses
from pipeline.errors import InputError, ModelError
from pipeline.model import (
    Fitts,
    PhaseModel,
    Phases,
    Provenance,
    Ranges,
    RPhiBand,
    SwivelModel,
    TaskModel,
    write_model,
)
from pipeline.model.io import existing_model
from pipeline.stages import posture

MPCSI_MEANS_PHASE = "phase"  # mpcsi_means names its scope column "phase" (eq. 4-6 wording)

#: tables the model is built from (all written by ``hamp run``)
MODEL_TABLES: tuple[str, ...] = (
    tables.TRIALS, tables.MOVEMENTS, tables.DURATIONS, tables.R_PHI_BANDS,
    tables.R_PHI_SATURATION, tables.FITTS, tables.SWIVEL_MODEL, tables.SWIVEL_MODEL_FIT,
    tables.HAMP_FREQUENCIES, tables.CONNECTION_FREQUENCIES, tables.MPCSI_MEANS,
)


def _num(value: Any) -> float | None:
    """A finite float, or None for NULL / NaN / inf."""
    if value is None or value is pd.NA:
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def dataset_sha256(trials: pd.DataFrame) -> str:
    """sha256 of the trials' file hashes, sorted, one per line (order-free, content-bound)."""
    lines = sorted(str(h) for h in trials["sha256"].dropna())
    return hashlib.sha256("\n".join(lines).encode("ascii")).hexdigest()


def _provenance(trials: pd.DataFrame, config: Mapping[str, Any]) -> Provenance:
    """Where the model came from: the trials analysed and the reasons of the others.

    A ``suspect`` trial counts as analysed under ``[quality] include_suspect``, else among
    the left-out trials with its failed checks as the reason.
    """
    used = trials["status"].isin(
        analysed_statuses(bool(config.get("quality", {}).get("include_suspect"))))
    skipped = trials[~used]
    reasons = skipped["error"].fillna("unknown").astype(str).value_counts()
    return Provenance(dataset_sha256=dataset_sha256(trials),
                      n_trials=int(used.sum()), n_skipped=len(skipped),
                      skipped_reasons={str(k): int(v) for k, v in reasons.items()},
                      config=dict(config))


def _fitts(row: pd.Series | None) -> tuple[Fitts, list[str]]:
    if row is None:
        return (Fitts(a=None, b=None, W_m=0.02, n=0, r2=None, a_ci95=None, b_ci95=None,
                      status="insufficient_data"), ["fitts: no trials"])
    ok = row["status"] == "ok"
    out = Fitts(a=_num(row["a"]), b=_num(row["b"]), W_m=float(row["W_m"]), n=int(row["n"]),
                r2=_num(row["r2"]), status=str(row["status"]),
                a_ci95=(float(row["a_lo"]), float(row["a_hi"])) if ok else None,
                b_ci95=(float(row["b_lo"]), float(row["b_hi"])) if ok else None)
    return out, [] if ok else [f"fitts: {row['reason']}"]


def _ranges(durations: pd.DataFrame) -> Ranges:
    fitted = durations[durations["status"].eq("ok")]
    per_participant = fitted.groupby("participant")[["phi_M_rad", "p_M_m"]].first()
    return Ranges(phi_M_rad=_num(per_participant["phi_M_rad"].median()),
                  p_M_m=_num(per_participant["p_M_m"].median()),
                  n_participants=len(per_participant),
                  statistic="median over participants of their largest change")


def _range_reasons(durations: pd.DataFrame, ranges: Ranges) -> list[str]:
    """Why the ranges Φ_M, P_M are undefined (none when they are defined).

    Names the most common reason of the ``durations`` rows when none is ok (a single trial
    per participant, no R_d because Φ_M = 0, ...), so the model says what is missing.
    """
    if ranges.phi_M_rad is not None and ranges.p_M_m is not None:
        return []
    if durations["status"].eq("ok").any():
        return ["ranges: Φ_M or P_M undefined for every participant with ok durations"]
    reasons = durations["reason"].dropna().astype(str).value_counts()
    detail = f": most trials {reasons.index[0]} ({int(reasons.iloc[0])})" if len(reasons) \
        else ""
    return [f"ranges: no trial with ok durations{detail} (Φ_M, P_M undefined)"]


_SWIVEL_FRAME = ("body frame of the participant: x_f forward, x_l left, x_u up; S shoulder, "
                 "W wrist (docs/architecture.md)")


def _swivel(terms: pd.DataFrame, fit: pd.Series | None) -> tuple[SwivelModel, list[str]]:
    if fit is None or fit["status"] != "ok":
        reason = "no static postures" if fit is None else str(fit["reason"])
        return SwivelModel(form=posture.FORM, inputs=tuple(posture.INPUTS),
                           frame=_SWIVEL_FRAME, status="insufficient_data",
                           coefficients_rad=(), n=0 if fit is None else int(fit["n"])
                           ), [f"swivel_model: {reason}"]
    coef = terms.set_index("term")["coefficient_rad"]
    return SwivelModel(
        form=posture.FORM, inputs=tuple(posture.INPUTS), frame=_SWIVEL_FRAME, status="ok",
        intercept_rad=float(coef["intercept"]),
        coefficients_rad=tuple(float(coef[t]) for t in posture.TERMS[1:]),
        arm_length_m=_num(fit["arm_length_m"]), rms_error_deg=_num(fit["rms_error_deg"]),
        heldout_rms_error_deg=_num(fit["heldout_rms_error_deg"]), n=int(fit["n"])), []


def _decision(sat: pd.Series | None) -> dict[str, Any]:
    """The ``decision_*`` keys of a band: Fig. 8's threshold from its ``r_phi_saturation`` row.

    docs/method.md §Decision thresholds; ``insufficient_data`` without a row.
    """
    if sat is None:
        return {"decision_r_d": None, "decision_r_d_ci95": None,
                "decision_status": "insufficient_data", "decision_reason": "no trials",
                "decision_n": 0}
    lo, hi = _num(sat["decision_r_d_lo"]), _num(sat["decision_r_d_hi"])
    reason = sat["decision_reason"]
    return {"decision_r_d": _num(sat["decision_r_d"]),
            "decision_r_d_ci95": (lo, hi) if lo is not None and hi is not None else None,
            "decision_status": str(sat["decision_status"]),
            "decision_reason": None if pd.isna(reason) else str(reason),
            "decision_n": int(sat["decision_n"])}


def _band(band: pd.DataFrame, sat: pd.Series | None, quantiles: list[float]
          ) -> tuple[RPhiBand, list[str]]:
    band = band.sort_values("knot")
    status = "insufficient_data" if sat is None else str(sat["status"])
    reason = None if sat is None or pd.isna(sat["reason"]) else str(sat["reason"])
    lo, hi = (None, None) if sat is None else (_num(sat["saturation_r_d_lo"]),
                                               _num(sat["saturation_r_d_hi"]))
    out = RPhiBand(
        r_d=tuple(band["r_d"].tolist()), lo=tuple(band["lo"].tolist()),
        median=tuple(band["median"].tolist()), hi=tuple(band["hi"].tolist()),
        quantiles=tuple(quantiles),
        saturation_r_d=None if sat is None else _num(sat["saturation_r_d"]),
        saturation_r_d_ci95=(lo, hi) if lo is not None and hi is not None else None,
        saturation_r_phi=None if sat is None else _num(sat["saturation_r_phi"]),
        status=status, reason=reason, n=0 if sat is None else int(sat["n"]),
        **_decision(sat))
    problems = [] if status in ("ok", "flat", "no_plateau") else \
        [f"r_phi_band: {reason or 'not fitted'}"]
    return out, problems


def _phase(task: str, scope: str, t: Mapping[str, pd.DataFrame], quantiles: list[float]
           ) -> tuple[PhaseModel, list[str]]:
    def rows(name: str, column: str = "scope") -> pd.DataFrame:
        frame = t[name]
        return frame[frame["task"].eq(task) & frame[column].astype(str).eq(scope)]

    freq = rows(tables.HAMP_FREQUENCIES).sort_values(["rank", "hamp"])
    conn = rows(tables.CONNECTION_FREQUENCIES)
    means = rows(tables.MPCSI_MEANS, MPCSI_MEANS_PHASE)
    selected = means[means["selected"].astype(bool)].sort_values(
        ["mean_mpcsi", "hamp"], ascending=[False, True])
    sat = rows(tables.R_PHI_SATURATION)
    band, band_problems = _band(rows(tables.R_PHI_BANDS), sat.iloc[0] if len(sat) else None,
                                quantiles)
    phase = PhaseModel(
        n_distinct_hamps=len(freq),
        hamp_frequencies=dict(zip(freq["hamp"], freq["frequency"].astype(float), strict=True)),
        connection_frequencies=dict(zip(conn["connection"], conn["frequency"].astype(float),
                                        strict=True)),
        mpcsi=dict(zip(means["hamp"], means["mean_mpcsi"].astype(float), strict=True)),
        selected=tuple(selected["hamp"].tolist()), r_phi_band=band)
    problems = band_problems + ([] if len(selected) else ["no HAMP selected (no HAMPs)"])
    return phase, [f"phase {scope}: {p}" for p in problems]


def _duration_ratios(durations: pd.DataFrame) -> dict[str, Any]:
    fitted = durations[durations["status"].isin(["ok", "single_trial", "no_r_d"])]
    return {f"{c}_median": _num(fitted[c].median())
            for c in ("r_phi", "r_p", "r_o", "r_phi1", "r_phi2")}


def build_model(t: Mapping[str, pd.DataFrame], config: Mapping[str, Any]) -> dict[str, Any]:
    """The model mapping (docs/method.md §Model file) from the analysis tables.

    Parameters
    ----------
    t
        Every table of ``MODEL_TABLES`` by name, as DataFrames.
    config
        The effective config (``config_to_dict``), stored in the provenance.

    Returns
    -------
    dict
        ``pipeline_version``, ``provenance`` and ``tasks.<task>`` with ``status``,
        ``reasons``, ``n_trials``, ``fitts``, ``ranges``, ``swivel_model``,
        ``duration_ratios`` and ``phases.<whole|1|2>``; ``schema_version``, ``created`` and
        ``content_sha256`` are stamped by :func:`pipeline.model.write_model`.
    """
    quantiles = [float(q) for q in config.get("bands", {}).get("quantiles", [0.1, 0.5, 0.9])]
    movements = t[tables.MOVEMENTS]
    present = set(movements["task"].dropna().astype(str))
    model_tasks: dict[str, Any] = {}
    for task in (x for x in TASKS if x in present):
        n_ok = int((movements["task"].eq(task) & movements["status"].eq("ok")).sum())
        fitts_rows = t[tables.FITTS][t[tables.FITTS]["task"].eq(task)]
        fitts, reasons = _fitts(fitts_rows.iloc[0] if len(fitts_rows) else None)
        fit_rows = t[tables.SWIVEL_MODEL_FIT][t[tables.SWIVEL_MODEL_FIT]["task"].eq(task)]
        swivel, swivel_reasons = _swivel(t[tables.SWIVEL_MODEL][
            t[tables.SWIVEL_MODEL]["task"].eq(task)], fit_rows.iloc[0] if len(fit_rows) else None)
        durations = t[tables.DURATIONS][t[tables.DURATIONS]["task"].eq(task)]
        ranges = _ranges(durations)
        phases: dict[str, PhaseModel] = {}
        phase_reasons: list[str] = []
        for scope in SCOPES:
            phases[scope], problems = _phase(task, scope, t, quantiles)
            phase_reasons += problems
        range_reasons = _range_reasons(durations, ranges)
        reasons += swivel_reasons + range_reasons + phase_reasons
        status = ("insufficient_data" if n_ok == 0 or fitts.a is None
                  or not any(p.selected for p in phases.values())
                  else "partial" if reasons else "ok")
        model_tasks[task] = TaskModel(
            status=status, reasons=tuple(reasons), n_trials=n_ok, fitts=fitts, ranges=ranges,
            swivel_model=swivel, duration_ratios=_duration_ratios(durations),
            phases=Phases(whole=phases["whole"], phase_1=phases["1"], phase_2=phases["2"]),
        ).to_json()
    return {"pipeline_version": __version__,
            "provenance": _provenance(t[tables.TRIALS], config).to_json(), "tasks": model_tasks}


def read_model_tables(con: duckdb.DuckDBPyConnection, db_path: str | Path = ""
                      ) -> dict[str, pd.DataFrame]:
    """Every table of ``MODEL_TABLES``; a missing one is an :class:`InputError`."""
    existing = {name for (name,) in con.execute(
        "SELECT table_name FROM information_schema.tables").fetchall()}
    missing = [name for name in MODEL_TABLES if name not in existing]
    if missing:
        raise InputError(str(db_path), f"tables {', '.join(missing)} are missing: run "
                                       "`hamp run` on this database first")
    return {name: con.execute(f'SELECT * FROM "{name}"').df() for name in MODEL_TABLES}


def stored_config(con: duckdb.DuckDBPyConnection) -> dict[str, Any] | None:
    """The effective config ``hamp run`` stored in ``run_config``, or None."""
    try:
        row = con.execute(f"SELECT value FROM {tables.RUN_CONFIG} WHERE key = 'config'"
                          ).fetchone()
    except duckdb.CatalogException:  # no run_config table: nothing stored
        return None
    return None if row is None else dict(json.loads(row[0]))


def check_replacement(new: Mapping[str, Any], model_path: str | Path, *,
                      force: bool = False) -> None:
    """Refuse to replace the model at ``model_path`` when the new one would lose every task.

    A model file with tasks is never replaced by one without tasks (an analysis of an empty
    or wrong raw folder) unless ``force``; a file there that is not a model is never
    replaced (:func:`pipeline.model.io.existing_model`).

    Raises
    ------
    ModelError
        Naming the file and the tasks it would lose.
    """
    old = existing_model(model_path)
    old_tasks = old.get("tasks") if old is not None else None
    if force or not isinstance(old_tasks, dict) or not old_tasks or new.get("tasks"):
        return
    raise ModelError(f"{model_path}: not replaced: it has the tasks "
                     f"{', '.join(sorted(map(str, old_tasks)))} and the new model has none "
                     "(rerun with --force to replace it anyway)")


def export_model(con: duckdb.DuckDBPyConnection, model_path: str | Path,
                 config: Mapping[str, Any], db_path: str | Path = "", *,
                 force: bool = False) -> dict[str, Any]:
    """Build the model from the database and write it to ``model_path``; return it.

    :func:`check_replacement` first: a model with tasks is not replaced by one without
    (unless ``force``), a file that is not a model never. A full disk is an
    :class:`~pipeline.errors.InputError` naming the file (the old file is kept).
    """
    model = build_model(read_model_tables(con, db_path), config)
    check_replacement(model, model_path, force=force)
    try:
        return write_model(model, model_path)
    except OSError as exc:
        if exc.errno not in (errno.ENOSPC, errno.EDQUOT):
            raise
        raise InputError(str(model_path), f"disk full ({exc.strerror}): the model file was "
                                          "not replaced; free some space and rerun") from exc
