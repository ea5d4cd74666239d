"""Typed model (pipeline.model.types): exact round trip, key paths in errors, frozen objects."""

from __future__ import annotations

import copy
import dataclasses
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.errors import ModelError
from pipeline.model import Fitts, Model, PhaseModel, RPhiBand, SwivelModel, load_model, write_model
from tests.paper_model import paper_model

# optional keys of the schema that may also be null: absent and null must both come back
NULLABLE_OPTIONAL = {
    ("fitts",): ("a_ci95", "b_ci95"),
    ("swivel_model",): ("intercept_rad", "arm_length_m", "rms_error_deg",
                        "heldout_rms_error_deg"),
    ("phases", "1", "r_phi_band"): ("saturation_r_d_ci95", "saturation_r_phi", "reason",
                                    "decision_r_d", "decision_r_d_ci95", "decision_reason"),
}


def exported_like() -> dict:
    """The paper model with every optional key an export writes, nulls included."""
    m = paper_model()
    m["content_sha256"] = "0" * 64
    m["provenance"]["skipped_reasons"] = {"no right arm": 2}
    for entry in m["tasks"].values():
        entry["reasons"] = []
        entry["duration_ratios"] = {"r_phi_median": 0.9, "r_p_median": None}
        entry["fitts"].update(a_ci95=[0.3, 0.4], b_ci95=None, status="ok")
        entry["ranges"].update(n_participants=4, statistic="median")
        entry["swivel_model"] = {**entry["swivel_model"], "status": "ok", "frame": "body",
                                 "rms_error_deg": None}
        for phase in entry["phases"].values():
            phase["r_phi_band"].update(saturation_r_d_ci95=None, status="ok", reason=None,
                                       n=40, decision_r_d=1.5, decision_r_d_ci95=[1.4, 1.6],
                                       decision_status="ok", decision_reason=None,
                                       decision_n=40)
    return m


@pytest.mark.parametrize("make", [paper_model, exported_like])
def test_round_trip_gives_the_same_dict(make):
    model = make()
    parsed = Model.from_json(copy.deepcopy(model))
    assert parsed.to_json() == model
    # the same JSON text too: an int stays an int, a list stays a list
    assert json.dumps(parsed.to_json(), sort_keys=True) == json.dumps(model, sort_keys=True)


def test_attributes_read_the_file():
    model = exported_like()
    parsed = Model.from_json(model)
    task = parsed.tasks["delivery"]
    assert task.fitts.a == 0.3625 and task.fitts.W_m == 0.02 and task.fitts.b_ci95 is None
    assert task.phases.phase_1.selected == ("PO-ΦPO",)
    assert task.phases.phase_2.r_phi_band.saturation_r_d == 1.6
    assert task.phases.whole.r_phi_band.r_d == (0.0, 0.4, 0.8, 1.2, 1.6, 2.0, 3.0)
    assert list(task.phases.phase_1.mpcsi) == ["PO-ΦPO", "ΦPO"]  # the file's order
    assert task.swivel_model.inputs == ("x_f", "x_l", "x_u")
    assert parsed.provenance.skipped_reasons == {"no right arm": 2}


def test_objects_are_frozen():
    parsed = Model.from_json(paper_model())
    with pytest.raises(dataclasses.FrozenInstanceError):
        parsed.tasks["pickup"].fitts.a = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        parsed.tasks["pickup"].phases.phase_1.mpcsi["ΦPO"] = 0.0  # type: ignore[index]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(sorted(NULLABLE_OPTIONAL)),
                          st.integers(0, 3), st.sampled_from(["drop", "null"])),
                max_size=6),
       st.sampled_from(["pickup", "delivery"]))
def test_absent_and_null_optional_keys_both_come_back(edits, task):
    """Property: any mix of absent and null nullable optional keys round-trips exactly."""
    model = exported_like()
    for where, index, how in edits:
        node = model["tasks"][task]
        for key in where:
            node = node[key]
        names = NULLABLE_OPTIONAL[where]
        name = names[index % len(names)]
        if how == "drop":
            node.pop(name, None)
        else:
            node[name] = None
    assert Model.from_json(copy.deepcopy(model)).to_json() == model


def test_keys_of_a_later_minor_version_are_kept():
    model = paper_model()
    model["schema_version"] = "1.3.0"
    model["tasks"]["pickup"]["fitts"]["a_se"] = 0.01
    model["tasks"]["pickup"]["phases"]["2"]["r_phi_band"]["method"] = {"kind": "qr"}
    out = Model.from_json(copy.deepcopy(model)).to_json()
    assert out == model


