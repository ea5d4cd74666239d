"""``hamp compare`` without ``--trial``: a held-out virtual participant, or a stated fallback."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import duckdb
import pandas as pd
import pytest

from pipeline import tables
from pipeline.cli import main
from pipeline.config import Config
from pipeline.evaluation.heldout import HumanTrials, ok_trials, open_heldout, participants

PICKUP_HELD, DELIVERY_HELD = {"P90", "P91", "P92"}, {"D90", "D91", "D92"}


def _db_participants(db: Path) -> set[str]:
    with duckdb.connect(str(db), read_only=True) as con:
        return participants(con)


def test_heldout_set_is_ingested_and_windowed_apart(analysed_set: dict[str, Path]) -> None:
    """The project's ingest + movements stage on RAW/heldout: P90–P92 and D90–D92, 12 reaches
    each, all windows ok; :func:`ok_trials` lists every one of a task, by participant."""
    with open_heldout(analysed_set["raw"] / "heldout", Config()) as con:
        rows = con.execute(f"SELECT t.participant, t.task, m.status FROM {tables.TRIALS} t "
                           f"JOIN {tables.MOVEMENTS} m USING (trial_id)").fetchall()
        listed = {task: ok_trials(con, task) for task in ("pickup", "delivery")}
    assert {(p, t) for p, t, _ in rows} == {(p, "pickup") for p in PICKUP_HELD} | {
        (p, "delivery") for p in DELIVERY_HELD}
    assert len(rows) == 72 and {s for _, _, s in rows} == {"ok"}
    assert [len(v) for v in listed.values()] == [36, 36]
    assert [p for _, p in listed["pickup"]] == sorted(p for _, p in listed["pickup"])
    assert not (PICKUP_HELD | DELIVERY_HELD) & _db_participants(analysed_set["db"])


def test_compare_without_trial_uses_a_heldout_trial(analysed_set: dict[str, Path], tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    code = main(["compare", "--db", str(analysed_set["db"]), "--model", str(analysed_set["model"]),
                 "--raw", str(analysed_set["raw"]), "--out", str(out)])
    text = capsys.readouterr()
    assert code == 0, text.err
    metrics = pd.read_csv(out / "comparison.csv")
    in_db = _db_participants(analysed_set["db"])
    assert set(metrics["task"]) == {"pickup", "delivery"}
    assert set(metrics["participant"]) == {"P92", "D92"}  # the last held-out ids
    assert not set(metrics["participant"]) & in_db  # not among the fitted participants
    assert metrics["held_out"].all()
    with duckdb.connect(str(analysed_set["db"]), read_only=True) as con:  # nor its trials
        known = {t for (t,) in con.execute(f"SELECT trial_id FROM {tables.TRIALS}").fetchall()}
    assert not set(metrics["trial_id"]) & known
    summary = json.loads((out / "comparison.json").read_text(encoding="utf-8"))
    for task, pid in (("pickup", "P92"), ("delivery", "D92")):
        human = summary[task]["human"]
        assert (human["participant"], human["held_out"]) == (pid, True)
        assert Path(human["origin"]) == analysed_set["raw"] / "heldout"
    assert "held-out participant P92" in text.out and "NOT held out" not in text.out
    for task in ("pickup", "delivery"):  # the placement fitted on the task's held-out set
        placement = summary[task]["mapping"]["placement"]
        assert placement["fitted"] and placement["n_reaches"] == 36


def test_compare_falls_back_and_says_the_trial_was_fitted(analysed_set: dict[str, Path],
                                                          tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    """No RAW/heldout (a user's own data): today's rule on the database, said so."""
    raw = tmp_path / "raw_without_heldout"
    raw.mkdir()
    shutil.copy(analysed_set["raw"] / "manifest.csv", raw / "manifest.csv")
    out = tmp_path / "cmp"
    code = main(["compare", "--db", str(analysed_set["db"]), "--model", str(analysed_set["model"]),
                 "--raw", str(raw), "--task", "delivery", "--out", str(out)])
    text = capsys.readouterr()
    assert code == 0, text.err
    metrics = pd.read_csv(out / "comparison.csv")
    assert set(metrics["participant"]) == {"D02"}  # the last participant id of the database
    assert not metrics["held_out"].any()
    assert "NOT held out" in text.out and "part of the data the model was fitted on" in text.out
    human = json.loads((out / "comparison.json").read_text(encoding="utf-8"))["delivery"]["human"]
    assert human["held_out"] is False and "fitted" in human["note"]


def test_given_trial_keeps_the_database_behaviour(analysed_set: dict[str, Path], tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    with duckdb.connect(str(analysed_set["db"]), read_only=True) as con:
        trial_id, pid = con.execute(
            f"SELECT t.trial_id, t.participant FROM {tables.TRIALS} t JOIN {tables.MOVEMENTS} "
            "m USING (trial_id) WHERE m.status = 'ok' AND t.task = 'delivery' "
            "ORDER BY t.trial_id LIMIT 1").fetchone()
    out = tmp_path / "cmp"
    code = main(["compare", "--db", str(analysed_set["db"]), "--model", str(analysed_set["model"]),
                 "--raw", str(analysed_set["raw"]), "--trial", trial_id, "--out", str(out)])
    text = capsys.readouterr()
    assert code == 0, text.err
    metrics = pd.read_csv(out / "comparison.csv")
    assert set(metrics["trial_id"]) == {trial_id} and set(metrics["participant"]) == {pid}
    assert not metrics["held_out"].any() and "--trial" in text.out


def test_heldout_folder_without_a_usable_task_falls_back_per_task(analysed_set: dict[str, Path],
                                                                  tmp_path: Path) -> None:
    """A heldout/ folder whose delivery file cannot be read: pick-up held out, delivery from
    the database with the reason."""
    raw = tmp_path / "raw"
    shutil.copytree(analysed_set["raw"] / "heldout", raw / "heldout")
    for pid in DELIVERY_HELD:
        for bvh in (raw / "heldout" / pid).rglob("*.bvh"):
            bvh.write_text("not a BVH file\n", encoding="utf-8")
    with duckdb.connect(str(analysed_set["db"]), read_only=True) as con:
        with HumanTrials(con, raw, "db") as chooser:
            pick_con, pick = chooser.choose("pickup")
            deliv_con, deliv = chooser.choose("delivery")
            assert pick_con is chooser.heldout_con and deliv_con is con
    assert (pick.participant, pick.held_out) == ("P92", True)
    assert (deliv.participant, deliv.held_out) == ("D02", False)
    assert "has no ok delivery movement" in deliv.note and "fitted on" in deliv.note
