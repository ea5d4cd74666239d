"""Hostile model files: refused at read with a one-line ModelError naming the problem.

Non-finite numbers (``NaN``, ``Infinity``, ``1e999``) by key path; nesting deeper than 64
levels before the JSON is parsed; values outside the schema's plausibility ranges; a
``content_sha256`` that does not match the content unless ``--ignore-checksum``.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.cli import build_parser, main
from pipeline.errors import ModelError
from pipeline.evaluation.data import connect
from pipeline.model import Model
from pipeline.model.io import load_model, validate_model, write_model
from pipeline.planner.plan import plan_motion
from pipeline.reports.cli import comparison_section
from tests.hostile.planning import START, TARGET, plan_cli
from tests.paper_model import paper_model


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith("hamp ")
    return err


def _numeric_leaves(value: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    if isinstance(value, bool):
        return []
    if isinstance(value, int | float):
        return [path]
    items = value.items() if isinstance(value, dict) else (
        enumerate(value) if isinstance(value, list) else [])
    return [leaf for key, item in items for leaf in _numeric_leaves(item, (*path, key))]


def _set(model: dict[str, Any], path: tuple[Any, ...], value: Any) -> None:
    target = model
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value


# --- non-finite numbers ------------------------------------------------------------------

@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999", "-1e999"])
def test_non_finite_literal_is_refused_with_its_key_path(model_file, tmp_path, capsys,
                                                         literal) -> None:
    text = model_file.read_text(encoding="utf-8")
    bad = tmp_path / "bad.json"
    bad.write_text(text.replace('"b": 0.1325', f'"b": {literal}', 1), encoding="utf-8")
    with pytest.raises(ModelError, match=r"tasks\.delivery\.fitts\.b: " + literal) as info:
        load_model(bad)
    assert "\n" not in str(info.value)
    assert plan_cli(bad, tmp_path / "o.csv", "--ignore-checksum") == 2
    assert "tasks.delivery.fitts.b" in _one_line_error(capsys)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_any_non_finite_leaf_is_named(data, bad) -> None:
    """NaN/±inf anywhere a number is: refused by the schema check, with that key path."""
    model = paper_model()
    leaf = data.draw(st.sampled_from(_numeric_leaves(model)))
    _set(model, leaf, bad)
    dotted = ".".join(map(str, leaf))
    with pytest.raises(ModelError, match="non-finite") as info:
        validate_model(model, "m.json")
    assert f"{dotted}: {bad}" in str(info.value)
    with pytest.raises(ModelError, match="non-finite"):
        Model.from_json(model)


def test_non_finite_in_a_dict_given_to_the_planner_is_refused() -> None:
    model = paper_model()
    model["tasks"]["pickup"]["fitts"]["b"] = math.inf
    with pytest.raises(ModelError, match=r"tasks\.pickup\.fitts\.b: inf"):
        plan_motion(model, "pickup", [0.55, -0.35, 0.2], [0.7, 0.0, 0.45])


# --- nesting depth -----------------------------------------------------------------------

def test_deep_nesting_is_a_one_line_error(tmp_path, capsys) -> None:
    bad = tmp_path / "deep.json"
    bad.write_text("[" * 100_000 + "]" * 100_000, encoding="utf-8")
    with pytest.raises(ModelError, match=r"nested 100000 levels deep .*at most 64"):
        load_model(bad)
    bad.write_text('{"a": ' * 100_000 + "1" + "}" * 100_000, encoding="utf-8")
    with pytest.raises(ModelError, match="nested 100000 levels deep"):
        load_model(bad)
    assert plan_cli(bad, tmp_path / "o.csv") == 2
    assert "nested 100000 levels deep" in _one_line_error(capsys)


def _nested_config(levels: int) -> dict[str, Any]:
    inner: dict[str, Any] = {}
    for _ in range(levels):
        inner = {"x": inner}
    return inner


@pytest.mark.parametrize(("levels", "ok"), [(61, True), (62, False)])
def test_depth_limit_is_64_levels(tmp_path, levels, ok) -> None:
    """Root, provenance and config are 3 levels; the config's own nesting adds the rest."""
    model = paper_model()
    model["provenance"]["config"] = _nested_config(levels)
    path = tmp_path / "model.json"
    write_model(model, path)
    if ok:
        load_model(path)
    else:
        with pytest.raises(ModelError, match="nested 65 levels deep"):
            load_model(path)


