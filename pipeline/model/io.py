"""Read, validate and write the model file (docs/method.md §Model file).

The file is JSON validated against ``schema.json`` (shipped in this package) on write and
on read. ``write_model`` is deterministic: sorted keys, floats rounded to 10 significant
digits, and ``content_sha256`` over everything except ``created``; the same data and
config give the same bytes apart from the ``created`` line (which honours
``SOURCE_DATE_EPOCH`` for fully reproducible builds). Writes are atomic, with the umask's
permissions (:func:`pipeline.io.files.write_atomic`).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import math
import os
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema

from pipeline.errors import ModelError
from pipeline.io.files import write_atomic

SCHEMA_VERSION = "1.0.0"
_FLOAT_DIGITS = 10


def check_schema_version(model: dict[str, Any], where: str = "model") -> None:
    """Refuse a model whose ``schema_version`` major differs from :data:`SCHEMA_VERSION`'s.

    Minor and patch versions only add keys, so any ``1.x.y`` is read; ``0.x`` and ``2.x``
    are refused (majors compared as integers, not strings).
    """
    version = str(model.get("schema_version", ""))
    known = int(SCHEMA_VERSION.split(".")[0])
    head = version.split(".")[0]
    if not head.isdigit() or int(head) != known:
        raise ModelError(f"{where}: schema_version {version!r} has a major version this "
                         f"toolkit does not know (it reads {known}.x)")


@cache
def model_schema() -> dict[str, Any]:
    """The model file's JSON Schema (draft 2020-12)."""
    text = resources.files("pipeline.model").joinpath("schema.json").read_text("utf-8")
    schema: dict[str, Any] = json.loads(text)
    return schema


def _round_floats(value: Any) -> Any:
    """Round floats to a fixed number of significant digits; NaN/inf are refused."""
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ModelError(f"model contains a non-finite number ({value}); use null")
        return float(f"{value:.{_FLOAT_DIGITS}g}")
    if isinstance(value, dict):
        return {str(k): _round_floats(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_round_floats(v) for v in value]
    return value


def canonical_json(model: dict[str, Any]) -> str:
    """Canonical text of a model: sorted keys, 2-space indent, UTF-8 characters kept."""
    return json.dumps(_round_floats(model), sort_keys=True, indent=2, ensure_ascii=False) + "\n"


def _content_hash(model: dict[str, Any]) -> str:
    body = {k: v for k, v in model.items() if k not in ("created", "content_sha256")}
    return hashlib.sha256(canonical_json(body).encode("utf-8")).hexdigest()


def validate_model(model: dict[str, Any], source: str = "<model>") -> None:
    """Validate against the schema; raise :class:`ModelError` listing every problem."""
    validator = jsonschema.Draft202012Validator(model_schema())
    errors = sorted(validator.iter_errors(model), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"{'/'.join(map(str, e.absolute_path)) or '<root>'}: {e.message}"
                 for e in errors[:20]]
        more = f"\n  ... and {len(errors) - 20} more" if len(errors) > 20 else ""
        raise ModelError(f"{source}: invalid model file:\n  " + "\n  ".join(lines) + more)


def _created_now() -> str:
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    when = (dt.datetime.fromtimestamp(int(epoch), tz=dt.UTC) if epoch
            else dt.datetime.now(tz=dt.UTC).replace(microsecond=0))
    return when.isoformat().replace("+00:00", "Z")


def write_model(model: dict[str, Any], path: str | Path) -> dict[str, Any]:
    """Stamp ``schema_version``, ``created`` and ``content_sha256``, validate, write atomically.

    The file is written with :func:`pipeline.io.files.write_atomic` (mode ``0o666 & ~umask``).

    Returns the model as written (floats rounded).
    """
    path = Path(path)
    body = _round_floats({k: v for k, v in model.items()
                          if k not in ("created", "content_sha256")})
    body.setdefault("schema_version", SCHEMA_VERSION)
    out = dict(body, created=_created_now(), content_sha256=_content_hash(body))
    validate_model(out, str(path))
    write_atomic(path, canonical_json(out))
    return out


def load_model(path: str | Path) -> dict[str, Any]:
    """Read and validate a model file; refuse an unknown major ``schema_version``."""
    path = Path(path)
    try:
        model = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ModelError(f"{path}: model file not found") from exc
    except json.JSONDecodeError as exc:
        raise ModelError(f"{path}: not valid JSON: {exc}") from exc
    if not isinstance(model, dict):
        raise ModelError(f"{path}: a model file is a JSON object")
    check_schema_version(model, str(path))
    validate_model(model, str(path))
    return model
