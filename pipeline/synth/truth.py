"""``ground_truth.json`` and ``manifest.csv`` of a generated data set.

The ground truth holds every planted parameter (``planted``), the planted laws per task in
evaluable form (``tasks.<task>``: Fitts a, b; R_Φ(R_d) relations; swivel model; the HAMP
frequencies the windows produce), the participants (body, Φ_M, P_M) and one row per trial;
``heldout`` the same for the held-out participants of ``DIR/heldout/`` (paths relative to it).
Floats are rounded to 9 decimals so the same data always give the same bytes. Fig. 8's step
switches (``Relation.form``, ``TaskParams.whole_step_r_d``) appear in ``planted`` only when
they leave the smooth default, so a data set of the default forms keeps its bytes; a stepped
relation says ``relation_form: step`` and its planted threshold ``decision_r_d``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from pipeline import __version__
from pipeline.domain.vocabulary import SCOPES, TASKS
from pipeline.io.manifest import HELDOUT_DIR
from pipeline.synth.presets import Relation, SynthParams, TaskParams

MANIFEST_HEADER: tuple[str, ...] = (
    "path", "participant", "task", "start_id", "target_id", "repetition", "target_width_m")
RELATION_FORM = ("r0 + (r_sat - r0) * min(r_d / r_d_sat, 1) + participant offset + trial "
                 "noise, clipped to [0.2, 1]; phase 1 of trials with phi_starts_with_o: "
                 "1 - (O delay) / T1 instead; phase 2 of trials with phi_lasts_to_end "
                 "(planted outliers: o_late trials without phi_starts_with_o, with "
                 "probability phi_to_end_probability): 1 instead")
STEP_RELATION_FORM = ("r0 + participant offset + trial noise, clipped to [0.2, 1], for "
                      "r_d < r_d_sat; r_sat exactly (Phi lasts the phase: PhiPO when "
                      "(1 - r_sat) * T_k < min_segment_s) for r_d >= r_d_sat; the same "
                      "phi_starts_with_o and phi_lasts_to_end exceptions as the smooth form")
WHOLE_STEP_FORM = ("r_phi1 = r_phi2 = 1 (Phi lasts the whole movement: every scope PhiPO but "
                   "for a late hand rotation) for r_d >= whole_step_r_d; below it the phases' "
                   "relations, (r_phi1 + r_phi2) / 2 (T1 = T2)")
SWIVEL_FORM = ("phi_deg = intercept_deg + forward_deg*w_f + left_deg*w_l + up_deg*w_u "
               "(+ participant habit + noise), (w_f, w_l, w_u) = (W - S) / (upper_arm + "
               "forearm) in the body frame (forward, left, up); sign as in method.md")
PLANTED_FORMS: dict[str, str] = {
    "r_phi1, r_phi2 (per task: r_phi1, r_phi2 = Relation)": RELATION_FORM,
    "swivel (per task: swivel)": SWIVEL_FORM,
    "fitts": "T = fitts_a_s + participant offset + fitts_b_s_per_bit*log2(2A/target_width_m) "
             "+ N(0, duration_sd_s), A = |Pf - P0|",
    "fingertip": "P0 + (Pf - P0)*(10 tau^3 - 15 tau^4 + 6 tau^5), tau = (t - t0)/T (eq. 13)",
    "phi": "phi0 + (phif - phi0)*(x - sin(2 pi x)/(2 pi)), x = (t - phi_on)/(phi_off - phi_on)"
           ", phi_on = t0 + (1 - r_phi1)*T1, phi_off = t0 + T1 + r_phi2*T2 (eq. 11)",
    "hand": "O0*exp(g(x)*log(O0^-1 Of)), x = (t - o_on)/(o_off - o_on), g as for phi (eq. 12)",
    "noise": "N(0, noise_mm/1000/(d_j*sqrt(3))) rad on the RUArm, RFArm, RHand rotation "
             "channels, d_j = joint-to-fingertip distance",
}
TRUTH_KEYS: tuple[str, ...] = (  # per-trial keys, in this order, after path/participant/task
    "start_id", "target_id", "repetition", "target_width_m", "n_frames",
    "t0_s", "T_s", "T1_s", "T2_s", "A_m", "fitts_id_bits", "P0_m", "Pf_m", "W0_m", "Wf_m",
    "E0_m", "Ef_m", "O0_wxyz", "Of_wxyz", "phi0_rad", "phif_rad", "delta_phi_rad",
    "delta_phi1_rad", "delta_phi2_rad", "delta_p_m", "delta_p1_m", "delta_p2_m",
    "r_d", "r_d1", "r_d2", "r_phi", "r_phi1", "r_phi2", "r_o", "r_p",
    "phi_on_s", "phi_off_s", "o_on_s", "o_off_s", "T_phi_s", "T_o_s",
    "phi_peak_speed_radps", "o_late", "phi_starts_with_o", "o_ends_early", "phi_lasts_to_end",
    "hamp_whole", "hamp_1", "hamp_2")


def json_value(value: Any) -> Any:
    """A NumPy / Python value as plain JSON data, floats rounded to 9 decimals."""
    if isinstance(value, np.ndarray):
        return [json_value(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [json_value(v) for v in value]
    if isinstance(value, dict):
        return {str(k): json_value(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float):
        return round(value, 9) + 0.0
    raise TypeError(f"not JSON-able: {type(value).__name__}")


def trial_rows(trials: dict[str, Any], paths: Sequence[str]) -> list[dict[str, Any]]:
    """One JSON-ready dict per trial, keys in the documented order."""
    rows = []
    for i, path in enumerate(paths):
        row: dict[str, Any] = {"path": path, "participant": str(trials["participant"][i]),
                               "task": str(trials["task"][i])}
        for key in TRUTH_KEYS:
            row[key] = json_value(trials[key][i])
        rows.append(row)
    return rows


def hamp_frequencies(rows: Iterable[dict[str, Any]], task: str) -> dict[str, dict[str, float]]:
    """Relative frequency of each planted HAMP per scope, most frequent first."""
    out: dict[str, dict[str, float]] = {}
    task_rows = [r for r in rows if r["task"] == task]
    for scope in SCOPES:
        counts = Counter(r[f"hamp_{scope}"] for r in task_rows)
        n = sum(counts.values())
        ordered = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
        out[scope] = {h: round(c / n, 9) for h, c in ordered} if n else {}
    return out


def _relation(tp: TaskParams, name: str) -> dict[str, Any]:
    rel: Relation = getattr(tp, name)
    law = {"r0": rel.r0, "r_sat": rel.r_sat, "r_d_sat": rel.r_d_sat}
    noise = {"participant_sd": tp.r_phi_participant_sd, "trial_sd": tp.r_phi_trial_sd}
    if rel.form == "step":
        return {"form": STEP_RELATION_FORM, "relation_form": "step", **law,
                "decision_r_d": rel.r_d_sat, **noise}
    return {"form": RELATION_FORM, **law, **noise}


def _whole_relation(tp: TaskParams) -> dict[str, Any]:
    if tp.whole_step_r_d > 0:
        return {"form": WHOLE_STEP_FORM, "relation_form": "step",
                "decision_r_d": tp.whole_step_r_d}
    return {"form": "(r_phi1 + r_phi2) / 2 (T1 = T2)"}


def _has_steps(params: SynthParams) -> bool:
    return any(tp.whole_step_r_d > 0 or tp.r_phi1.form != "saturating"
               or tp.r_phi2.form != "saturating"
               for tp in (getattr(params, task) for task in TASKS))


def planted_parameters(params: SynthParams) -> dict[str, Any]:
    """``planted``: every field of ``params`` and the forms; the step switches only if used.

    ``Relation.form`` and ``TaskParams.whole_step_r_d`` are left out while every relation
    is ``saturating`` and no whole-movement step is planted (the data of today's default).
    """
    planted = json_value(dataclasses.asdict(params))
    forms = dict(PLANTED_FORMS)
    if _has_steps(params):
        forms["r_phi step (Relation.form = step; whole_step_r_d > 0)"] = (
            f"phases: {STEP_RELATION_FORM}; whole movement: {WHOLE_STEP_FORM}")
    else:
        for task in TASKS:
            del planted[task]["whole_step_r_d"]
            for name in ("r_phi1", "r_phi2"):
                del planted[task][name]["form"]
    return {**planted, "forms": forms}


def task_truth(tp: TaskParams, rows: list[dict[str, Any]], task: str) -> dict[str, Any]:
    """Planted laws of one task in evaluable form, plus the frequencies they produced."""
    return {
        "fitts": {"a": tp.fitts_a_s, "b": tp.fitts_b_s_per_bit, "W_m": tp.target_width_m,
                  "form": "T = a + b*log2(2A/W) (+ participant offset on a, centred, "
                          "+ trial noise)",
                  "participant_a_sd_s": tp.participant_a_sd_s, "trial_sd_s": tp.duration_sd_s},
        "r_phi_relations": {"1": _relation(tp, "r_phi1"), "2": _relation(tp, "r_phi2"),
                            "whole": _whole_relation(tp)},
        "r_o": {"form": "1 - delay/T - end/T; delay = U(o_late_fraction)*T1 with probability "
                        "o_late_probability else 0; end = U(o_early_fraction)*T for "
                        "o_ends_early trials (o_late ones, with probability "
                        "o_early_probability) else U(o_end_fraction)*T",
                "o_late_probability": tp.o_late_probability,
                "phi_with_late_o_probability": tp.phi_with_late_o_probability,
                "o_early_probability": tp.o_early_probability,
                "o_early_fraction": list(tp.o_early_fraction)},
        "patterns": {
            "note": "per-trial flags of the planted mechanisms behind the less common HAMPs "
                    "(one Φ window; labels from the ideal windows, segments < min_segment_s "
                    "merged)",
            "o_late": {"probability": tp.o_late_probability,
                       "makes": "ΦP-ΦPO (phase 1)"},
            "phi_starts_with_o": {"probability_given_o_late": tp.phi_with_late_o_probability,
                                  "makes": "P-ΦPO (phase 1)"},
            "o_ends_early": {"probability_given_o_late": tp.o_early_probability,
                             "early_fraction_of_T": list(tp.o_early_fraction),
                             "makes": "ΦPO-PO-P, or ΦPO-P / ΦPO-ΦP-P when O ends near or "
                                      "before Φ (phase 2)"},
            "phi_lasts_to_end": {"probability_given_o_late_not_phi_starts_with_o":
                                 tp.phi_to_end_probability,
                                 "makes": "ΦPO, or ΦPO-ΦP with o_ends_early (phase 2); "
                                          "r_phi2 = 1 (planted outliers of its relation)"},
        },
        "swivel_model": {"form": SWIVEL_FORM, **dataclasses.asdict(tp.swivel)},
        "hamp_frequencies": hamp_frequencies(rows, task),
        "n_trials": sum(1 for r in rows if r["task"] == task),
    }


def heldout_truth(params: SynthParams, participants: dict[str, dict[str, Any]],
                  rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The ``heldout`` entry: the held-out participants, their design and trials.

    ``params`` is the held-out design (``presets.heldout_params``); trial paths are relative
    to ``root`` (``DIR/heldout``), whose ``manifest.csv`` names them.
    """
    design = {task: {"start_ids": list(getattr(params, task).start_ids),
                     "target_ids": list(getattr(params, task).target_ids),
                     "repetitions": getattr(params, task).repetitions}
              for task in TASKS}
    return {
        "root": HELDOUT_DIR,
        "manifest": f"{HELDOUT_DIR}/manifest.csv",
        "note": "not in manifest.csv: never analysed; same generator and planted population "
                "(participant effects drawn anew), for `hamp compare`",
        "design": design,
        "n_trials": len(rows),
        "participants": participants,
        "trials": rows,
    }


def ground_truth(params: SynthParams, preset_name: str, seed: int,
                 participants: dict[str, dict[str, Any]], rows: list[dict[str, Any]],
                 heldout: dict[str, Any] | None = None) -> dict[str, Any]:
    """The whole ``ground_truth.json`` document (``heldout`` last, when given)."""
    truth = {
        "generator": {"name": "hamp synth", "version": __version__, "preset": preset_name,
                      "seed": seed, "n_trials": len(rows)},
        "planted": planted_parameters(params),
        "tasks": {task: task_truth(getattr(params, task), rows, task)
                  for task in TASKS},
        "participants": participants,
        "trials": rows,
    }
    if heldout is not None:
        truth["heldout"] = heldout
    return truth


def format_ground_truth(truth: dict[str, Any]) -> str:
    """Deterministic JSON text (insertion order kept, one space indent)."""
    return json.dumps(truth, indent=1, ensure_ascii=False) + "\n"


def format_manifest(rows: Iterable[dict[str, Any]]) -> str:
    """``manifest.csv`` text (README §Input layout header), one line per trial."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(MANIFEST_HEADER)
    for r in rows:
        writer.writerow([r["path"], r["participant"], r["task"], r["start_id"], r["target_id"],
                         r["repetition"], f"{r['target_width_m']:.4f}"])
    return buf.getvalue()
