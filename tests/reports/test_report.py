"""Report figures from hand-made tables, the HTML page, and ``hamp report`` end to end."""

from __future__ import annotations

import argparse
import html as html_lib
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from pipeline.cli import main
from pipeline.reports import figures
from pipeline.reports.cli import cli_main
from pipeline.reports.html import Section, render_index, table_html

RNG = np.random.default_rng(0)


def _png_ok(fig: Figure, path: Path) -> None:
    out = figures.save_figure(fig, path)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 5_000  # a drawn figure, not an empty canvas


@pytest.fixture
def hamp_frequencies() -> pd.DataFrame:
    rows = []
    for task in ("pickup", "delivery"):
        for scope in ("whole", "1", "2"):
            for rank, (hamp, f) in enumerate((("ΦPO-PO", 0.5), ("ΦPO", 0.3), ("PO-ΦPO", 0.2)), 1):
                rows.append({"task": task, "scope": scope, "hamp": hamp, "count": 10 * f,
                             "frequency": f, "rank": rank})
    return pd.DataFrame(rows)


def test_hamp_tables_draw_the_top_rows_in_order(hamp_frequencies: pd.DataFrame,
                                                tmp_path: Path) -> None:
    for name in ("I", "II", "III"):
        fig = figures.plot_hamp_table(hamp_frequencies, name, n=2)
        ax = fig.axes[0]
        labels = [t.get_text() for t in ax.get_yticklabels()]
        assert labels == ["ΦPO-PO", "ΦPO"]  # top two by frequency, most frequent on top
        widths = sorted(p.get_width() for p in ax.patches)
        np.testing.assert_allclose(widths, [30.0, 50.0])  # percent
        _png_ok(fig, tmp_path / f"table_{name}.png")


def test_mpcsi_marks_the_selected_hamp(tmp_path: Path) -> None:
    means = pd.DataFrame([
        {"task": t, "phase": p, "hamp": h, "mean_mpcsi": v, "selected": h == "ΦPO"}
        for t in ("pickup", "delivery") for p in ("1", "2")
        for h, v in (("ΦPO", 0.95), ("PO-ΦPO", 0.9), ("P-ΦPO", 0.8))])
    fig = figures.plot_mpcsi(means)
    ax = fig.axes[0]
    framed = [p.get_linewidth() for p in ax.patches]
    assert framed[0] == pytest.approx(2.5) and all(w < 2.5 for w in framed[1:])
    _png_ok(fig, tmp_path / "fig3.png")


def _durations(n: int = 120) -> pd.DataFrame:
    r_d = RNG.uniform(0.0, 2.5, n)
    return pd.DataFrame({
        "trial_id": [f"t{i}" for i in range(n)], "participant": RNG.choice(["P1", "P2"], n),
        "task": RNG.choice(["pickup", "delivery"], n), "status": "ok",
        "r_phi": np.minimum(0.5 + 0.25 * r_d, 0.92), "r_p": RNG.uniform(0.9, 1.0, n),
        "r_o": RNG.uniform(0.9, 1.0, n), "r_phi1": RNG.uniform(0.8, 1.0, n),
        "r_phi2": RNG.uniform(0.4, 0.8, n), "delta_phi_rad": RNG.uniform(0.0, 1.0, n),
        "r_d": r_d, "r_d1": r_d, "r_d2": r_d})


