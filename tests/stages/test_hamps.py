"""HAMPs per trial and scope with primitive durations, and their frequency tables."""

from __future__ import annotations

import duckdb
import numpy as np
import pandas as pd

from pipeline import tables
from pipeline.config import Config
from pipeline.stages import hamps as hamps_stage
from pipeline.stages import movements as movements_stage
from pipeline.stages import primitives as primitives_stage
from pipeline.stages.hamps import compute_hamps, hamp_frequencies
from tests.stages.test_movements import make_trial_frames, make_trials


def _segments(rows):
    """rows: (trial, scope, [(primitive, duration_s), ...])."""
    out = []
    for trial, scope, segs in rows:
        t = 0.0
        for seq, (prim, dur) in enumerate(segs, start=1):
            out.append({"trial_id": trial, "scope": scope, "seq": seq, "primitive": prim,
                        "t_start_s": t, "t_end_s": t + dur, "duration_s": dur})
            t += dur
    return pd.DataFrame(out)


def test_hamp_strings_durations_and_counts():
    seg = _segments([
        ("a", "whole", [("ΦPO", 0.6), ("PO", 0.3)]),
        ("a", "1", [("ΦPO", 0.45)]),
        ("a", "2", [("ΦPO", 0.15), ("PO", 0.3)]),
        ("b", "whole", [("P", 0.1), ("ΦPO", 0.5), ("PO", 0.2)]),
        ("c", "whole", [(None, 0.4)]),  # nothing ever active: no HAMP
    ])
    mv = pd.DataFrame({"trial_id": ["a", "b", "c"], "participant": "p1", "task": "pickup"})
    res = compute_hamps(seg, mv)
    h = res.hamps.set_index(["trial_id", "scope"])
    assert h.loc[("a", "whole"), "hamp"] == "ΦPO-PO"
    assert h.loc[("a", "2"), "hamp"] == "ΦPO-PO"
    assert h.loc[("b", "whole"), "hamp"] == "P-ΦPO-PO"
    assert h.loc[("b", "whole"), "n_primitives"] == 3
    np.testing.assert_allclose(h.loc[("b", "whole"), "durations_s"], [0.1, 0.5, 0.2])
    np.testing.assert_allclose(h.loc[("a", "whole"), "duration_s"], 0.9)
    assert ("c", "whole") not in h.index
    assert list(res.hamps["scope"][res.hamps["trial_id"] == "a"]) == ["whole", "1", "2"]
    assert list(res.hamps.columns) == list(tables.HAMPS_COLUMNS)


def test_frequency_table_counts_ranks_and_distinct():
    h = pd.DataFrame({
        "task": ["pickup"] * 5 + ["delivery"] * 2 + [None],
        "scope": ["1"] * 5 + ["1", "1", "1"],
        "hamp": ["ΦPO", "ΦPO", "P-ΦPO", "ΦPO", "ΦP-ΦPO", "PO-ΦPO", "PO-ΦPO", "ΦPO"],
    })
    f = hamp_frequencies(h)
    p = f[f["task"] == "pickup"].set_index("hamp")
    assert p.loc["ΦPO", "count"] == 3 and p.loc["ΦPO", "rank"] == 1
    np.testing.assert_allclose(p.loc["ΦPO", "frequency"], 0.6)
    # ties ranked alphabetically: "P-ΦPO" < "ΦP-ΦPO"
    assert p.loc["P-ΦPO", "rank"] == 2 and p.loc["ΦP-ΦPO", "rank"] == 3
    assert (p["n_distinct"] == 3).all() and (p["n_trials"] == 5).all()
    d = f[f["task"] == "delivery"]
    assert d["count"].tolist() == [2] and d["n_trials"].tolist() == [2]  # no-task trial left out
    np.testing.assert_allclose(f.groupby(["task", "scope"])["frequency"].sum(), 1.0)
    assert list(f.columns) == list(tables.HAMP_FREQUENCIES_COLUMNS)


def _store_with(frames, trials):
    con = duckdb.connect(":memory:")
    con.register("t", trials.assign(status="ok"))
    con.execute(f"CREATE TABLE {tables.TRIALS} AS SELECT * FROM t")
    con.register("f", frames)
    con.execute(f"CREATE TABLE {tables.ARM_FRAMES} AS SELECT * FROM f")
    return con