def test_brackets_inside_strings_do_not_count(tmp_path) -> None:
    model = paper_model()
    model["provenance"]["config"] = {"note": "[{" * 1000 + '"\\"]' + "}]" * 1000}
    path = tmp_path / "model.json"
    write_model(model, path)
    assert load_model(path)["provenance"]["config"] == model["provenance"]["config"]


def test_oversized_and_non_utf8_files_are_refused(tmp_path) -> None:
    big = tmp_path / "big.json"
    big.write_bytes(b"")
    os.truncate(big, 64 * 1024 * 1024 + 1)  # sparse: nothing is model_file or read
    with pytest.raises(ModelError, match="larger than 67108864 bytes"):
        load_model(big)
    latin = tmp_path / "latin.json"
    latin.write_bytes(b'{"a": "\xe9"}')
    with pytest.raises(ModelError, match="not UTF-8"):
        load_model(latin)


# --- content_sha256 ----------------------------------------------------------------------

def test_edited_file_is_refused_unless_ignore_checksum(model_file, tmp_path, capsys) -> None:
    """An edited fitts.b: refused; with --ignore-checksum the plan uses the edited value.

    Expected T from eq. 8 with the edited b: T = a + b·log2(2A/W), A = |pf − p0|·L_h/L_r
    with L_h = 0.6 m (the model) and L_r = 0.82 m (the iiwa's d3 + d5).
    """
    edited = tmp_path / "edited.json"
    edited.write_text(model_file.read_text(encoding="utf-8").replace('"b": 0.1325', '"b": 0.4', 1),
                      encoding="utf-8")
    with pytest.raises(ModelError, match="content_sha256 does not match"):
        load_model(edited)
    assert load_model(edited, verify_checksum=False)["tasks"]["delivery"]["fitts"]["b"] == 0.4
    out = tmp_path / "plan.csv"
    assert plan_cli(edited, out, task="delivery") == 2
    err = _one_line_error(capsys)
    assert "content_sha256" in err and "--ignore-checksum" in err and not out.exists()
    assert plan_cli(edited, out, "--ignore-checksum", task="delivery") == 0
    info = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
    a_human = math.dist([0.55, -0.35, 0.2], [0.7, 0.0, 0.45]) * 0.6 / 0.82
    assert info["fitts_duration_s"] == pytest.approx(
        0.3625 + 0.4 * math.log2(2 * a_human / 0.02), rel=1e-9)


def test_unedited_file_and_file_without_checksum_are_read(model_file, tmp_path) -> None:
    assert load_model(model_file)["content_sha256"]
    plain = tmp_path / "plain.json"
    plain.write_text(json.dumps(paper_model()), encoding="utf-8")  # optional in the schema
    assert "content_sha256" not in load_model(plain)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow,
          HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_edited_number_is_refused(model_file, tmp_path, data) -> None:
    """Changing any number of a model_file model: refused (checksum, or schema if implausible)."""
    model = json.loads(model_file.read_text(encoding="utf-8"))
    leaf = data.draw(st.sampled_from(_numeric_leaves(
        {k: v for k, v in model.items() if k not in ("created", "content_sha256")})))
    target = model
    for key in leaf[:-1]:
        target = target[key]
    old = target[leaf[-1]]
    target[leaf[-1]] = old + 1 if isinstance(old, int) else old * 0.5 + 0.001
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(model), encoding="utf-8")
    with pytest.raises(ModelError, match=r"content_sha256 does not match|invalid model file"):
        load_model(edited)


