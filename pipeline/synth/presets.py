"""Planted parameters of the virtual participants, the ``demo`` and ``paper`` presets, overrides.

Every number that shapes the generated data is a field here and is written to
``ground_truth.json`` under ``planted``. ``--set KEY=VALUE`` overrides a field by its dotted
path, e.g. ``--set skeleton_naming=fbx``, ``--set unit=cm``, ``--set pickup.fitts_a_s=0.4``,
``--set delivery.r_phi1.r_d_sat=2.0``, ``--set rest_before_s=0.2,0.5``; Fig. 8's switch instead
of the smooth saturation: ``--set delivery.r_phi1.form=step``, ``--set
delivery.whole_step_r_d=1.6`` (docs/method.md §Decision thresholds).
"""

from __future__ import annotations

import dataclasses
import types
from dataclasses import dataclass, field
from typing import Any, Union, get_args, get_origin, get_type_hints

from pipeline.errors import ConfigError

#: ``Relation.form``: today's smooth rise-then-plateau, or Fig. 8's switch at ``r_d_sat``
RELATION_FORMS = ("saturating", "step")


@dataclass(frozen=True)
class Relation:
    """Planted R_Φk(R_dk) of one phase (paper Fig. 6, §4.2), with its participant and trial noise.

    ``form = "saturating"`` (the default): r0 + (r_sat − r0)·min(R_dk / r_d_sat, 1) + noise.
    ``form = "step"`` (Fig. 8's switch, §5.2): r0 + noise below ``r_d_sat``; at and above it
    Φ lasts the phase, R_Φk = r_sat exactly (no noise) — the phase's HAMP is ΦPO when the
    Φ-free (1 − r_sat)·T_k is shorter than ``min_segment_s``, always for r_sat = 1.
    """

    r0: float
    r_sat: float
    r_d_sat: float
    form: str = "saturating"

    def as_tuple(self) -> tuple[float, float, float]:
        """(r0, r_sat, r_d_sat)."""
        return (self.r0, self.r_sat, self.r_d_sat)


@dataclass(frozen=True)
class SwivelModel:
    """Planted static swivel angle (Zanchettin et al. 2013 style, linear in the wrist).

    Φ = intercept + forward·w_f + left·w_l + up·w_u (degrees), with (w_f, w_l, w_u) the wrist
    relative to the shoulder, divided by the arm length (upper arm + forearm), in the body
    frame. Negative Φ = right elbow out.
    """

    intercept_deg: float = -50.0
    forward_deg: float = 0.0
    left_deg: float = -20.0
    up_deg: float = -30.0
    habit_sd_deg: float = 4.0  # per participant, added to the intercept
    noise_sd_deg: float = 2.5  # per posture
    limits_deg: tuple[float, float] = (-80.0, -5.0)  # safety clip (rarely reached)


@dataclass(frozen=True)
class TaskParams:
    """The design and planted laws of one task (pick-up or delivery)."""

    n_participants: int
    repetitions: int
    starts: tuple[tuple[float, float, float], ...]  # fingertip (fwd, left, up) from S, m
    targets: tuple[tuple[float, float, float], ...]  # (reference body, scaled by reach)
    start_ids: tuple[int, ...]  # which starts / targets (1-based) the preset uses
    target_ids: tuple[int, ...]
    fitts_a_s: float
    fitts_b_s_per_bit: float
    r_phi1: Relation
    r_phi2: Relation
    o_late_probability: float  # share of trials whose hand rotation starts late
    phi_with_late_o_probability: float  # of those, share whose Φ starts with O (P-ΦPO)
    target_width_m: float = 0.02  # W of eq. 8 (the paper's 20 mm)
    participant_a_sd_s: float = 0.02  # individual Fitts intercepts (centred on fitts_a_s)
    duration_sd_s: float = 0.035  # per-trial deviation from Fitts' law
    r_phi_participant_sd: float = 0.03  # individual offset of both R_Φ relations
    r_phi_trial_sd: float = 0.03  # per-trial scatter of R_Φ1, R_Φ2
    o_late_fraction: tuple[float, float] = (0.15, 0.35)  # O delay, fraction of T1 (uniform)
    o_end_fraction: tuple[float, float] = (0.0, 0.02)  # O ends this fraction of T early
    # less common phase-2 patterns (one Φ window; docs/decisions.md), flagged per trial:
    # of the late-O trials, share whose O also ends noticeably before P (`o_ends_early`)
    o_early_probability: float = 0.0
    o_early_fraction: tuple[float, float] = (0.07, 0.12)  # then O ends this share of T early
    # of the late-O trials whose Φ does not start with O, share whose Φ lasts to P's end
    # (R_Φ2 = 1: planted outliers of the R_Φ2 relation, `phi_lasts_to_end`)
    phi_to_end_probability: float = 0.0
    # Fig. 8's whole-movement switch: 0 = none (the whole movement follows its phases); > 0:
    # movements with R_d >= whole_step_r_d have Φ lasting the whole movement, R_Φ1 = R_Φ2 = 1
    whole_step_r_d: float = 0.0
    swivel: SwivelModel = field(default_factory=SwivelModel)
    # hand tilt below the S→F line (deg): far + (near − far)·clip(1 − |SF|/reach, 0, 1)
    hand_pitch_deg: tuple[float, float] = (15.0, 90.0)
    hand_direction_sd_deg: float = 6.0
    hand_roll_sd_deg: float = 15.0