def test_planted_patterns_are_counted_end_to_end():
    # three early-swivel reaches (ΦPO-PO) and one late-swivel reach (PO-ΦPO)
    frames = pd.concat([
        make_trial_frames("e1", T_s=0.8, phi=(0.0, 0.7, 0.6)),
        make_trial_frames("e2", T_s=1.0, phi=(0.0, 0.6, 0.5)),
        make_trial_frames("e3", T_s=0.9, phi=(0.0, 0.75, 0.4)),
        make_trial_frames("l1", T_s=1.0, phi=(0.3, 0.7, 0.6)),
    ])
    con = _store_with(frames, make_trials(["e1", "e2", "e3", "l1"]))
    for stage in (movements_stage.STAGE, primitives_stage.STAGE, hamps_stage.STAGE):
        stage.run(con, Config())
    got = con.execute(f"SELECT scope, hamp, count, frequency, rank FROM "
                      f"{tables.HAMP_FREQUENCIES} WHERE scope = 'whole' ORDER BY rank").fetchall()
    assert [(g[1], g[2], g[4]) for g in got] == [("ΦPO-PO", 3, 1), ("PO-ΦPO", 1, 2)]
    np.testing.assert_allclose([g[3] for g in got], [0.75, 0.25])
    phase1 = con.execute(f"SELECT hamp, count FROM {tables.HAMP_FREQUENCIES} "
                         "WHERE scope = '1' ORDER BY rank").fetchall()
    assert phase1 == [("ΦPO", 3), ("PO-ΦPO", 1)]
    durs = con.execute(f"SELECT durations_s, duration_s FROM {tables.HAMPS} "
                       "WHERE trial_id = 'e1' AND scope = 'whole'").fetchone()
    np.testing.assert_allclose(durs[0], [0.7 * 0.8, 0.3 * 0.8], atol=0.02)
    np.testing.assert_allclose(sum(durs[0]), durs[1], rtol=1e-12)


def test_no_usable_trial_gives_empty_typed_tables():
    from pipeline.stages import mpcsi as mpcsi_stage

    con = _store_with(make_trial_frames("still", A_m=0.001), make_trials(["still"]))
    for stage in (movements_stage.STAGE, primitives_stage.STAGE, hamps_stage.STAGE,
                  mpcsi_stage.STAGE):
        stage.run(con, Config())
    assert con.execute(f"SELECT status FROM {tables.MOVEMENTS}").fetchall() == [("no_movement",)]
    types = dict(con.execute(f"SELECT column_name, data_type FROM information_schema.columns "
                             f"WHERE table_name = '{tables.HAMPS}'").fetchall())
    assert types["durations_s"] == "DOUBLE[]" and types["hamp"] == "VARCHAR"
    for name in (tables.SEGMENTS, tables.HAMPS, tables.HAMP_FREQUENCIES, tables.MPCSI_MEANS):
        assert con.execute(f"SELECT count(*) FROM {name}").fetchone() == (0,)


def test_frequency_rows_in_task_then_scope_order_and_other_gaps_ignored():
    """Rows sorted by task (alphabetical), scope in the vocabulary's order (whole, 1, 2) and
    rank; only a missing task or HAMP leaves a trial out (a missing participant does not)."""
    h = pd.DataFrame({
        "task": ["pickup", "pickup", "delivery", "delivery", "pickup", "delivery", "pickup"],
        "scope": ["2", "whole", "1", "whole", "1", "whole", "2"],
        "hamp": ["P", "ΦPO", "P", "ΦP", "PO", "ΦP", "P"],
        "participant": ["p1", None, "p1", "p1", "p2", None, "p3"],
    })
    f = hamp_frequencies(h)
    # scope order is not count order: pick-up phase 2 has the most trials but comes last
    assert list(zip(f["task"], f["scope"], strict=True)) == [
        ("delivery", "whole"), ("delivery", "1"),
        ("pickup", "whole"), ("pickup", "1"), ("pickup", "2")]
    # delivery/whole: both "ΦP" trials are counted although one has no participant
    assert f["count"].tolist() == [2, 1, 1, 1, 2]
    np.testing.assert_allclose(f["frequency"], 1.0)


def test_hamps_keep_trials_without_movement_info_and_integer_counts():
    """A trial with segments but no ``movements`` row keeps its HAMP (task missing, so the
    frequency table leaves it out); ``n_primitives`` is an integer column; a segment's other
    columns do not decide whether it belongs to the HAMP, only its primitive does."""
    seg = _segments([("a", "whole", [("ΦPO", 0.6), ("PO", 0.3)]),
                     ("z", "whole", [("PO", 0.5)])])
    seg.loc[1, "t_start_s"] = np.nan
    mv = pd.DataFrame({"trial_id": ["a"], "participant": "p1", "task": "pickup"})
    res = compute_hamps(seg, mv)
    h = res.hamps.set_index("trial_id")
    assert h.loc["a", "hamp"] == "ΦPO-PO" and h.loc["a", "n_primitives"] == 2
    assert h.loc["z", "hamp"] == "PO" and pd.isna(h.loc["z", "task"])
    assert res.hamps["n_primitives"].dtype == np.int64
    assert res.hamp_frequencies["hamp"].tolist() == ["ΦPO-PO"]
