"""Hostile config values: refused, every one named with its value and range, before any work.

The documented ranges are the ``range ...`` comments of ``pipeline/default_config.toml``;
the tests read them from there (the user's documentation) and check that the validation
accepts what they allow and refuses what they do not. ``hamp run`` with a bad config must
exit 2 and leave the database and the model file as they were.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
import shutil
from pathlib import Path
from typing import Any, get_type_hints

import duckdb
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pipeline
from pipeline import store
from pipeline.cli import main
from pipeline.config import Config, config_from_dict, load_config
from pipeline.errors import ConfigError

DEFAULT_TOML = Path(pipeline.__file__).parent / "default_config.toml"
_INTERVAL = re.compile(r"range ([\[(])(-?[0-9.e+]+), (-?[0-9.e+]+)([\])])")


def _documented_ranges() -> dict[tuple[str, str], tuple[float, float, bool, bool, str]]:
    """(section, key) -> (lo, hi, lo_open, hi_open, rule in words) from the TOML comments."""
    ranges: dict[tuple[str, str], tuple[float, float, bool, bool, str]] = {}
    section = ""
    for line in DEFAULT_TOML.read_text(encoding="utf-8").splitlines():
        head = re.match(r"\[(\w+)\]", line)
        if head:
            section = head.group(1)
            continue
        key = re.match(r"(\w+) = ", line)
        found = _INTERVAL.search(line)
        if key and found:
            lo_open, hi_open = found.group(1) == "(", found.group(4) == ")"
            rule = (f"{'>' if lo_open else '>='} {found.group(2)} and "
                    f"{'<' if hi_open else '<='} {found.group(3)}")
            ranges[(section, key.group(1))] = (float(found.group(2)), float(found.group(3)),
                                               lo_open, hi_open, rule)
    return ranges


DOCUMENTED = _documented_ranges()


def _numeric_fields() -> list[tuple[str, str, Any]]:
    """Every (section, key, type) of Config whose value is a number or a tuple of numbers."""
    out = []
    for section, cls in get_type_hints(Config).items():
        for key, hint in get_type_hints(cls).items():
            if hint in (int, float) or getattr(hint, "__origin__", None) is tuple:
                out.append((section, key, hint))
    return out


def _error(section: str, key: str, value: Any) -> str:
    with pytest.raises(ConfigError) as info:
        config_from_dict({section: {key: value}}, "bad.toml")
    return str(info.value)


def test_every_numeric_setting_has_a_documented_range() -> None:
    scalar = {(s, k) for s, k, hint in _numeric_fields()}
    assert scalar <= set(DOCUMENTED), sorted(scalar - set(DOCUMENTED))


@pytest.mark.parametrize(("section", "key", "hint"), _numeric_fields(),
                         ids=[f"{s}.{k}" for s, k, _ in _numeric_fields()])
def test_nan_inf_and_huge_values_are_refused_naming_the_key(section, key, hint) -> None:
    """NaN, ±inf (floats) and ±10**18 (ints): each named with its key and value."""
    if getattr(hint, "__origin__", None) is tuple:
        default = list(getattr(getattr(Config(), section), key))
        bad_values: list[Any] = [float("nan"), float("inf"), -float("inf")]
        for bad in bad_values:
            value = [bad, *default[1:]]
            text = _error(section, key, value)
            assert f"[{section}] {key}[0] must be" in text and f"got {bad!r}" in text
        return
    bad_values = ([float("nan"), float("inf"), -float("inf")] if hint is float
                  else [10**18, -10**18])
    for bad in bad_values:
        text = _error(section, key, bad)
        assert f"[{section}] {key} must be" in text and f"got {bad!r}" in text, text


def _inside(lo: float, hi: float, is_int: bool) -> list[float]:
    if is_int:
        return [int(lo), int(hi), int((lo + hi) // 2) | 1]  # odd: peak_window_frames
    return [(lo + hi) / 2, lo + (hi - lo) * 1e-6, hi - (hi - lo) * 1e-6]


@pytest.mark.parametrize(("section", "key"), sorted(DOCUMENTED),
                         ids=[f"{s}.{k}" for s, k in sorted(DOCUMENTED)])
def test_documented_range_is_the_validated_range(section, key) -> None:
    """Inside the documented interval is accepted; its open ends and just outside are not."""
    lo, hi, lo_open, hi_open, rule = DOCUMENTED[(section, key)]
    hint = get_type_hints(type(getattr(Config(), section)))[key]
    if getattr(hint, "__origin__", None) is tuple:
        default = list(getattr(getattr(Config(), section), key))

        def set_first(v: float) -> list[float]:
            return [v, *default[1:]]

        config_from_dict({section: {key: set_first(default[0])}})
        for outside in (lo - 1e-9, hi + 1e-9) + ((lo,) if lo_open else ()):
            if outside < default[1]:
                assert f"[{section}] {key}[0] must be {rule}, got {outside!r}" in \
                    _error(section, key, set_first(outside))
        return
    is_int = hint is int
    for value in _inside(lo, hi, is_int):
        if is_int and ((value == lo and lo_open) or (value == hi and hi_open)):
            continue
        config_from_dict({section: {key: value}})
    step = 1 if is_int else max(abs(lo), abs(hi), 1.0) * 1e-9
    outside = [lo - step, hi + step] + ([lo] if lo_open else []) + ([hi] if hi_open else [])
    for value in outside:
        value = int(value) if is_int else float(value)
        if is_int and value % 2 == 0 and key == "peak_window_frames":
            value -= 1 if value < lo else -1  # stay odd: the range, not parity, refuses it
        text = _error(section, key, value)
        assert f"[{section}] {key} must be {rule}, got {value!r}" in text, text


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_any_float_inside_passes_and_outside_fails(data) -> None:
    floats = sorted(k for k in DOCUMENTED
                    if get_type_hints(type(getattr(Config(), k[0])))[k[1]] is float)
    section, key = data.draw(st.sampled_from(floats))
    lo, hi, lo_open, hi_open, rule = DOCUMENTED[(section, key)]
    inside = data.draw(st.floats(lo, hi, exclude_min=lo_open, exclude_max=hi_open))
    config_from_dict({section: {key: inside}})
    outside = data.draw(st.one_of(st.floats(max_value=lo, exclude_max=not lo_open),
                                  st.floats(min_value=hi, exclude_min=not hi_open),
                                  st.just(math.nan)))
    assert f"[{section}] {key} must be {rule}, got {outside!r}" in _error(section, key, outside)


def test_cutoff_rule_at_config_time_is_positive_and_at_most_60_hz() -> None:
    """Config time: 0 < cutoff <= 60 Hz (Nyquist of 120 Hz); the per-file fs/2 check is ingest's."""
    assert config_from_dict({"filter": {"cutoff_hz": 60.0}}).filter.cutoff_hz == 60.0
    assert "[filter] cutoff_hz must be > 0 and <= 60, got 60.5" in \
        _error("filter", "cutoff_hz", 60.5)
    assert "got 0.0" in _error("filter", "cutoff_hz", 0.0)