def _grid(fwd: tuple[float, ...], left: tuple[float, ...], up: tuple[float, ...]
          ) -> tuple[tuple[float, float, float], ...]:
    """Points ordered depth-major, then height, then lateral (ids are 1-based in this order)."""
    return tuple((f, lt, u) for f in fwd for u in up for lt in left)


# pick-up: 6 lateral × 6 heights × 3 depths, 10 cm apart, in front of the right shoulder
PICKUP_TARGETS = _grid((0.32, 0.42, 0.52), (-0.25, -0.15, -0.05, 0.05, 0.15, 0.25),
                       (-0.35, -0.25, -0.15, -0.05, 0.05, 0.15))
# pick-up starts from the rest posture (start_id 0, built from the wrist, SynthParams.rest_*);
# its `starts` entry is not a fingertip point and is not used
PICKUP_REST = ((0.0, 0.0, 0.0),)
DELIVERY_STARTS = _grid((0.30, 0.40), (-0.15, -0.05, 0.05, 0.15, 0.25), (-0.30,))
DELIVERY_TARGETS = _grid((0.35, 0.45, 0.55), (-0.10, 0.0, 0.10, 0.20, 0.30), (-0.15,))


@dataclass(frozen=True)
class SynthParams:
    """Every planted parameter of a data set."""

    pickup: TaskParams
    delivery: TaskParams
    skeleton_naming: str = "motive"  # "motive" or "fbx"
    unit: str = "m"  # "m" or "cm"
    frame_rate_hz: float = 120.0
    noise_mm: float = 0.5  # ≈ RMS fingertip jitter from joint-angle noise
    rest_before_s: tuple[float, float] = (0.3, 0.6)  # uniform
    rest_after_s: tuple[float, float] = (0.3, 0.6)
    min_segment_s: float = 0.05  # planted HAMP labels merge shorter segments
    female_fraction: float = 0.5
    stature_male_mm: tuple[float, float] = (1678.0, 58.0)  # GB/T 10000-1988, mean and sd
    stature_female_mm: tuple[float, float] = (1570.0, 53.0)
    segment_cv: float = 0.03  # individual deviation of each Winter segment ratio
    reference_reach_m: float = 0.748  # (0.186 + 0.146 + 0.108)·1.70 m: the grids' body
    reach_limits: tuple[float, float] = (0.40, 0.93)  # allowed |SW| / (L1 + L2)
    rest_wrist_direction: tuple[float, float, float] = (0.25, 0.02, -1.0)  # fwd, left, up
    rest_wrist_reach: float = 0.90  # |SW| / (L1 + L2) at rest
    rest_hand_direction: tuple[float, float, float] = (0.15, 0.0, -1.0)
    precision: int = 6  # decimals written in the BVH


def _pickup(n_participants: int, repetitions: int, target_ids: tuple[int, ...]) -> TaskParams:
    return TaskParams(
        n_participants=n_participants, repetitions=repetitions, starts=PICKUP_REST,
        targets=PICKUP_TARGETS, start_ids=(0,), target_ids=target_ids,
        fitts_a_s=0.3625, fitts_b_s_per_bit=0.1325,
        r_phi1=Relation(r0=0.85, r_sat=1.0, r_d_sat=1.0),
        r_phi2=Relation(r0=0.35, r_sat=0.80, r_d_sat=0.6),
        o_late_probability=0.30, phi_with_late_o_probability=0.45,
        o_early_probability=0.50, phi_to_end_probability=0.30)


