"""Steps 2–3 of the planner (paper §5, Fig. 7–8): R_d of the movement and the HAMP decision.

R_d, R_d1, R_d2 (eq. 7) come from the static postures' ΔΦ and the hand path ΔP
(:func:`movement_ratios`). Fig. 8 then decides the HAMPs (:func:`decide_hamps`): when the
whole movement's R_d has reached its threshold (:func:`phi_lasts_the_phase`: the model's
``decision_r_d``, or for a model file without one the saturation of the R_Φ band with Φ
lasting the movement), ΦPO throughout; otherwise each phase on its own
(:func:`decide_hamp`), with its own threshold test first.
"""

from __future__ import annotations

from dataclasses import dataclass

from pipeline.domain import laws
from pipeline.domain.patterns import format_hamp
from pipeline.domain.profiles import peak_time_s
from pipeline.domain.vocabulary import FULL
from pipeline.errors import ModelError
from pipeline.model.types import PhaseModel, Phases
from pipeline.planner.config import PlannerConfig

#: Where each phase wants Φ for one Φ window across the phases: phase 1 ``PO-ΦPO`` (Φ starts
#: late), phase 2 ``ΦPO-PO`` (Φ stops early).
PHI_AT_THE_BOUNDARY = {"1": format_hamp(["PO", FULL]), "2": format_hamp([FULL, "PO"])}


@dataclass(frozen=True, slots=True)
class MovementRatios:
    """R_d of the whole movement and of phases 1 and 2 (eq. 7); NaN where undefined."""

    r_d: float
    r_d1: float
    r_d2: float


def movement_ratios(phi_rad: tuple[float, float, float], a_human_m: float, phi_M_rad: float,
                    p_M_m: float) -> MovementRatios:
    """R_d = (|ΔΦ|/Φ_M)/(ΔP/P_M) (eq. 7) of the movement and of its halves.

    Parameters
    ----------
    phi_rad
        Static Φ (rad) at start, phase boundary and target (NaN when there are none).
    a_human_m
        The hand path ΔP (m, human-equivalent); each phase covers half of it (the minimum-jerk
        path is symmetric about its peak speed).
    phi_M_rad, p_M_m
        The model's ranges Φ_M (rad) and P_M (m).
    """
    phi0, phi_mid, phif = phi_rad

    def r_d(d_phi: float, d_p: float) -> float:
        return float(laws.r_d(abs(d_phi), phi_M_rad, d_p, p_M_m))

    return MovementRatios(r_d(phif - phi0, a_human_m), r_d(phi_mid - phi0, a_human_m / 2.0),
                          r_d(phif - phi_mid, a_human_m / 2.0))


def phi_lasts_the_phase(phase_model: PhaseModel, r_d: float, phase_duration_s: float,
                        min_segment_s: float) -> bool:
    """Fig. 8's test: whether Φ lasts the scope (then its HAMP is ΦPO) at this R_d.

    With the model's decision threshold (a band with ``decision_status``, schema 1.1,
    docs/method.md §Decision thresholds): ``R_d ≥ decision_r_d``, never when that is None
    (no switch, or too little data). It was estimated on whether Φ lasted the scope, so
    ``phase_duration_s`` and ``min_segment_s`` do not enter.

    A model file without it falls back to ``R_d ≥ saturation_r_d``, read as the paper does
    ("the duration of the primitive Φ is close to the total duration"): the plateau R_Φ
    (``saturation_r_phi``, else the band median at R_d) must leave a Φ-free part
    (1 − R_Φ)·T_k shorter than the analysis' shortest segment ``min_segment_s``, which the
    analysis would merge into ΦPO. A plateau at ≈ 0.8 (the paper's pick-up phase 2) is
    saturated but not ΦPO.
    """
    band = phase_model.r_phi_band
    if band.decision_status is not None:
        return band.decision_r_d is not None and r_d >= float(band.decision_r_d)
    if band.saturation_r_d is None or r_d < float(band.saturation_r_d):
        return False
    plateau = band.saturation_r_phi
    if plateau is None:
        if not band.r_d:
            raise ModelError("r_phi_band has a saturation_r_d but neither saturation_r_phi "
                             "nor knots to read the plateau from")
        plateau = laws.band_value(r_d, band.r_d, band.median)
    return (1.0 - float(plateau)) * phase_duration_s < min_segment_s