def test_compare_and_report_check_the_checksum(analysed_set, tmp_path, capsys) -> None:
    model = json.loads(analysed_set["model"].read_text(encoding="utf-8"))
    model["tasks"]["pickup"]["fitts"]["b"] = 0.9
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(model), encoding="utf-8")
    assert main(["compare", "--db", str(analysed_set["db"]), "--model", str(edited),
                 "--raw", str(analysed_set["raw"]), "--out", str(tmp_path / "r")]) == 2
    assert "content_sha256" in _one_line_error(capsys)
    for command in ("plan", "compare", "report"):
        required = ["--task", "pickup", "--start", START, "--target", TARGET, "--out", "x"] \
            if command == "plan" else []
        assert build_parser().parse_args([command, *required, "--ignore-checksum"]) \
            .ignore_checksum
    with connect(str(analysed_set["db"])) as con:
        section = comparison_section(con, str(edited), tmp_path, 0, False,
                                     analysed_set["raw"])
    assert any("content_sha256" in note for note in section.notes)


# --- plausibility ------------------------------------------------------------------------

IMPLAUSIBLE = [
    (("fitts", "a"), 1e5, "fitts/a: 100000.0 is greater than the maximum of 10"),
    (("fitts", "a"), -10.5, "fitts/a: -10.5 is less than the minimum of -10"),
    (("fitts", "b"), 10.5, "fitts/b: 10.5 is greater than the maximum of 10"),
    (("fitts", "W_m"), 0, "fitts/W_m: 0 is less than or equal to the minimum of 0"),
    (("fitts", "W_m"), 1.5, "fitts/W_m: 1.5 is greater than the maximum of 1"),
    (("swivel_model", "arm_length_m"), 0,
     "swivel_model/arm_length_m: 0 is less than or equal to the minimum of 0"),
    (("swivel_model", "arm_length_m"), 60.0,
     "swivel_model/arm_length_m: 60.0 is greater than the maximum of 5"),
    (("swivel_model", "intercept_rad"), 1e3, "intercept_rad: 1000.0 is greater than"),
    (("ranges", "phi_M_rad"), 7.0, "ranges/phi_M_rad: 7.0 is greater than the maximum"),
    (("ranges", "p_M_m"), -0.1, "ranges/p_M_m: -0.1 is less than the minimum of 0"),
    (("phases", "whole", "r_phi_band", "saturation_r_d"), -1.0,
     "saturation_r_d: -1.0 is less than the minimum of 0"),
]


@pytest.mark.parametrize(("where", "value", "message"), IMPLAUSIBLE,
                         ids=[f"{'.'.join(w)}={v}" for w, v, _ in IMPLAUSIBLE])
def test_implausible_values_are_refused_with_their_path(tmp_path, where, value,
                                                        message) -> None:
    model = paper_model()
    _set(model["tasks"]["pickup"], where, value)
    path = tmp_path / "model.json"
    path.write_text(json.dumps(model), encoding="utf-8")
    with pytest.raises(ModelError) as info:
        load_model(path)
    text = str(info.value)
    assert "tasks/pickup/" in text and message in text, text


def test_band_values_outside_0_1_are_refused() -> None:
    model = paper_model()
    model["tasks"]["pickup"]["phases"]["1"]["r_phi_band"]["hi"][2] = 1.5
    with pytest.raises(ModelError, match=r"phases/1/r_phi_band/hi/2: 1\.5 is greater"):
        validate_model(model)


@pytest.mark.parametrize(("where", "value"), [
    (("fitts", "a"), -10.0), (("fitts", "a"), 10.0), (("fitts", "b"), 10.0),
    (("fitts", "W_m"), 1.0), (("swivel_model", "arm_length_m"), 5.0),
    (("ranges", "phi_M_rad"), 6.2832)])
def test_range_ends_are_accepted(where, value) -> None:
    model = paper_model()
    _set(model["tasks"]["pickup"], where, value)
    validate_model(model)


def test_planner_refuses_a_non_positive_slope_and_a_bad_min_segment() -> None:
    model = paper_model()
    model["tasks"]["pickup"]["fitts"]["b"] = -0.1
    with pytest.raises(ModelError, match=r"fitts\.b must be positive"):
        plan_motion(model, "pickup", [0.55, -0.35, 0.2], [0.7, 0.0, 0.45])
    for bad in (1e12, "0.05", -1.0):
        model = paper_model()
        model["provenance"]["config"] = {"primitives": {"min_segment_s": bad}}
        with pytest.raises(ModelError, match="min_segment_s must be a number in"):
            plan_motion(model, "pickup", [0.55, -0.35, 0.2], [0.7, 0.0, 0.45],
                        method="mtpe")
