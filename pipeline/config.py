"""Typed, frozen configuration: defaults in code, overrides from one TOML file.

Every setting of the pipeline lives here, one dataclass per section. ``load_config`` reads a
TOML file whose tables are the section names (``[filter]``, ``[movement]`` ...) and rejects
unknown sections, unknown keys, wrongly typed values and numbers outside their range
(:data:`RANGES`: every number finite and bounded), listing every problem at once, before
any file or database is opened. The effective config (``config_to_dict``) is stored in the
database and in the model's provenance. Nothing is read at import time.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, get_type_hints

from pipeline.domain.vocabulary import UP_AXIS_LABELS
from pipeline.errors import ConfigError


@dataclass(frozen=True)
class IngestConfig:
    """Reading recordings (docs/method.md §Arm points)."""

    profile: str = "auto"  # skeleton profile name, or "auto" to detect from joint names
    unit: str = "auto"  # "auto" (from bone lengths), "m", "cm", "mm", "in", "cmu"
    up_axis: str = "auto"  # "auto", or "+x", "+y", "+z", "-x", ...
    workers: int = 0  # process-pool size; 0 = number of CPUs
    motive_hand_length_m: float = 0.08  # wrist -> fingertip along the Motive hand bone
    motive_frame_time_s: float = 1.0 / 120.0  # Motive CSV rows carry no time: 120 Hz
    max_gap_frames: int = 12  # invalid runs up to this long are interpolated; longer: suspect
    max_joint_speed_mps: float = 15.0  # S, E, W faster than this between frames: a glitch
    max_abs_position_m: float = 1e4  # a joint farther from the origin: an invalid frame
    max_abs_angle_deg: float = 1e6  # a BVH rotation channel beyond this: an invalid frame
    max_rest_pose_share: float = 0.25  # leading/trailing other posture up to this share: excluded


@dataclass(frozen=True)
class FilterConfig:
    """Zero-lag low-pass filter applied before speeds are taken (docs/method.md §Swivel angle)."""

    kind: str = "butterworth"  # "butterworth" or "none"
    order: int = 4
    cutoff_hz: float = 6.0


@dataclass(frozen=True)
class MovementConfig:
    """Movement window detection (docs/method.md §Movement window)."""

    onset_fraction: float = 0.05  # of the peak fingertip speed
    min_peak_speed_mps: float = 0.05  # below this a trial has no detectable movement
    window_method: str = "fit"  # "fit" (minimum-jerk least squares) or "corrected" (analytic)
    fit_margin_fraction: float = 0.25  # frames this fraction of T either side enter the fit
    min_frames: int = 10  # fewer frames in a recording or movement window: "too_few_frames"
    peak_window_frames: int = 11  # odd; frames of the parabola fitted around the peak speed
    select: str = "fastest"  # without manifest hints: fastest | first | last | largest
    separation_fraction: float = 0.5  # speed dip below this × the lower peak splits movements
    carry_distance_m: float = 0.3  # an object this near the fingertip travels with the hand


@dataclass(frozen=True)
class QualityConfig:
    """``[quality]``: data-quality checks of a recording (docs/method.md §Data quality)."""

    include_suspect: bool = False  # analyse trials that failed a check (status suspect)
    upper_arm_m: tuple[float, float] = (0.18, 0.45)  # accepted median S-E length
    forearm_m: tuple[float, float] = (0.15, 0.40)  # accepted median E-W length
    hand_m: tuple[float, float] = (0.04, 0.30)  # accepted median W-F length (F != W)
    forearm_ratio: tuple[float, float] = (0.5, 1.5)  # accepted forearm / upper arm
    max_length_spread: float = 0.25  # (p99 - p1) / median of a segment length over frames
    min_hand_separation_m: float = 0.02  # median |W_right - W_left| below: one track twice
    max_interpolated_share: float = 0.1  # of the frames


@dataclass(frozen=True)
class SwivelConfig:
    """``[swivel]``: where Φ is well defined (docs/method.md §Swivel conditioning)."""

    min_elbow_flexion_deg: float = 15.0  # straighter elbows: Φ ill-defined
    min_sw_tilt_deg: float = 10.0  # SW line nearer vertical: Φ's reference ill-conditioned
    max_ill_share: float = 0.2  # more of a movement ill-defined: its ΔΦ is NULL
    include_ill_conditioned: bool = False  # keep such movements in the Φ statistics


@dataclass(frozen=True)
class PrimitivesConfig:
    """Per-frame element activity and segment merging (docs/method.md §Segments)."""

    active_fraction: float = 0.05  # element active above this fraction of its own peak speed
    phi_floor_radps: float = 0.05  # absolute noise floors
    p_floor_mps: float = 0.02
    o_floor_radps: float = 0.05
    min_segment_s: float = 0.05  # shorter segments merge into a neighbour
    profile_correction: bool = True  # extend active runs to the cosine-bell / min-jerk profile
    profile_fit: bool = True  # then refine each widened run by a least-squares profile fit


@dataclass(frozen=True)
class MpcsiConfig:
    """HAMP selection by MPCSI (eq. 4–6)."""

    selection_margin: float = 0.01  # HAMPs within this of the best mean MPCSI are selected too


@dataclass(frozen=True)
class BandsConfig:
    """R_Φ–R_d band relations (paper Fig. 6)."""

    quantiles: tuple[float, float, float] = (0.1, 0.5, 0.9)
    n_knots: int = 12
    min_trials: int = 20  # fewer trials in a task/phase: the band is not fitted
    knot_quantile_range: tuple[float, float] = (0.02, 0.98)  # knots span these R_d quantiles
    min_trials_per_knot: int = 30  # fewer knots than n_knots on small data sets
    n_bootstrap: int = 200  # resamples for the saturation R_d interval
    saturation_alpha: float = 0.05  # F-test level: a rise-then-plateau beats a constant
    outlier_mad: float = 3.5  # saturation refit without residuals beyond this many robust SDs
    seed: int = 0  # bootstrap resampling


@dataclass(frozen=True)
class FittsConfig:
    """Fitts' law regression (eq. 8)."""

    default_width_m: float = 0.02  # the paper's W = 20 mm
    min_trials: int = 5