def decide_phase(phase_model: PhaseModel, r_d: float, phase: str, phase_duration_s: float,
                 min_segment_s: float) -> tuple[str, bool]:
    """:func:`decide_hamp` and whether the phase's threshold test fired (ΦPO by Fig. 8)."""
    if phi_lasts_the_phase(phase_model, r_d, phase_duration_s, min_segment_s):
        return FULL, True
    wanted = PHI_AT_THE_BOUNDARY[phase]
    mpcsi, selected = phase_model.mpcsi, list(phase_model.selected)
    others = sorted((h for h in mpcsi if h not in selected), key=lambda h: -float(mpcsi[h]))
    if wanted in selected:
        return wanted, False
    if FULL in selected:
        return FULL, False
    if wanted in others:
        return wanted, False
    raise ModelError(f"phase {phase}: none of the model's HAMPs {selected + others} can be "
                     f"planned (expected ΦPO or {wanted})")


def decide_hamp(phase_model: PhaseModel, r_d: float, phase: str, phase_duration_s: float = 0.0,
                min_segment_s: float = PlannerConfig().default_min_segment_s) -> str:
    """HAMP of one phase (paper Fig. 8).

    ``ΦPO`` when :func:`phi_lasts_the_phase`; otherwise the phase's HAMP that places Φ on
    the phase-boundary side (:data:`PHI_AT_THE_BOUNDARY`: phase 1 ``PO-ΦPO``, Φ starts
    late; phase 2 ``ΦPO-PO``, Φ stops early) when it is selected, so that Φ forms one window
    across the phases; else ``ΦPO`` when it is selected; else that HAMP when the model
    has it among the others.

    Parameters
    ----------
    phase_model
        ``tasks.<task>.phases.<phase>`` of the model.
    r_d
        R_dk of the phase (eq. 7).
    phase
        ``"1"`` or ``"2"``.
    phase_duration_s, min_segment_s
        T_k and the analysis' shortest segment (model provenance ``[primitives]``).

    Raises
    ------
    ModelError
        When the phase offers no HAMP the planner can compose.
    """
    return decide_phase(phase_model, r_d, phase, phase_duration_s, min_segment_s)[0]


@dataclass(frozen=True, slots=True)
class HampDecision:
    """The Fig. 8 decision of one movement.

    Attributes
    ----------
    whole
        ``ΦPO`` when the whole-movement test fired (then both phases are ΦPO), else None:
        the phases were decided one by one.
    phase_1, phase_2
        The HAMP of each phase.
    saturated
        The scopes whose threshold test (:func:`phi_lasts_the_phase`: ``R_d ≥
        decision_r_d``, or for an older model ``R_d ≥ saturation_r_d`` with Φ lasting the
        scope) fired: ``("whole",)``, or those of ``"1"``, ``"2"`` that did, or none.
    """

    whole: str | None
    phase_1: str
    phase_2: str
    saturated: tuple[str, ...]


def decide_hamps(phases: Phases, ratios: MovementRatios, duration_s: float,
                 min_segment_s: float) -> HampDecision:
    """Fig. 8 for a movement of Fitts duration T (s): the whole movement first, then phases.

    The whole movement's test uses R_d and T; each phase's R_dk and T_k = T/2 (the
    minimum-jerk hand path peaks at half time, eq. 13).

    Raises
    ------
    ModelError
        A phase offers no HAMP the planner can compose, or a saturated band has no plateau.
    """
    if phi_lasts_the_phase(phases.whole, ratios.r_d, duration_s, min_segment_s):
        return HampDecision(FULL, FULL, FULL, ("whole",))
    half_s = peak_time_s(duration_s)
    hamp_1, fired_1 = decide_phase(phases.phase_1, ratios.r_d1, "1", half_s, min_segment_s)
    hamp_2, fired_2 = decide_phase(phases.phase_2, ratios.r_d2, "2", half_s, min_segment_s)
    fired = tuple(scope for scope, hit in (("1", fired_1), ("2", fired_2)) if hit)
    return HampDecision(None, hamp_1, hamp_2, fired)