def test_duration_figures(tmp_path: Path) -> None:
    durations = _durations()
    bands = pd.DataFrame([{"task": t, "scope": s, "knot": k, "r_d": x, "lo": 0.45 + 0.25 * x,
                           "median": 0.5 + 0.25 * x, "hi": 0.55 + 0.25 * x}
                          for t in ("pickup", "delivery") for s in ("whole", "1", "2")
                          for k, x in enumerate(np.linspace(0, 2.5, 6))])
    saturation = pd.DataFrame([{"task": "pickup", "scope": "whole", "saturation_r_d": 1.68,
                                "saturation_r_d_lo": 1.5, "saturation_r_d_hi": 1.9}])
    fig = figures.plot_duration_ratios(durations)
    assert len(fig.axes) == 2
    _png_ok(fig, tmp_path / "fig4.png")
    fig = figures.plot_r_phi_vs_delta_phi(durations)
    legend = sorted(t.get_text() for t in fig.axes[2].get_legend().get_texts())
    assert legend == ["participant P1", "participant P2"]  # the two with most trials
    _png_ok(fig, tmp_path / "fig5.png")
    fig = figures.plot_r_phi_vs_r_d(durations, bands, saturation)
    assert len(fig.axes) == 6
    lines = [ln.get_xdata()[0] for ln in fig.axes[0].get_lines()
             if ln.get_linestyle() == "--"]
    assert lines == [pytest.approx(1.68)]
    _png_ok(fig, tmp_path / "fig6.png")


def test_fitts_line_and_band(tmp_path: Path) -> None:
    a_m = RNG.uniform(0.1, 0.6, 80)
    t_s = 0.36 + 0.13 * np.log2(2 * a_m / 0.02) + RNG.normal(0, 0.02, 80)
    movements = pd.DataFrame({"task": "pickup", "status": "ok", "A_m": a_m, "T_s": t_s,
                              "target_width_m": np.nan})
    fitts = pd.DataFrame([{"task": "pickup", "a": 0.36, "b": 0.13, "a_lo": 0.3, "a_hi": 0.4,
                           "b_lo": 0.12, "b_hi": 0.14, "r2": 0.9}])
    fig = figures.plot_fitts(movements, fitts)
    line = fig.axes[0].get_lines()[0]
    x, y = line.get_xdata(), line.get_ydata()
    np.testing.assert_allclose(y, 0.36 + 0.13 * np.asarray(x), rtol=1e-12)
    _png_ok(fig, tmp_path / "fitts.png")


def test_paired_distributions_draw_one_box_per_method(tmp_path: Path) -> None:
    """Two tasks × the default metrics; a box and a dot per ok trial and method; a trial's
    two dots joined; a not-planned row is not drawn."""
    rows = []
    for task in ("pickup", "delivery"):
        for i in range(5):
            for method, shift in (("hmp", 0.0), ("mtpe", 1.0)):
                rows.append({"trial_id": f"{task}{i}", "task": task, "method": method,
                             "status": "ok" if (i, method) != (4, "mtpe") else "not_planned",
                             **{m: i + shift for m, _ in figures.DISTRIBUTION_METRICS}})
    trials = pd.DataFrame(rows)
    fig = figures.plot_paired_distributions(trials)
    assert len(fig.axes) == 2 * len(figures.DISTRIBUTION_METRICS)
    ax = fig.axes[0]
    dots = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert [len(ln.get_xdata()) for ln in dots] == [5, 4]  # HMP 5 trials, MTPE 4 planned
    joins = [ln for ln in ax.get_lines() if ln.get_marker() in ("None", "", None)
             and len(ln.get_xdata()) == 2 and list(ln.get_xdata()) == [1, 2]]
    assert len(joins) == 4  # only trials with both plans
    np.testing.assert_allclose(sorted(dots[1].get_ydata()), [1.0, 2.0, 3.0, 4.0])
    _png_ok(fig, tmp_path / "dist.png")


def test_rula_and_joint_figures(tmp_path: Path) -> None:
    scores = pd.DataFrame({"upper_arm": [1, 2, 3], "lower_arm": [1, 1, 2], "wrist": [2, 2, 3],
                           "total": [4, 5, 8]})
    fig = figures.plot_rula_series({"human": scores, "hmp": scores + 1}, boundary=1.0)
    assert len(fig.axes) == 4
    _png_ok(fig, tmp_path / "fig10.png")
    t = np.linspace(0, 1, 50)
    q = np.column_stack([np.sin(t * k) for k in range(1, 8)])
    fig = figures.plot_joint_trajectories({"hmp": t, "mtpe": t}, {"hmp": q, "mtpe": -q})
    assert len(fig.axes) == 2 and len(fig.axes[0].get_lines()) == 4
    _png_ok(fig, tmp_path / "fig12.png")