@dataclass(frozen=True)
class PostureConfig:
    """Static human-like swivel-angle model."""

    holdout_fraction: float = 0.2
    seed: int = 0
    min_postures: int = 10  # fewer usable static postures in a task: no model


@dataclass(frozen=True)
class Config:
    """The whole pipeline configuration."""

    ingest: IngestConfig = field(default_factory=IngestConfig)
    filter: FilterConfig = field(default_factory=FilterConfig)
    movement: MovementConfig = field(default_factory=MovementConfig)
    quality: QualityConfig = field(default_factory=QualityConfig)
    swivel: SwivelConfig = field(default_factory=SwivelConfig)
    primitives: PrimitivesConfig = field(default_factory=PrimitivesConfig)
    mpcsi: MpcsiConfig = field(default_factory=MpcsiConfig)
    bands: BandsConfig = field(default_factory=BandsConfig)
    fitts: FittsConfig = field(default_factory=FittsConfig)
    posture: PostureConfig = field(default_factory=PostureConfig)


class Range(NamedTuple):
    """An interval of allowed values: ``lo ≤ v ≤ hi``, with ``<`` at an open end."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, value: float) -> bool:
        """Whether ``value`` is a finite number inside the interval (NaN and ±inf are not)."""
        if not math.isfinite(value):
            return False
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return above and below

    def rule(self) -> str:
        """The check in words, e.g. ``>= 1 and <= 8``."""
        return (f"{'>' if self.lo_open else '>='} {_number(self.lo)} and "
                f"{'<' if self.hi_open else '<='} {_number(self.hi)}")


def _number(value: float) -> str:
    """A bound as written in the docs: whole numbers without a decimal point."""
    return str(int(value)) if float(value).is_integer() else repr(float(value))


_SEED = Range(0, 2**32 - 1)
_COUNT = Range(1, 1_000_000)

#: The allowed range of every numeric setting, by (section, key); a list or tuple setting's
#: range holds for each of its values. Written once here and quoted in
#: ``default_config.toml``'s comments. The bounds keep every setting finite and keep the
#: memory and time of a run bounded by the data, not by the setting:
#:
#: - ``[filter] cutoff_hz`` in (0, 60] Hz: 60 Hz is the Nyquist frequency of 120 Hz, the lowest
#:   frame rate expected (Motive's). At ingest each recording is checked again against its
#:   own rate (cutoff < fs/2, else the file is skipped with that reason).
#: - ``[filter] order`` in [1, 8]: higher Butterworth orders are numerically fragile and
#:   ring; 8 is already steeper than any motion-capture smoothing needs.
#: - ``[bands] n_bootstrap`` in [40, 2000]: at least 40 resamples, so the 2.5 % and 97.5 %
#:   percentiles of the interval are distinct resamples; at most 2,000, because the resample
#:   weights are held at once (about 90 bytes × n_bootstrap × trials of a phase: 0.9 GB at
#:   the paper design's 4,950 delivery trials).
#: - ``[movement] peak_window_frames`` odd in [3, 1001] (8.3 s at 120 Hz, longer than any
#:   reach; the window is clipped to the recording), ``min_frames`` in [3, 10000].
#: - ``[bands] n_knots`` in [3, 50] (fewer than 3 is raised to 3 by the fit; each knot is a
#:   column of the quantile regression).
#: - Fractions and probabilities in (0, 1); noise floors and margins ≥ 0 and bounded;
#:   ``min_segment_s`` in [0, 10] s (0: no merging), the Motive frame time in (0, 1] s; trial
#:   counts in [1, 10⁶]; seeds in [0, 2³² − 1]; ``[ingest] workers`` in [0, 256] (0 = CPUs).
#:
#: ``default_config.toml`` writes each as ``range [lo, hi]`` (a round bracket: that end
#: excluded) and messages as ``must be >= lo and <= hi, got VALUE``.
RANGES: dict[tuple[str, str], Range] = {
    ("ingest", "workers"): Range(0, 256),
    ("ingest", "motive_hand_length_m"): Range(0, 0.5),
    ("ingest", "motive_frame_time_s"): Range(0, 1, lo_open=True),
    ("ingest", "max_gap_frames"): Range(0, 10_000),
    ("ingest", "max_joint_speed_mps"): Range(0, 1000, lo_open=True),
    ("ingest", "max_abs_position_m"): Range(0, 1e6, lo_open=True),
    ("ingest", "max_abs_angle_deg"): Range(0, 1e9, lo_open=True),
    ("ingest", "max_rest_pose_share"): Range(0, 0.5),
    ("filter", "order"): Range(1, 8),
    ("filter", "cutoff_hz"): Range(0, 60, lo_open=True),
    ("movement", "onset_fraction"): Range(0, 1, lo_open=True, hi_open=True),
    ("movement", "min_peak_speed_mps"): Range(0, 10),
    ("movement", "fit_margin_fraction"): Range(0, 1),
    ("movement", "min_frames"): Range(3, 10_000),
    ("movement", "peak_window_frames"): Range(3, 1001),
    ("movement", "separation_fraction"): Range(0, 1, lo_open=True, hi_open=True),
    ("movement", "carry_distance_m"): Range(0, 10, lo_open=True),
    ("quality", "upper_arm_m"): Range(0, 10),
    ("quality", "forearm_m"): Range(0, 10),
    ("quality", "hand_m"): Range(0, 10),
    ("quality", "forearm_ratio"): Range(0, 100),
    ("quality", "max_length_spread"): Range(0, 100),
    ("quality", "min_hand_separation_m"): Range(0, 10),
    ("quality", "max_interpolated_share"): Range(0, 1),
    ("swivel", "min_elbow_flexion_deg"): Range(0, 90, hi_open=True),
    ("swivel", "min_sw_tilt_deg"): Range(0, 90, hi_open=True),
    ("swivel", "max_ill_share"): Range(0, 1),
    ("primitives", "active_fraction"): Range(0, 1, lo_open=True, hi_open=True),
    ("primitives", "phi_floor_radps"): Range(0, 10),
    ("primitives", "p_floor_mps"): Range(0, 10),
    ("primitives", "o_floor_radps"): Range(0, 10),
    ("primitives", "min_segment_s"): Range(0, 10),
    ("mpcsi", "selection_margin"): Range(0, 1),
    ("bands", "quantiles"): Range(0, 1, lo_open=True, hi_open=True),
    ("bands", "n_knots"): Range(3, 50),
    ("bands", "min_trials"): _COUNT,
    ("bands", "knot_quantile_range"): Range(0, 1),
    ("bands", "min_trials_per_knot"): _COUNT,
    ("bands", "n_bootstrap"): Range(40, 2000),
    ("bands", "saturation_alpha"): Range(0, 1, lo_open=True, hi_open=True),
    ("bands", "outlier_mad"): Range(1, 100),
    ("bands", "seed"): _SEED,
    ("fitts", "default_width_m"): Range(0, 1, lo_open=True),
    ("fitts", "min_trials"): _COUNT,
    ("posture", "holdout_fraction"): Range(0, 1, lo_open=True, hi_open=True),
    ("posture", "seed"): _SEED,
    ("posture", "min_postures"): _COUNT,
}

#: String settings and their allowed values (``[ingest] profile`` is checked at ingest).
CHOICES: dict[tuple[str, str], tuple[str, ...]] = {
    ("ingest", "unit"): ("auto", "m", "cm", "mm", "in", "cmu"),
    ("ingest", "up_axis"): ("auto", *UP_AXIS_LABELS),
    ("filter", "kind"): ("butterworth", "none"),
    ("movement", "window_method"): ("fit", "corrected"),
    ("movement", "select"): ("fastest", "first", "last", "largest"),
}


def _coerce(value: Any, expected: Any, where: str, problems: list[str]) -> Any:
    """Check one TOML value against the field's annotated type; ints are accepted as floats."""
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    origin = getattr(expected, "__origin__", None)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            problems.append(f"{where}: expected a list, got {type(value).__name__}")
            return value
        args = expected.__args__
        if len(args) != len(value):
            problems.append(f"{where}: expected {len(args)} values, got {len(value)}")
            return value
        return tuple(_coerce(v, t, f"{where}[{i}]", problems) for i, (v, t) in
                     enumerate(zip(value, args, strict=True)))
    if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
        problems.append(f"{where}: expected {expected.__name__}, got {type(value).__name__}"
                        f" ({value!r})")
    return value


