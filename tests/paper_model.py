"""A model dict built from the paper's published numbers, for the tests and benchmarks.

It follows ``pipeline/model/schema.json`` and is *not* fitted to data: Fitts' a = 0.3625 s,
b = 0.1325 s/bit and W = 20 mm (paper §5.3); R_Φ saturation thresholds R_d = 1.8
(pick-up) and 1.6 (delivery), R_d1 = 1.8 and R_d2 = 1.6 in the delivery phases, with the
saturated R_Φ of (90 ± 4) %, (92 ± 4) %, (95 ± 5) %, (93 ± 4) % (§4.2); pick-up phase 1
R_Φ1 ≈ 1 and phase 2 at most ≈ 0.8 (§4.2); the selected HAMPs of method.md §Segments's check. The
band shapes below saturation, the ranges Φ_M, P_M and the swivel model's coefficients are
illustrative values of a plausible size, not the paper's.
"""

from __future__ import annotations

from typing import Any

_KNOTS = [0.0, 0.4, 0.8, 1.2, 1.6, 2.0, 3.0]


def _band(median: list[float], half_width: float, saturation: float | None) -> dict[str, Any]:
    return {"r_d": list(_KNOTS), "median": median,
            "lo": [max(m - half_width, 0.0) for m in median],
            "hi": [min(m + half_width, 1.0) for m in median],
            "quantiles": [0.1, 0.5, 0.9], "saturation_r_d": saturation,
            "saturation_r_phi": None if saturation is None else median[-1]}


def _phase(selected: list[str], mpcsi: dict[str, float], band: dict[str, Any]
           ) -> dict[str, Any]:
    total = sum(mpcsi.values())
    return {"n_distinct_hamps": len(mpcsi),
            "hamp_frequencies": {h: v / total for h, v in mpcsi.items()},
            "connection_frequencies": {"ΦPO-PO": 0.4, "PO-ΦPO": 0.3, "ΦPO-": 0.6, "PO-": 0.4},
            "mpcsi": dict(mpcsi), "selected": list(selected), "r_phi_band": band}


def paper_model() -> dict[str, Any]:
    """The paper-number model (see the module docstring); valid against the schema."""
    swivel = {"form": "phi_rad = intercept + forward*x_f + left*x_l + up*x_u; "
                      "x = (W - S)/arm_length_m", "inputs": ["x_f", "x_l", "x_u"],
              "intercept_rad": -0.9,
              "coefficients_rad": [-0.3, 0.5, -0.6], "arm_length_m": 0.6,
              "rms_error_deg": 8.0, "heldout_rms_error_deg": 9.0, "n": 100}

    def task() -> dict[str, Any]:  # fresh dicts per task: a caller may edit one task's fitts
        return {"status": "ok", "n_trials": 100,
                "fitts": {"a": 0.3625, "b": 0.1325, "W_m": 0.02, "n": 100, "r2": 0.8},
                "ranges": {"phi_M_rad": 1.0, "p_M_m": 0.5}, "swivel_model": swivel}

    pickup = {
        **task(),
        "phases": {
            "whole": _phase(["ΦPO"], {"ΦPO": 0.5, "ΦPO-PO": 0.45, "PO-ΦPO-PO": 0.3},
                            _band([0.55, 0.62, 0.7, 0.78, 0.86, 0.9, 0.9], 0.04, 1.8)),
            "1": _phase(["ΦPO"], {"ΦPO": 0.6, "PO-ΦPO": 0.4},
                        _band([0.97] * 7, 0.03, None)),
            "2": _phase(["ΦPO-PO"], {"ΦPO-PO": 0.55, "ΦPO": 0.4, "PO": 0.2},
                        _band([0.45, 0.55, 0.65, 0.72, 0.78, 0.8, 0.8], 0.05, None)),
        },
    }
    delivery = {
        **task(),
        "phases": {
            "whole": _phase(["ΦPO"], {"ΦPO": 0.5, "PO-ΦPO-PO": 0.4},
                            _band([0.6, 0.68, 0.76, 0.84, 0.92, 0.92, 0.92], 0.04, 1.6)),
            "1": _phase(["PO-ΦPO"], {"PO-ΦPO": 0.52, "ΦPO": 0.5},
                        _band([0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.95], 0.05, 1.8)),
            "2": _phase(["ΦPO-PO"], {"ΦPO-PO": 0.5, "ΦPO": 0.49},
                        _band([0.5, 0.62, 0.74, 0.86, 0.93, 0.93, 0.93], 0.04, 1.6)),
        },
    }
    return {"schema_version": "1.0.0", "pipeline_version": "paper-numbers",
            "created": "2024-01-01T00:00:00Z",
            "provenance": {"dataset_sha256": "none: paper numbers, not fitted", "n_trials": 0,
                           "n_skipped": 0, "config": {}},
            "tasks": {"pickup": pickup, "delivery": delivery}}