@pytest.mark.parametrize("mutate, path", [
    (lambda m: m["tasks"]["pickup"]["phases"]["1"]["r_phi_band"]["lo"].pop(),
     "tasks.pickup.phases.1.r_phi_band.lo: 6 values for 7 knots"),
    (lambda m: m["tasks"]["delivery"]["phases"]["whole"]["r_phi_band"]["hi"].append(1.0),
     "tasks.delivery.phases.whole.r_phi_band.hi: 8 values"),
    (lambda m: m["tasks"]["delivery"]["phases"]["2"]["r_phi_band"].update(
        r_d=[0.0, 0.4, 0.8, 1.2, 1.6, 1.0, 3.0]),
     "tasks.delivery.phases.2.r_phi_band.r_d: the knots decrease"),
])
def test_unusable_values_name_their_key_path(mutate, path):
    model = paper_model()
    mutate(model)
    with pytest.raises(ModelError, match=path.replace(".", r"\.")):
        Model.from_json(model)


def test_schema_violations_and_unknown_majors_are_model_errors():
    model = paper_model()
    model["tasks"]["pickup"]["fitts"]["W_m"] = -1.0
    with pytest.raises(ModelError, match="tasks/pickup/fitts/W_m"):
        Model.from_json(model)
    model = paper_model()
    model["schema_version"] = "2.0.0"
    with pytest.raises(ModelError, match="major version"):
        Model.from_json(model)


def test_parts_parsed_alone_name_the_path_of_a_wrong_value():
    """Without the schema check in front, a part still refuses a value it cannot use."""
    with pytest.raises(ModelError, match=r"fitts\.a: expected a finite number or null"):
        Fitts.from_json({"a": "0.3", "b": 0.1, "W_m": 0.02, "n": 3, "r2": None})
    with pytest.raises(ModelError, match=r"fitts\.n: missing"):
        Fitts.from_json({"a": 0.3, "b": 0.1, "W_m": 0.02, "r2": None})
    with pytest.raises(ModelError, match=r"p\.r_phi_band\.saturation_r_d: missing"):
        PhaseModel.from_json({"hamp_frequencies": {}, "connection_frequencies": {},
                              "mpcsi": {}, "selected": [],
                              "r_phi_band": {"r_d": [], "lo": [], "median": [], "hi": []}},
                             "p")
    with pytest.raises(ModelError, match=r"swivel_model\.coefficients_rad"):
        SwivelModel.from_json({"form": "f", "coefficients_rad": [0.1, float("nan")]})


def test_an_object_built_in_code_writes_every_key():
    """Built directly (no ``omitted``): nullable keys are written as null, others left out."""
    band = RPhiBand(r_d=(0.0, 1.0), lo=(0.5, 0.8), median=(0.6, 0.9), hi=(0.7, 1.0),
                    saturation_r_d=None)
    assert band.to_json() == {"r_d": [0.0, 1.0], "lo": [0.5, 0.8], "median": [0.6, 0.9],
                              "hi": [0.7, 1.0], "saturation_r_d": None,
                              "saturation_r_d_ci95": None, "saturation_r_phi": None,
                              "reason": None, "decision_r_d": None,
                              "decision_r_d_ci95": None, "decision_reason": None}


def test_a_written_model_file_round_trips(tmp_path):
    """The file as ``write_model`` stamps it (created, content_sha256, rounded floats)."""
    written = write_model(paper_model(), tmp_path / "model.json")
    assert "content_sha256" in written
    assert Model.from_json(load_model(tmp_path / "model.json")).to_json() == written


def test_decision_keys_read_and_a_file_without_them_reads_as_none():
    """Schema 1.1's ``decision_*`` keys of a band come back as attributes; a 1.0 file (the
    paper model has none of them) reads as None and writes back without them."""
    parsed = Model.from_json(exported_like())
    band = parsed.tasks["delivery"].phases.whole.r_phi_band
    assert (band.decision_r_d, band.decision_r_d_ci95, band.decision_status,
            band.decision_n) == (1.5, (1.4, 1.6), "ok", 40)
    old = paper_model()
    assert old["schema_version"] == "1.0.0"
    band = Model.from_json(copy.deepcopy(old)).tasks["delivery"].phases.whole.r_phi_band
    assert band.decision_status is None and band.decision_r_d is None
    assert {"decision_r_d", "decision_status", "decision_n"} <= band.omitted
    assert Model.from_json(copy.deepcopy(old)).to_json() == old


@pytest.mark.parametrize("key, value, message", [
    ("decision_status", "maybe", "decision_status"),
    ("decision_r_d", -0.5, "decision_r_d"),
    ("decision_n", 1.5, "decision_n"),
])
def test_bad_decision_keys_are_model_errors(key, value, message):
    model = exported_like()
    model["tasks"]["pickup"]["phases"]["2"]["r_phi_band"][key] = value
    with pytest.raises(ModelError, match=message):
        Model.from_json(model)