def config_from_dict(data: dict[str, Any], source: str = "<dict>") -> Config:
    """Build a :class:`Config` from nested mappings, validating every key, type and range.

    A wrongly typed value is reported and its default used for the remaining checks, so
    that one error lists the type problems and the range problems together.

    Raises
    ------
    ConfigError
        Listing every unknown section or key, every wrongly typed value and every number
        outside its :data:`RANGES` entry (key, value and range).
    """
    problems: list[str] = []
    sections: dict[str, Any] = {}
    section_types = get_type_hints(Config)
    for name, table in data.items():
        if name not in section_types:
            problems.append(f"unknown section [{name}] (known: {', '.join(section_types)})")
            continue
        if not isinstance(table, dict):
            problems.append(f"[{name}] must be a table")
            continue
        cls = section_types[name]
        hints = get_type_hints(cls)
        values = {}
        for key, value in table.items():
            if key not in hints:
                problems.append(f"[{name}] unknown key {key!r} (known: {', '.join(hints)})")
                continue
            before = len(problems)
            coerced = _coerce(value, hints[key], f"[{name}] {key}", problems)
            if len(problems) == before:
                values[key] = coerced
        sections[name] = cls(**values)
    config = Config(**sections)
    problems += config_problems(config)
    if problems:
        raise ConfigError(f"{source}: invalid config:\n  " + "\n  ".join(problems))
    return config


