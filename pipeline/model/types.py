"""The model file as typed, frozen objects (mirrors ``schema.json`` key for key).

:meth:`Model.from_json` checks the major version, validates against the JSON Schema
(:func:`pipeline.model.io.validate_model`) and then parses, raising :class:`ModelError`
with the key path (``tasks.pickup.phases.1.r_phi_band.lo``) for anything the schema lets
through but no reader can use (band curves of another length than their knots, knots that
decrease, non-finite numbers). :meth:`to_json` gives the dict back: ``X.from_json(d).to_json()
== d`` for every valid ``d``.

Conventions, the same in every class:

- Attribute names are the JSON keys (units in the names: ``W_m``, ``phi_M_rad``); the phase
  keys ``"1"``, ``"2"`` are :attr:`Phases.phase_1`, :attr:`Phases.phase_2`.
- JSON ``null`` and an absent optional key are both ``None`` to a reader; ``omitted`` records
  which optional keys the source left out, so that :meth:`to_json` writes the same keys back
  (an object built in code has ``omitted`` empty and writes every key, ``None`` as null,
  except optional keys the schema does not allow to be null, which are left out when None).
- Arrays are tuples, objects of free keys read-only mappings in the source's order; numbers
  keep their JSON type (an ``int`` stays an ``int``), so the round trip is exact.
- ``extra`` holds keys the schema does not name (a later minor version's additions), written
  back unchanged.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar, cast

from pipeline.errors import ModelError
from pipeline.model.io import check_schema_version, validate_model

_EMPTY: Mapping[str, Any] = MappingProxyType({})


def _frozen_mapping(values: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(dict(values))


class _Reader:
    """Typed access to one JSON object at ``path``; every failure names the key path.

    ``known`` are the keys the schema names (the rest go to :attr:`extra`), ``optional`` the
    ones it does not require (those absent go to :attr:`omitted`).
    """

    def __init__(self, data: object, path: str, known: tuple[str, ...],
                 optional: tuple[str, ...]) -> None:
        if not isinstance(data, Mapping):
            raise ModelError(f"{path or '<root>'}: expected an object, got "
                             f"{type(data).__name__}")
        self.data, self.path = data, path
        self.omitted = frozenset(key for key in optional if key not in data)
        self.extra = _frozen_mapping({k: copy.deepcopy(v) for k, v in data.items()
                                      if k not in known})

    def where(self, key: str) -> str:
        """The key path of ``key`` (dot-separated)."""
        return f"{self.path}.{key}" if self.path else key

    def part(self, key: str) -> object:
        """The raw value of a required key."""
        if key not in self.data:
            raise ModelError(f"{self.where(key)}: missing")
        return self.data[key]

    def _value(self, key: str, ok: Callable[[object], bool], expected: str, *,
               required: bool, nullable: bool) -> Any:
        if key not in self.data:
            if required:
                raise ModelError(f"{self.where(key)}: missing")
            return None
        value = self.data[key]
        if value is None and nullable:
            return None
        if not ok(value):
            raise ModelError(f"{self.where(key)}: expected {expected}"
                             f"{' or null' if nullable else ''}, got {value!r}")
        return value

    def number(self, key: str) -> float:
        """A required finite number."""
        return cast(float, self._value(key, _is_number, "a finite number", required=True,
                                       nullable=False))

    def maybe_number(self, key: str, *, required: bool = True, nullable: bool = True
                     ) -> float | None:
        """A finite number, None when null (``nullable``) or absent (not ``required``)."""
        return cast(float | None, self._value(key, _is_number, "a finite number",
                                              required=required, nullable=nullable))

    def integer(self, key: str) -> int:
        """A required integer."""
        return cast(int, self._value(key, _is_integer, "an integer", required=True,
                                     nullable=False))

    def maybe_integer(self, key: str) -> int | None:
        """An optional integer (None when absent)."""
        return cast(int | None, self._value(key, _is_integer, "an integer", required=False,
                                            nullable=False))

    def string(self, key: str) -> str:
        """A required string."""
        return cast(str, self._value(key, _is_string, "a string", required=True,
                                     nullable=False))

    def maybe_string(self, key: str, *, nullable: bool = False) -> str | None:
        """An optional string (None when absent, or null if ``nullable``)."""
        return cast(str | None, self._value(key, _is_string, "a string", required=False,
                                            nullable=nullable))

    def numbers(self, key: str) -> tuple[float, ...]:
        """A required array of finite numbers."""
        return tuple(self._value(key, _is_numbers, "an array of finite numbers",
                                 required=True, nullable=False))

    def maybe_numbers(self, key: str, *, nullable: bool = False) -> tuple[float, ...] | None:
        """An optional array of finite numbers (None when absent, or null if ``nullable``)."""
        value = self._value(key, _is_numbers, "an array of finite numbers", required=False,
                            nullable=nullable)
        return None if value is None else tuple(value)

    def strings(self, key: str) -> tuple[str, ...]:
        """A required array of strings."""
        return tuple(self._value(key, _is_strings, "an array of strings", required=True,
                                 nullable=False))

    def maybe_strings(self, key: str) -> tuple[str, ...] | None:
        """An optional array of strings (None when absent)."""
        value = self._value(key, _is_strings, "an array of strings", required=False,
                            nullable=False)
        return None if value is None else tuple(value)

    def number_map(self, key: str) -> Mapping[str, float]:
        """A required object of finite numbers, read-only, in the source's order."""
        return _frozen_mapping(self._value(key, _is_number_map, "an object of finite numbers",
                                           required=True, nullable=False))

    def maybe_nullable_number_map(self, key: str) -> Mapping[str, float | None] | None:
        """An optional object of finite numbers or nulls (None when absent)."""
        value = self._value(key, _is_nullable_number_map,
                            "an object of finite numbers or nulls", required=False,
                            nullable=False)
        return None if value is None else _frozen_mapping(value)

    def obj(self, key: str) -> Mapping[str, Any]:
        """A required free-form object, deep-copied and read-only at the top level."""
        return _frozen_mapping(copy.deepcopy(dict(self._value(
            key, _is_mapping, "an object", required=True, nullable=False))))

    def maybe_counts(self, key: str) -> Mapping[str, int] | None:
        """An optional object of integer counts (None when absent)."""
        value = self._value(key, _is_counts, "an object of integers", required=False,
                            nullable=False)
        return None if value is None else _frozen_mapping(value)