def test_html_page_escapes_and_lists_everything() -> None:
    frame = pd.DataFrame({"task": ["pickup"], "a": [0.36251], "n": [12]})
    page = render_index("T <1>", ["intro & more"], [
        Section("Fitts", paragraphs=["p"], figures=[("fitts.png", "cap")],
                tables=[("numbers", frame)], notes=["missing: x"])])
    assert "T &lt;1&gt;" in page and "intro &amp; more" in page
    assert '<img src="fitts.png"' in page and "missing: x" in page
    assert "0.363" in table_html(frame)


# --- end to end on a small generated data set -------------------------------------------

def test_hamp_report_end_to_end(analysed_set: dict[str, Path], tmp_path: Path) -> None:
    from tests.evaluation.test_compare_all import TRIAL_COLUMNS, small_heldout

    out = tmp_path / "reports"
    raw = small_heldout(analysed_set["raw"], tmp_path / "raw", per_participant=1)
    args = argparse.Namespace(db=str(analysed_set["db"]), model=str(analysed_set["model"]),
                              out=str(out), no_animation=True, handover=str(tmp_path / "none"),
                              raw=str(raw))
    assert cli_main(args) == 0
    page = (out / "index.html").read_text(encoding="utf-8")
    for name in ("table_I.png", "table_II.png", "table_III.png", "fig3_mpcsi.png",
                 "fig4_duration_ratios.png", "fig5_r_phi_delta_phi.png", "fig6_r_phi_r_d.png",
                 "fitts.png"):
        assert (out / name).stat().st_size > 5_000, name
        assert f'src="{name}"' in page, name
    # every figure the page shows exists; missing parts are stated, not silently dropped
    for src in re.findall(r'<img src="([^"]+)"', page):
        assert (out / html_lib.unescape(src)).is_file(), src
    assert "handover sample not found" in page
    comparison = "fig10_rula.png" in page
    assert comparison or "no comparison" in page
    # the comparison's human trials are the held-out participants of RAW/heldout
    assert "held-out participant P92" in page and "held-out participant D92" in page
    assert "NOT held out" not in page
    if comparison:
        metrics = pd.read_csv(out / "comparison.csv")
        assert set(metrics["participant"]) <= {"P92", "D92"} and metrics["held_out"].all()
    # every held-out reach, as `hamp compare --all` writes it: files, tables, distributions
    trials = pd.read_csv(out / "comparison_trials.csv")
    assert list(trials.columns) == list(TRIAL_COLUMNS) and trials["trial_id"].nunique() == 6
    summary = json.loads((out / "comparison_summary.json").read_text(encoding="utf-8"))
    assert set(summary["tasks"]) == {"pickup", "delivery"}
    assert "How the held-out reaches were mapped" in page
    assert "pickup: HMP − MTPE paired by trial" in page
    assert "delivery: HMP − MTPE paired by trial" in page
    assert (out / "comparison_distributions.png").stat().st_size > 5_000
    assert 'src="comparison_distributions.png"' in page


def test_hamp_report_says_when_the_human_trial_was_fitted(analysed_set: dict[str, Path],
                                                          tmp_path: Path) -> None:
    """No RAW/heldout folder: the report's comparison uses database trials and says so."""
    from pipeline.evaluation.data import connect
    from pipeline.reports.cli import comparison_section

    with connect(analysed_set["db"]) as con:
        section = comparison_section(con, str(analysed_set["model"]), tmp_path, 0, False,
                                     raw_dir=tmp_path / "no_such_raw")
    text = " ".join(section.paragraphs + section.notes + [t for t, _ in section.tables])
    assert "NOT held out" in text and "fitted on" in text
    assert "held-out participant" not in text


