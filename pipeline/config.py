"""Typed, frozen configuration: defaults in code, overrides from one TOML file.

Every setting of the pipeline lives here, one dataclass per section. ``load_config`` reads a
TOML file whose tables are the section names (``[filter]``, ``[movement]`` ...) and rejects
unknown sections, unknown keys and wrongly typed values, listing every problem at once.
The effective config (``config_to_dict``) is stored in the database and in the model's
provenance. Nothing is read at import time.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_type_hints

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
    min_sw_tilt_deg: float = 15.0  # postures with SW closer to vertical: Φ ill-conditioned
    min_postures: int = 10  # fewer usable static postures in a task: no model


@dataclass(frozen=True)
class Config:
    """The whole pipeline configuration."""

    ingest: IngestConfig = field(default_factory=IngestConfig)
    filter: FilterConfig = field(default_factory=FilterConfig)
    movement: MovementConfig = field(default_factory=MovementConfig)
    primitives: PrimitivesConfig = field(default_factory=PrimitivesConfig)
    mpcsi: MpcsiConfig = field(default_factory=MpcsiConfig)
    bands: BandsConfig = field(default_factory=BandsConfig)
    fitts: FittsConfig = field(default_factory=FittsConfig)
    posture: PostureConfig = field(default_factory=PostureConfig)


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
    """Build a :class:`Config` from nested mappings, validating every key and type.

    Raises
    ------
    ConfigError
        Listing every unknown section or key and every wrongly typed value.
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
            values[key] = _coerce(value, hints[key], f"[{name}] {key}", problems)
        try:
            sections[name] = cls(**values)
        except (TypeError, ValueError) as exc:  # pragma: no cover - guarded above
            problems.append(f"[{name}]: {exc}")
    if problems:
        raise ConfigError(f"{source}: invalid config:\n  " + "\n  ".join(problems))
    config = Config(**sections)
    validate_config(config, source)
    return config


def validate_config(config: Config, source: str = "<config>") -> None:
    """Check value ranges that types alone cannot express."""
    problems: list[str] = []
    if config.filter.kind not in ("butterworth", "none"):
        problems.append(
            f"[filter] kind must be 'butterworth' or 'none', got {config.filter.kind!r}")
    if config.filter.order < 1:
        problems.append("[filter] order must be >= 1")
    if config.filter.cutoff_hz <= 0:
        problems.append("[filter] cutoff_hz must be > 0")
    if config.ingest.workers < 0:
        problems.append("[ingest] workers must be >= 0")
    if config.ingest.unit not in ("auto", "m", "cm", "mm", "in", "cmu"):
        problems.append(f"[ingest] unit must be auto, m, cm, mm, in or cmu, "
                        f"got {config.ingest.unit!r}")
    if config.ingest.up_axis not in ("auto", *UP_AXIS_LABELS):
        problems.append(f"[ingest] up_axis must be auto or one of {' '.join(UP_AXIS_LABELS)}, "
                        f"got {config.ingest.up_axis!r}")
    if config.ingest.motive_hand_length_m < 0:
        problems.append("[ingest] motive_hand_length_m must be >= 0")
    if config.ingest.motive_frame_time_s <= 0:
        problems.append("[ingest] motive_frame_time_s must be > 0")
    if not 0 < config.movement.onset_fraction < 1:
        problems.append("[movement] onset_fraction must be in (0, 1)")
    if config.movement.window_method not in ("fit", "corrected"):
        problems.append("[movement] window_method must be 'fit' or 'corrected', got "
                        f"{config.movement.window_method!r}")
    if config.movement.fit_margin_fraction < 0:
        problems.append("[movement] fit_margin_fraction must be >= 0")
    if config.movement.min_frames < 3:
        problems.append("[movement] min_frames must be >= 3")
    if config.movement.peak_window_frames < 3 or config.movement.peak_window_frames % 2 == 0:
        problems.append("[movement] peak_window_frames must be odd and >= 3")
    if not 0 < config.primitives.active_fraction < 1:
        problems.append("[primitives] active_fraction must be in (0, 1)")
    if config.primitives.min_segment_s < 0:
        problems.append("[primitives] min_segment_s must be >= 0")
    if config.mpcsi.selection_margin < 0:
        problems.append("[mpcsi] selection_margin must be >= 0")
    q = config.bands.quantiles
    if not (0 < q[0] < q[1] < q[2] < 1):
        problems.append(f"[bands] quantiles must be increasing inside (0, 1), got {q}")
    if config.fitts.default_width_m <= 0:
        problems.append("[fitts] default_width_m must be > 0")
    if not 0 < config.posture.holdout_fraction < 1:
        problems.append("[posture] holdout_fraction must be in (0, 1)")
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