def _is_number(value: object) -> bool:
    return (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value))


def _is_integer(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_string(value: object) -> bool:
    return isinstance(value, str)


def _is_mapping(value: object) -> bool:
    return isinstance(value, Mapping)


def _is_numbers(value: object) -> bool:
    return isinstance(value, list | tuple) and all(_is_number(v) for v in value)


def _is_strings(value: object) -> bool:
    return isinstance(value, list | tuple) and all(isinstance(v, str) for v in value)


def _is_number_map(value: object) -> bool:
    return isinstance(value, Mapping) and all(_is_number(v) for v in value.values())


def _is_nullable_number_map(value: object) -> bool:
    return isinstance(value, Mapping) and all(v is None or _is_number(v)
                                              for v in value.values())


def _is_counts(value: object) -> bool:
    return isinstance(value, Mapping) and all(_is_integer(v) for v in value.values())


def _write(obj: Any, not_null: tuple[str, ...] = ()) -> dict[str, Any]:
    """The JSON object of a typed object: its ``_KNOWN`` keys in order, then ``extra``.

    Keys in ``omitted`` are left out, and so are None values of ``not_null`` keys (optional
    keys the schema does not allow to be null).
    """
    out = {}
    for key in obj._KNOWN:
        value = getattr(obj, key)
        if key not in obj.omitted and not (value is None and key in not_null):
            out[key] = _to_json(value)
    out.update({k: copy.deepcopy(v) for k, v in obj.extra.items()})
    return out


def _to_json(value: Any) -> Any:
    if hasattr(value, "to_json"):
        return value.to_json()
    if isinstance(value, tuple):
        return [_to_json(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _to_json(v) for k, v in value.items()}
    return copy.deepcopy(value)


@dataclass(frozen=True, slots=True)
class RPhiBand:
    """``phases.<scope>.r_phi_band``: the R_Φ band over R_d (Fig. 6) and its saturation.

    ``r_d`` are the knots (non-decreasing), ``lo``, ``median``, ``hi`` the quantile curves of
    R_Φ there, one value per knot (linear between knots; eq. 9–10 draw inside [lo, hi]);
    ``saturation_r_d`` is the break of the rise-then-plateau fit and ``saturation_r_phi`` the
    plateau R_Φ beyond it (None when not fitted). ``decision_r_d`` is Fig. 8's threshold:
    the R_d from which Φ lasts the scope in the majority of movements (None when there is
    no switch or too little data, ``decision_status`` says which; a file from before schema
    1.1 has neither, and the planner then uses ``saturation_r_d``). Knots may be empty (a
    band without data).
    """

    r_d: tuple[float, ...]
    lo: tuple[float, ...]
    median: tuple[float, ...]
    hi: tuple[float, ...]
    saturation_r_d: float | None
    quantiles: tuple[float, ...] | None = None
    saturation_r_d_ci95: tuple[float, ...] | None = None
    saturation_r_phi: float | None = None
    status: str | None = None
    reason: str | None = None
    n: int | None = None
    decision_r_d: float | None = None
    decision_r_d_ci95: tuple[float, ...] | None = None
    decision_status: str | None = None
    decision_reason: str | None = None
    decision_n: int | None = None
    omitted: frozenset[str] = frozenset()
    extra: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    _OPTIONAL: ClassVar = ("quantiles", "saturation_r_d_ci95", "saturation_r_phi", "status",
                           "reason", "n", "decision_r_d", "decision_r_d_ci95",
                           "decision_status", "decision_reason", "decision_n")
    _KNOWN: ClassVar = ("r_d", "lo", "median", "hi", "saturation_r_d", *_OPTIONAL)

    @classmethod
    def from_json(cls, data: object, path: str = "r_phi_band") -> RPhiBand:
        """Parse a schema-valid band; :class:`ModelError` naming the key path otherwise."""
        r = _Reader(data, path, cls._KNOWN, cls._OPTIONAL)
        band = cls(r_d=r.numbers("r_d"), lo=r.numbers("lo"), median=r.numbers("median"),
                   hi=r.numbers("hi"), saturation_r_d=r.maybe_number("saturation_r_d"),
                   quantiles=r.maybe_numbers("quantiles"),
                   saturation_r_d_ci95=r.maybe_numbers("saturation_r_d_ci95", nullable=True),
                   saturation_r_phi=r.maybe_number("saturation_r_phi", required=False),
                   status=r.maybe_string("status"),
                   reason=r.maybe_string("reason", nullable=True),
                   n=r.maybe_integer("n"),
                   decision_r_d=r.maybe_number("decision_r_d", required=False),
                   decision_r_d_ci95=r.maybe_numbers("decision_r_d_ci95", nullable=True),
                   decision_status=r.maybe_string("decision_status"),
                   decision_reason=r.maybe_string("decision_reason", nullable=True),
                   decision_n=r.maybe_integer("decision_n"), omitted=r.omitted, extra=r.extra)
        for name in ("lo", "median", "hi"):
            curve = getattr(band, name)
            if len(curve) != len(band.r_d):
                raise ModelError(f"{r.where(name)}: {len(curve)} values for "
                                 f"{len(band.r_d)} knots in {r.where('r_d')}")
        if any(b < a for a, b in zip(band.r_d, band.r_d[1:], strict=False)):
            raise ModelError(f"{r.where('r_d')}: the knots decrease ({list(band.r_d)})")
        return band

    def to_json(self) -> dict[str, Any]:
        """The band as the model file writes it."""
        return _write(self, ("quantiles", "status", "n", "decision_status", "decision_n"))


@dataclass(frozen=True, slots=True)
class PhaseModel:
    """``tasks.<task>.phases.<scope>``: HAMP statistics of one scope (whole, 1, 2).

    ``mpcsi`` maps each HAMP to its mean MPCSI (eq. 4–6), in the file's order; ``selected``
    are the HAMPs the analysis selected, best first.
    """

    hamp_frequencies: Mapping[str, float]
    connection_frequencies: Mapping[str, float]
    mpcsi: Mapping[str, float]
    selected: tuple[str, ...]
    r_phi_band: RPhiBand
    n_distinct_hamps: int | None = None
    omitted: frozenset[str] = frozenset()
    extra: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    _OPTIONAL: ClassVar = ("n_distinct_hamps",)
    _KNOWN: ClassVar = ("n_distinct_hamps", "hamp_frequencies", "connection_frequencies",
                        "mpcsi", "selected", "r_phi_band")

    @classmethod
    def from_json(cls, data: object, path: str = "phase") -> PhaseModel:
        """Parse a schema-valid phase; :class:`ModelError` naming the key path otherwise."""
        r = _Reader(data, path, cls._KNOWN, cls._OPTIONAL)
        return cls(hamp_frequencies=r.number_map("hamp_frequencies"),
                   connection_frequencies=r.number_map("connection_frequencies"),
                   mpcsi=r.number_map("mpcsi"), selected=r.strings("selected"),
                   r_phi_band=RPhiBand.from_json(r.part("r_phi_band"), r.where("r_phi_band")),
                   n_distinct_hamps=r.maybe_integer("n_distinct_hamps"), omitted=r.omitted,
                   extra=r.extra)

    def to_json(self) -> dict[str, Any]:
        """The phase as the model file writes it."""
        return _write(self, self._OPTIONAL)


@dataclass(frozen=True, slots=True)
class Phases:
    """``tasks.<task>.phases``: the whole movement (``"whole"``) and its phases ``"1"``, ``"2"``.

    The phases split the movement at the peak hand speed (§3.1).
    """

    whole: PhaseModel
    phase_1: PhaseModel
    phase_2: PhaseModel

    _SCOPES: ClassVar = (("whole", "whole"), ("1", "phase_1"), ("2", "phase_2"))

    @classmethod
    def from_json(cls, data: object, path: str = "phases") -> Phases:
        """Parse the three scopes; :class:`ModelError` naming the key path otherwise."""
        r = _Reader(data, path, tuple(key for key, _ in cls._SCOPES), ())
        if r.extra:
            raise ModelError(f"{path}: unknown scopes {sorted(r.extra)} (expected whole, 1, 2)")
        return cls(*(PhaseModel.from_json(r.part(key), r.where(key)) for key, _ in cls._SCOPES))

    def to_json(self) -> dict[str, Any]:
        """The phases as the model file writes them."""
        return {key: getattr(self, name).to_json() for key, name in self._SCOPES}


@dataclass(frozen=True, slots=True)
class Fitts:
    """``tasks.<task>.fitts``: T = a + b·log2(2A/W) (eq. 8); a (s), b (s/bit), W (m).

    ``a``, ``b`` and ``r2`` are None when the fit had too little data.
    """

    a: float | None
    b: float | None
    W_m: float
    n: int
    r2: float | None
    a_ci95: tuple[float, ...] | None = None
    b_ci95: tuple[float, ...] | None = None
    status: str | None = None
    omitted: frozenset[str] = frozenset()
    extra: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    _OPTIONAL: ClassVar = ("a_ci95", "b_ci95", "status")
    _KNOWN: ClassVar = ("a", "b", "W_m", "n", "r2", *_OPTIONAL)

    @classmethod
    def from_json(cls, data: object, path: str = "fitts") -> Fitts:
        """Parse a schema-valid fit; :class:`ModelError` naming the key path otherwise."""
        r = _Reader(data, path, cls._KNOWN, cls._OPTIONAL)
        w_m = r.number("W_m")
        if not w_m > 0:
            raise ModelError(f"{r.where('W_m')}: must be positive, got {w_m}")
        return cls(a=r.maybe_number("a"), b=r.maybe_number("b"), W_m=w_m, n=r.integer("n"),
                   r2=r.maybe_number("r2"),
                   a_ci95=r.maybe_numbers("a_ci95", nullable=True),
                   b_ci95=r.maybe_numbers("b_ci95", nullable=True),
                   status=r.maybe_string("status"), omitted=r.omitted, extra=r.extra)

    def to_json(self) -> dict[str, Any]:
        """The fit as the model file writes it."""
        return _write(self, ("status",))


@dataclass(frozen=True, slots=True)
class Ranges:
    """``tasks.<task>.ranges``: Φ_M (rad) and P_M (m) of R_d (eq. 7); None when undefined."""

    phi_M_rad: float | None
    p_M_m: float | None
    n_participants: int | None = None
    statistic: str | None = None
    omitted: frozenset[str] = frozenset()
    extra: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    _OPTIONAL: ClassVar = ("n_participants", "statistic")
    _KNOWN: ClassVar = ("phi_M_rad", "p_M_m", *_OPTIONAL)

    @classmethod
    def from_json(cls, data: object, path: str = "ranges") -> Ranges:
        """Parse schema-valid ranges; :class:`ModelError` naming the key path otherwise."""
        r = _Reader(data, path, cls._KNOWN, cls._OPTIONAL)
        return cls(phi_M_rad=r.maybe_number("phi_M_rad"), p_M_m=r.maybe_number("p_M_m"),
                   n_participants=r.maybe_integer("n_participants"),
                   statistic=r.maybe_string("statistic"), omitted=r.omitted, extra=r.extra)

    def to_json(self) -> dict[str, Any]:
        """The ranges as the model file writes them."""
        return _write(self, self._OPTIONAL)


@dataclass(frozen=True, slots=True)
class SwivelModel:
    """``tasks.<task>.swivel_model``: the static human-like swivel angle Φ (rad).

    Φ = ``intercept_rad`` + Σ ``coefficients_rad[i]`` · x[``inputs[i]``], x = (wrist −
    shoulder) / ``arm_length_m`` in the body frame ``frame`` describes; the fitted numbers
    are None (the coefficients empty) when the fit had too little data.
    """

    form: str
    inputs: tuple[str, ...] | None = None
    intercept_rad: float | None = None
    coefficients_rad: tuple[float, ...] | None = None
    arm_length_m: float | None = None
    rms_error_deg: float | None = None
    heldout_rms_error_deg: float | None = None
    n: int | None = None
    status: str | None = None
    frame: str | None = None
    omitted: frozenset[str] = frozenset()
    extra: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    _OPTIONAL: ClassVar = ("inputs", "intercept_rad", "coefficients_rad", "arm_length_m",
                           "rms_error_deg", "heldout_rms_error_deg", "n", "status", "frame")
    _KNOWN: ClassVar = ("form", *_OPTIONAL)

    @classmethod
    def from_json(cls, data: object, path: str = "swivel_model") -> SwivelModel:
        """Parse a schema-valid swivel model; :class:`ModelError` naming the key path."""
        r = _Reader(data, path, cls._KNOWN, cls._OPTIONAL)
        return cls(form=r.string("form"), inputs=r.maybe_strings("inputs"),
                   intercept_rad=r.maybe_number("intercept_rad", required=False),
                   coefficients_rad=r.maybe_numbers("coefficients_rad"),
                   arm_length_m=r.maybe_number("arm_length_m", required=False),
                   rms_error_deg=r.maybe_number("rms_error_deg", required=False),
                   heldout_rms_error_deg=r.maybe_number("heldout_rms_error_deg",
                                                        required=False),
                   n=r.maybe_integer("n"), status=r.maybe_string("status"),
                   frame=r.maybe_string("frame"), omitted=r.omitted, extra=r.extra)

    def to_json(self) -> dict[str, Any]:
        """The swivel model as the model file writes it."""
        return _write(self, ("inputs", "coefficients_rad", "n", "status", "frame"))


@dataclass(frozen=True, slots=True)
class TaskModel:
    """``tasks.<task>``: everything the planner reads for one task (paper §5).

    ``status`` is ``ok``, ``partial`` or ``insufficient_data`` (then ``reasons`` says why and
    the unfitted numbers are None); ``duration_ratios`` are medians of R_Φ, R_P, R_O, R_Φ1,
    R_Φ2 over the task's trials.
    """

    status: str
    n_trials: int
    fitts: Fitts
    ranges: Ranges
    swivel_model: SwivelModel
    phases: Phases
    reasons: tuple[str, ...] | None = None
    duration_ratios: Mapping[str, float | None] | None = None
    omitted: frozenset[str] = frozenset()
    extra: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    _OPTIONAL: ClassVar = ("reasons", "duration_ratios")
    _KNOWN: ClassVar = ("status", "reasons", "n_trials", "fitts", "ranges", "swivel_model",
                        "duration_ratios", "phases")

    @classmethod
    def from_json(cls, data: object, path: str = "task") -> TaskModel:
        """Parse a schema-valid task; :class:`ModelError` naming the key path otherwise."""
        r = _Reader(data, path, cls._KNOWN, cls._OPTIONAL)
        return cls(status=r.string("status"), n_trials=r.integer("n_trials"),
                   fitts=Fitts.from_json(r.part("fitts"), r.where("fitts")),
                   ranges=Ranges.from_json(r.part("ranges"), r.where("ranges")),
                   swivel_model=SwivelModel.from_json(r.part("swivel_model"),
                                                      r.where("swivel_model")),
                   phases=Phases.from_json(r.part("phases"), r.where("phases")),
                   reasons=r.maybe_strings("reasons"),
                   duration_ratios=r.maybe_nullable_number_map("duration_ratios"),
                   omitted=r.omitted, extra=r.extra)

    def to_json(self) -> dict[str, Any]:
        """The task as the model file writes it."""
        return _write(self, self._OPTIONAL)


@dataclass(frozen=True, slots=True)
class Provenance:
    """``provenance``: the data and the effective config the model was fitted from."""

    dataset_sha256: str
    n_trials: int
    n_skipped: int
    config: Mapping[str, Any]
    skipped_reasons: Mapping[str, int] | None = None
    omitted: frozenset[str] = frozenset()
    extra: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    _OPTIONAL: ClassVar = ("skipped_reasons",)
    _KNOWN: ClassVar = ("dataset_sha256", "n_trials", "n_skipped", "skipped_reasons", "config")

    @classmethod
    def from_json(cls, data: object, path: str = "provenance") -> Provenance:
        """Parse a schema-valid provenance; :class:`ModelError` naming the key path."""
        r = _Reader(data, path, cls._KNOWN, cls._OPTIONAL)
        return cls(dataset_sha256=r.string("dataset_sha256"), n_trials=r.integer("n_trials"),
                   n_skipped=r.integer("n_skipped"), config=r.obj("config"),
                   skipped_reasons=r.maybe_counts("skipped_reasons"), omitted=r.omitted,
                   extra=r.extra)

    def to_json(self) -> dict[str, Any]:
        """The provenance as the model file writes it."""
        return _write(self, self._OPTIONAL)


@dataclass(frozen=True, slots=True)
class Model:
    """The model file: versions, provenance and one :class:`TaskModel` per task."""

    schema_version: str
    pipeline_version: str
    created: str
    provenance: Provenance
    tasks: Mapping[str, TaskModel]
    content_sha256: str | None = None
    omitted: frozenset[str] = frozenset()
    extra: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    _OPTIONAL: ClassVar = ("content_sha256",)
    _KNOWN: ClassVar = ("schema_version", "pipeline_version", "created", "content_sha256",
                        "provenance", "tasks")

    @classmethod
    def from_json(cls, data: object, source: str = "model") -> Model:
        """Check the major version, validate against the schema, then parse.

        Parameters
        ----------
        data
            The model file's content (a JSON object).
        source
            What to call it in error messages (a path).

        Raises
        ------
        ModelError
            An unknown major ``schema_version``, a schema violation (every one listed), or
            a value no reader can use (its key path named).
        """
        if not isinstance(data, Mapping):
            raise ModelError(f"{source}: a model is a JSON object, got {type(data).__name__}")
        check_schema_version(dict(data), source)
        validate_model(dict(data), source)
        r = _Reader(data, "", cls._KNOWN, cls._OPTIONAL)
        tasks = r.part("tasks")
        if not isinstance(tasks, Mapping):
            raise ModelError(f"tasks: expected an object, got {tasks!r}")
        return cls(schema_version=r.string("schema_version"),
                   pipeline_version=r.string("pipeline_version"), created=r.string("created"),
                   provenance=Provenance.from_json(r.part("provenance"), "provenance"),
                   tasks=_frozen_mapping({name: TaskModel.from_json(entry, f"tasks.{name}")
                                          for name, entry in tasks.items()}),
                   content_sha256=r.maybe_string("content_sha256"), omitted=r.omitted,
                   extra=r.extra)

    def to_json(self) -> dict[str, Any]:
        """The model as the file holds it (the dict :meth:`from_json` was given)."""
        return _write(self, self._OPTIONAL)