def test_hamp_compare_cli(analysed_set: dict[str, Path], tmp_path: Path,
                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    code = main(["compare", "--db", str(analysed_set["db"]), "--model",
                 str(analysed_set["model"]), "--raw", str(analysed_set["raw"]),
                 "--task", "delivery", "--out", str(out)])
    if code != 0:  # the planner refused every mapped variant: the reason is on stderr
        assert "cannot be planned" in capsys.readouterr().err
        return
    metrics = pd.read_csv(out / "comparison.csv")
    assert set(metrics["task"]) == {"delivery"}
    assert "hmp" in set(metrics["method"])
    assert np.isfinite(metrics["swivel_rms_deg"]).all()
    assert (metrics["rula_mad_total"] >= 0).all()
    assert (out / "fig10_rula.png").is_file() and (out / "fig12_joints_delivery.png").is_file()


def test_animation_writes_a_gif_with_the_requested_frames(tmp_path: Path) -> None:
    from PIL import Image

    from pipeline.evaluation.data import robot_motion_from_joints
    from pipeline.kinematics.arm_motion import ArmMotion, TrunkFrame
    from pipeline.reports.animation import animate_arms, body_frame_points

    t = np.linspace(0.0, 1.0, 60)
    s = np.tile([0.0, 1.4, 0.0], (60, 1))  # a y-up human facing +z
    e = s + np.column_stack([0.05 * t, -0.28 + 0.1 * t, 0.05 + 0.1 * t])
    w = e + np.column_stack([0.0 * t, 0.05 + 0.1 * t, np.full(60, 0.25)])
    human = ArmMotion(t, s, e, w, w + np.array([0.0, 0.0, 0.15]), np.tile([1.0, 0, 0, 0], (60, 1)),
                      np.zeros(60), TrunkFrame(up=(0.0, 1.0, 0.0), forward=(0.0, 0.0, 1.0)))
    body = body_frame_points(human)
    np.testing.assert_allclose(body["S"], 0.0, atol=1e-12)
    np.testing.assert_allclose(body["F"][0] - body["W"][0], [0.15, 0.0, 0.0], atol=1e-12)
    q = np.outer(np.linspace(0.0, 1.0, 40), [0.3, 0.5, 0.0, -1.0, 0.0, 0.4, 0.0])
    robot = robot_motion_from_joints(np.linspace(0.0, 1.3, 40), q)
    gif = animate_arms(human, robot, tmp_path / "arms.gif", n_frames=4)
    with Image.open(gif) as image:
        assert image.n_frames == 4


def test_the_quality_section_counts_the_cleaned_frames_from_arm_frames() -> None:
    """Per trial with any: frames flagged excluded / interpolated, read from arm_frames."""
    import duckdb
    import pandas as pd

    from pipeline import tables
    from pipeline.reports.cli import _cleaned_frames
    from pipeline.store import write_tables

    con = duckdb.connect()
    assert _cleaned_frames(con).empty  # nothing ingested
    trials = pd.DataFrame({c: [None, None] for c in tables.TRIALS_COLUMNS})
    trials["trial_id"], trials["path"], trials["notes"] = ["a", "b"], ["a.bvh", "b.bvh"], \
        ["frame 0 excluded", None]
    frames = pd.DataFrame({c: [None] * 6 for c in tables.ARM_FRAMES_COLUMNS})
    frames["trial_id"] = ["a", "a", "a", "b", "b", "b"]
    frames["frame"] = [0, 1, 2, 0, 1, 2]
    frames["excluded"] = [True, False, False, False, False, False]
    frames["interpolated"] = [False, True, True, False, False, False]
    write_tables(con, {tables.TRIALS: trials, tables.ARM_FRAMES: frames})
    out = _cleaned_frames(con)
    assert out.to_dict("records") == [
        {"path": "a.bvh", "excluded": 1, "interpolated": 2, "notes": "frame 0 excluded"}]