def _delivery(n_participants: int, repetitions: int, start_ids: tuple[int, ...],
              target_ids: tuple[int, ...]) -> TaskParams:
    return TaskParams(
        n_participants=n_participants, repetitions=repetitions, starts=DELIVERY_STARTS,
        targets=DELIVERY_TARGETS, start_ids=start_ids, target_ids=target_ids,
        fitts_a_s=0.345, fitts_b_s_per_bit=0.140,
        r_phi1=Relation(r0=0.45, r_sat=0.95, r_d_sat=1.8),
        r_phi2=Relation(r0=0.45, r_sat=0.93, r_d_sat=1.6),
        o_late_probability=0.15, phi_with_late_o_probability=0.30,
        swivel=SwivelModel(intercept_deg=-45.0, forward_deg=0.0, left_deg=-5.0, up_deg=-70.0))


def preset(name: str) -> SynthParams:
    """The ``paper`` design (3,240 pick-up + 4,950 delivery trials) or the small ``demo``."""
    if name == "paper":
        return SynthParams(pickup=_pickup(10, 3, tuple(range(1, 109))),
                           delivery=_delivery(11, 3, tuple(range(1, 11)), tuple(range(1, 16))))
    if name == "demo":
        return SynthParams(pickup=_pickup(4, 1, tuple(range(1, 109, 2))),
                           delivery=_delivery(4, 1, tuple(range(1, 11)), (1, 4, 8, 12, 15)))
    raise ConfigError(f"unknown synth preset {name!r} (known: demo, paper)")


def _parse_value(text: str, hint: Any, key: str) -> Any:
    origin = get_origin(hint)
    if origin is tuple:
        args = get_args(hint)
        parts = [p for p in text.split(",") if p.strip()]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_parse_value(p, args[0], key) for p in parts)
        if len(parts) != len(args):
            raise ConfigError(f"--set {key}: expected {len(args)} comma-separated values")
        return tuple(_parse_value(p, a, key) for p, a in zip(parts, args, strict=True))
    if origin in (Union, types.UnionType):
        raise ConfigError(f"--set {key}: cannot be set from the command line")
    try:
        if hint is bool:
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return text.lower() in ("true", "1")
        if hint is int:
            return int(text)
        if hint is float:
            return float(text)
        if hint is str:
            return text
    except ValueError as exc:
        raise ConfigError(f"--set {key}: {text!r} is not a {hint.__name__}") from exc
    raise ConfigError(f"--set {key}: a whole section cannot be set; name one of its fields")


def _replace_path(obj: Any, path: list[str], text: str, key: str) -> Any:
    hints = get_type_hints(type(obj))
    name = path[0]
    if name not in hints:
        known = ", ".join(f.name for f in dataclasses.fields(obj))
        raise ConfigError(f"--set {key}: unknown parameter {name!r} (known here: {known})")
    if len(path) == 1:
        value = _parse_value(text, hints[name], key)
    else:
        child = getattr(obj, name)
        if not dataclasses.is_dataclass(child):
            raise ConfigError(f"--set {key}: {name!r} has no sub-parameters")
        value = _replace_path(child, path[1:], text, key)
    return dataclasses.replace(obj, **{name: value})


def apply_overrides(params: SynthParams, assignments: list[str]) -> SynthParams:
    """Apply ``KEY=VALUE`` overrides (dotted keys into :class:`SynthParams`), then validate."""
    for item in assignments:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        params = _replace_path(params, key.strip().split("."), text.strip(), key.strip())
    validate_params(params)
    return params