def test_even_peak_window_and_unordered_tuples_are_refused() -> None:
    assert "[movement] peak_window_frames must be odd, got 12" in \
        _error("movement", "peak_window_frames", 12)
    assert "[bands] quantiles must be increasing" in _error("bands", "quantiles",
                                                             [0.5, 0.4, 0.9])
    assert "[bands] knot_quantile_range must be increasing" in \
        _error("bands", "knot_quantile_range", [0.9, 0.1])


def test_every_problem_of_a_file_in_one_error(tmp_path) -> None:
    """Type problems and range problems together, each with key, value and range."""
    path = tmp_path / "bad.toml"
    path.write_text("[filter]\ncutoff_hz = nan\norder = 1000\n[bands]\nn_bootstrap = "
                    "1000000000\nseed = \"x\"\n[movement]\npeak_window_frames = 100001\n",
                    encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    text = str(info.value)
    assert text.startswith(f"{path}: invalid config:")
    for fragment in ("[filter] cutoff_hz must be > 0 and <= 60, got nan",
                     "[filter] order must be >= 1 and <= 8, got 1000",
                     "[bands] n_bootstrap must be >= 40 and <= 2000, got 1000000000",
                     "[bands] seed: expected int, got str",
                     "[movement] peak_window_frames must be >= 3 and <= 1001, got 100001"):
        assert fragment in text, text


# --- hamp run: exit 2, nothing touched ---------------------------------------------------

RUN_CASES = [
    ("filter", "cutoff_hz", "nan", "[filter] cutoff_hz must be > 0 and <= 60, got nan"),
    ("filter", "cutoff_hz", "inf", "[filter] cutoff_hz must be > 0 and <= 60, got inf"),
    ("filter", "order", "1000", "[filter] order must be >= 1 and <= 8, got 1000"),
    ("filter", "order", "1000000000", "[filter] order must be >= 1 and <= 8, got 1000000000"),
    ("bands", "n_bootstrap", "1000000000",
     "[bands] n_bootstrap must be >= 40 and <= 2000, got 1000000000"),
    ("movement", "peak_window_frames", "1000001",
     "[movement] peak_window_frames must be >= 3 and <= 1001, got 1000001"),
    ("movement", "onset_fraction", "nan", "[movement] onset_fraction must be > 0 and < 1, got nan"),
    ("movement", "min_peak_speed_mps", "nan",
     "[movement] min_peak_speed_mps must be >= 0 and <= 10, got nan"),
    ("movement", "fit_margin_fraction", "inf",
     "[movement] fit_margin_fraction must be >= 0 and <= 1, got inf"),
    ("primitives", "p_floor_mps", "nan",
     "[primitives] p_floor_mps must be >= 0 and <= 10, got nan"),
    ("primitives", "min_segment_s", "nan",
     "[primitives] min_segment_s must be >= 0 and <= 10, got nan"),
    ("mpcsi", "selection_margin", "nan", "[mpcsi] selection_margin must be >= 0 and <= 1, got nan"),
    ("bands", "outlier_mad", "nan", "[bands] outlier_mad must be >= 1 and <= 100, got nan"),
    ("bands", "seed", "-1", "[bands] seed must be >= 0 and <= 4294967295, got -1"),
    ("fitts", "default_width_m", "inf", "[fitts] default_width_m must be > 0 and <= 1, got inf"),
    ("posture", "holdout_fraction", "nan",
     "[posture] holdout_fraction must be > 0 and < 1, got nan"),
    ("swivel", "min_sw_tilt_deg", "nan",
     "[swivel] min_sw_tilt_deg must be >= 0 and < 90, got nan"),
    ("ingest", "motive_frame_time_s", "nan",
     "[ingest] motive_frame_time_s must be > 0 and <= 1, got nan"),
    ("ingest", "workers", "100000", "[ingest] workers must be >= 0 and <= 256, got 100000"),
]


def _digests(db: Path) -> dict[str, tuple[int, int]]:
    """Row count and an order-free hash sum of every table of the database."""
    with duckdb.connect(str(db), read_only=True) as con:
        names = [r[0] for r in con.execute("SELECT table_name FROM duckdb_tables()").fetchall()]
        return {name: con.execute(f'SELECT count(*), sum(hash(t)::HUGEINT) FROM "{name}" t')
                .fetchone() for name in names}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def analysed_digests(analysed_set) -> dict[str, Any]:
    return {"tables": _digests(analysed_set["db"]), "db": _sha256(analysed_set["db"]),
            "model": _sha256(analysed_set["model"])}


@pytest.mark.parametrize(("section", "key", "value", "message"), RUN_CASES,
                         ids=[f"{s}.{k}={v}" for s, k, v, _ in RUN_CASES])
def test_hamp_run_refuses_before_touching_the_database(analysed_set, analysed_digests,
                                                       tmp_path, capsys, section, key, value,
                                                       message) -> None:
    db, model = tmp_path / "hamp.duckdb", tmp_path / "model.json"
    store.copy_database(analysed_set["db"], db)
    shutil.copyfile(analysed_set["model"], model)
    config = tmp_path / "bad.toml"
    config.write_text(f"[{section}]\n{key} = {value}\n", encoding="utf-8")
    capsys.readouterr()
    code = main(["run", "--raw", str(analysed_set["raw"]), "--db", str(db), "--model",
                 str(model), "--config", str(config), "--workers", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and str(config) in err and "Traceback" not in err
    assert _sha256(db) == analysed_digests["db"]  # not even opened for writing
    assert _digests(db) == analysed_digests["tables"]
    assert _sha256(model) == analysed_digests["model"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "hamp.duckdb",
                                                          "hamp.frames", "model.json"]


def test_hamp_run_creates_no_folder_for_a_bad_config(analysed_set, tmp_path) -> None:
    config = tmp_path / "bad.toml"
    config.write_text("[filter]\norder = 0\n", encoding="utf-8")
    db = tmp_path / "new" / "hamp.duckdb"
    assert main(["run", "--raw", str(analysed_set["raw"]), "--db", str(db), "--model",
                 str(tmp_path / "new" / "model.json"), "--config", str(config),
                 "--no-progress"]) == 2
    assert not (tmp_path / "new").exists()


def test_defaults_are_inside_their_documented_ranges() -> None:
    for (section, key), (lo, hi, lo_open, hi_open, _) in DOCUMENTED.items():
        value = getattr(getattr(Config(), section), key)
        for v in value if isinstance(value, tuple) else (value,):
            assert (lo < v if lo_open else lo <= v) and (v < hi if hi_open else v <= hi), \
                (section, key, v)
    assert dataclasses.asdict(load_config(DEFAULT_TOML)) == dataclasses.asdict(Config())