def config_problems(config: Config) -> list[str]:
    """Every value outside :data:`RANGES` or :data:`CHOICES`, and the ordering rules.

    Each problem names the key, the rule and the value, e.g. ``[filter] order must be >= 1
    and <= 8, got 1000``.
    """
    problems: list[str] = []
    for (section, key), allowed in CHOICES.items():
        value = getattr(getattr(config, section), key)
        if value not in allowed:
            names = [repr(a) for a in allowed]
            problems.append(f"[{section}] {key} must be {', '.join(names[:-1])} or "
                            f"{names[-1]}, got {value!r}")
    for (section, key), bounds in RANGES.items():
        value = getattr(getattr(config, section), key)
        items = list(enumerate(value)) if isinstance(value, tuple) else [(None, value)]
        for i, item in items:
            if not bounds.contains(item):
                where = key if i is None else f"{key}[{i}]"
                problems.append(f"[{section}] {where} must be {bounds.rule()}, got {item!r}")
    if config.movement.peak_window_frames % 2 == 0:
        problems.append("[movement] peak_window_frames must be odd, got "
                        f"{config.movement.peak_window_frames}")
    q = config.bands.quantiles
    if all(map(math.isfinite, q)) and not q[0] < q[1] < q[2]:
        problems.append(f"[bands] quantiles must be increasing, got {list(q)}")
    for section, key in (("bands", "knot_quantile_range"), ("quality", "upper_arm_m"),
                         ("quality", "forearm_m"), ("quality", "hand_m"),
                         ("quality", "forearm_ratio")):
        lo, hi = getattr(getattr(config, section), key)
        if math.isfinite(lo) and math.isfinite(hi) and not lo < hi:
            problems.append(f"[{section}] {key} must be increasing, got {[lo, hi]}")
    return problems


def validate_config(config: Config, source: str = "<config>") -> None:
    """Raise :class:`ConfigError` listing every :func:`config_problems` entry, if any."""
    problems = config_problems(config)
    if problems:
        raise ConfigError(f"{source}: invalid config:\n  " + "\n  ".join(problems))


def load_config(path: str | Path | None = None) -> Config:
    """Load the config from a TOML file, or the defaults when ``path`` is None."""
    if path is None:
        return Config()
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: config file not found") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    return config_from_dict(data, str(path))


def config_to_dict(config: Config) -> dict[str, Any]:
    """The effective config as plain JSON-able mappings (tuples become lists)."""
    return json.loads(json.dumps(dataclasses.asdict(config)))


def config_json(config: Config, section: str | None = None) -> str:
    """Canonical JSON of the config (or one section): sorted keys, used for hashing."""
    data = config_to_dict(config)
    if section is not None:
        data = data[section]
    return json.dumps(data, sort_keys=True, separators=(",", ":"))