def validate_params(params: SynthParams) -> None:
    """Reject planted values that cannot produce a valid data set, listing every problem."""
    problems: list[str] = []
    if params.skeleton_naming not in ("motive", "fbx"):
        problems.append(
            f"skeleton_naming must be 'motive' or 'fbx', got {params.skeleton_naming!r}")
    if params.unit not in ("m", "cm"):
        problems.append(f"unit must be 'm' or 'cm', got {params.unit!r}")
    if params.frame_rate_hz <= 0:
        problems.append("frame_rate_hz must be > 0")
    if params.noise_mm < 0:
        problems.append("noise_mm must be >= 0")
    for name in ("rest_before_s", "rest_after_s"):
        lo, hi = getattr(params, name)
        if not 0 < lo <= hi:
            problems.append(f"{name} must satisfy 0 < low <= high, got {(lo, hi)}")
    for task in ("pickup", "delivery"):
        tp: TaskParams = getattr(params, task)
        if tp.n_participants < 1 or tp.repetitions < 1:
            problems.append(f"{task}: n_participants and repetitions must be >= 1")
        if not set(tp.start_ids) <= ({0} if task == "pickup" else
                                    set(range(1, len(tp.starts) + 1))):
            problems.append(f"{task}: start_ids out of range")
        if not set(tp.target_ids) <= set(range(1, len(tp.targets) + 1)) or not tp.target_ids:
            problems.append(f"{task}: target_ids must be within 1..{len(tp.targets)}")
        if tp.fitts_b_s_per_bit <= 0 or tp.target_width_m <= 0:
            problems.append(f"{task}: fitts_b_s_per_bit and target_width_m must be > 0")
        for rel_name in ("r_phi1", "r_phi2"):
            rel: Relation = getattr(tp, rel_name)
            if not (0 < rel.r0 <= 1 and 0 < rel.r_sat <= 1 and rel.r_d_sat > 0):
                problems.append(f"{task}.{rel_name}: need 0 < r0, r_sat <= 1 and r_d_sat > 0")
            if rel.form not in RELATION_FORMS:
                problems.append(f"{task}.{rel_name}.form must be one of "
                                f"{', '.join(RELATION_FORMS)}, got {rel.form!r}")
        if not tp.whole_step_r_d >= 0:
            problems.append(f"{task}.whole_step_r_d must be >= 0 (0: no whole-movement "
                            f"step), got {tp.whole_step_r_d}")
        for name in ("o_late_probability", "phi_with_late_o_probability",
                     "o_early_probability", "phi_to_end_probability"):
            if not 0 <= getattr(tp, name) <= 1:
                problems.append(f"{task}.{name} must be in [0, 1]")
        for name, top in (("o_late_fraction", 1.0), ("o_end_fraction", 0.5),
                          ("o_early_fraction", 0.5)):  # O must end after it starts
            lo, hi = getattr(tp, name)
            if not 0 <= lo <= hi < top:
                problems.append(f"{task}.{name} must satisfy 0 <= low <= high < {top}, "
                                f"got {(lo, hi)}")
    if problems:
        raise ConfigError("invalid synth parameters:\n  " + "\n  ".join(problems))


# --- the held-out virtual participants (the "humans" of `hamp compare`) ----------
HELDOUT_INDEX = 89  # 0-based index of the first: P90 / D90, outside any preset's participants
HELDOUT_PARTICIPANTS = 3  # per task: P90-P92, D90-D92
HELDOUT_TRIALS = {"pickup": (1, 12), "delivery": (3, 4)}  # (starts, targets) per participant


def heldout_index(tp: TaskParams) -> int:
    """0-based index of a task's first held-out participant (P90 / D90 unless the set is larger)."""
    return max(HELDOUT_INDEX, tp.n_participants)


def heldout_indices(tp: TaskParams) -> tuple[int, ...]:
    """0-based indices of a task's ``HELDOUT_PARTICIPANTS`` held-out participants."""
    first = heldout_index(tp)
    return tuple(range(first, first + HELDOUT_PARTICIPANTS))


def _evenly(ids: tuple[int, ...], k: int) -> tuple[int, ...]:
    """``k`` ids spread evenly over ``ids`` (first and last included), in order."""
    picks = sorted({round(i * (len(ids) - 1) / max(k - 1, 1)) for i in range(min(k, len(ids)))})
    return tuple(ids[i] for i in picks)


def heldout_params(params: SynthParams) -> SynthParams:
    """The design of the held-out participants: a handful of points of the task's grids.

    Same planted laws and population as ``params``; per task and held-out participant one
    repetition of ``HELDOUT_TRIALS`` (starts × targets) spread evenly over the whole grids
    (whatever subsample the set uses): 12 pick-up (rest → 12 targets) and 12 delivery trials
    (3 starts × 4 targets), the same for each of the ``HELDOUT_PARTICIPANTS``.
    """
    tasks: dict[str, TaskParams] = {}
    for task, (n_starts, n_targets) in HELDOUT_TRIALS.items():
        tp: TaskParams = getattr(params, task)
        starts = (0,) if task == "pickup" else tuple(range(1, len(tp.starts) + 1))
        tasks[task] = dataclasses.replace(
            tp, repetitions=1, start_ids=_evenly(starts, n_starts),
            target_ids=_evenly(tuple(range(1, len(tp.targets) + 1)), n_targets))
    return dataclasses.replace(params, pickup=tasks["pickup"], delivery=tasks["delivery"])
