"""Config: the shipped TOML lists every setting with its default; bad files list problems."""

from pathlib import Path

import pytest

import pipeline
from pipeline.config import (
    Config,
    IngestConfig,
    config_from_dict,
    config_json,
    config_to_dict,
    load_config,
)
from pipeline.errors import ConfigError

DEFAULT_TOML = Path(pipeline.__file__).parent / "default_config.toml"


def test_default_toml_equals_code_defaults() -> None:
    assert load_config(DEFAULT_TOML) == Config()


def test_default_toml_lists_every_setting() -> None:
    import tomllib
    data = tomllib.loads(DEFAULT_TOML.read_text())
    assert {s: set(v) for s, v in data.items()} == \
        {s: set(v) for s, v in config_to_dict(Config()).items()}


def test_no_file_gives_defaults_and_round_trips() -> None:
    config = load_config(None)
    assert config == Config()
    assert config_from_dict(config_to_dict(config)) == config
    assert config_json(config, "ingest") == config_json(Config(), "ingest")


def test_every_problem_is_listed_at_once(tmp_path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text('[ingest]\nworkers = "four"\ncolour = 1\n[filtre]\norder = 2\n'
                    '[filter]\ncutoff_hz = 6\n')
    with pytest.raises(ConfigError) as info:
        load_config(path)
    text = str(info.value)
    assert str(path) in text
    assert "[ingest] workers: expected int, got str" in text
    assert "[ingest] unknown key 'colour'" in text
    assert "unknown section [filtre]" in text


@pytest.mark.parametrize(("ingest", "message"), [
    ({"unit": "furlong"}, "[ingest] unit must be"),
    ({"up_axis": "up"}, "[ingest] up_axis must be"),
    ({"workers": -1}, "[ingest] workers must be >= 0"),
    ({"motive_hand_length_m": -0.1}, "motive_hand_length_m must be >= 0"),
    ({"motive_frame_time_s": 0.0}, "motive_frame_time_s must be > 0"),
])
def test_ingest_values_are_validated(ingest, message) -> None:
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        config_from_dict({"ingest": ingest})


@pytest.mark.parametrize(("section", "message"), [
    ({"kind": "bessel"}, "kind must be 'butterworth' or 'none'"),
    ({"order": 0}, "order must be >= 1"),
    ({"cutoff_hz": -1.0}, "cutoff_hz must be > 0"),
])
def test_filter_values_are_validated(section, message) -> None:
    with pytest.raises(ConfigError, match=message):
        config_from_dict({"filter": section})


def test_ints_are_accepted_as_floats_and_config_is_frozen() -> None:
    config = config_from_dict({"filter": {"cutoff_hz": 8}})
    assert config.filter.cutoff_hz == 8.0 and isinstance(config.filter.cutoff_hz, float)
    with pytest.raises(AttributeError):
        config.ingest.workers = 3  # type: ignore[misc]
    assert IngestConfig().motive_frame_time_s == pytest.approx(1 / 120)


def test_missing_and_invalid_files(tmp_path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")
    (tmp_path / "x.toml").write_text("[ingest\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(tmp_path / "x.toml")
