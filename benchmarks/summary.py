"""One-page summary of the benchmark JSON files (`make bench`).

Each benchmark script writes its headline figures with ``--json PATH`` as one flat JSON
object of numbers and short strings. This prints, per file: its goals (keys named
``goal*`` or ``*_goal``, "met" / "MISSED") first; then the figures it recognises as a table
— variants ``X_s`` / ``X_fps`` / ``X_ratio`` (benchmarks/ingest.py), or parts ``<metric>_<part>``
of a scale curve (benchmarks/pipeline.py) — and every other key as ``key = value``. A file
it cannot read is named with the reason, and the others are still printed.

    .venv/bin/python benchmarks/summary.py build/bench/*.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

#: the metrics of a scale curve, ``<metric>_<part>`` (benchmarks/pipeline.py)
PART_METRICS = ("trials", "frames", "run_s", "ms_per_trial", "ingest_ms_per_trial",
                "tokenise_s", "run_over_numpy", "ratio", "peak_gb")
PART_LABELS = {"run_s": "run s", "ms_per_trial": "ms/trial", "ingest_ms_per_trial": "ingest ms/t",
               "tokenise_s": "numpy s", "run_over_numpy": "run/numpy", "peak_gb": "peak GB"}
WIDTH = 100


def fmt(value: Any) -> str:
    """A number with a few significant digits and thousands separators; text as it is."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, int) or (float(value).is_integer() and abs(value) >= 1000):
        return f"{int(value):,}"
    if abs(value) >= 100:
        return f"{value:,.0f}"
    if abs(value) >= 1:
        return f"{value:.2f}"
    return f"{value:.3g}"


def variant_rows(data: dict[str, Any]) -> list[str]:
    """``X_s``, ``X_fps``, ``X_ratio`` families: one row per X."""
    return [k[:-4] for k in data if k.endswith("_fps")]


def part_names(data: dict[str, Any]) -> list[str]:
    """The parts of a scale curve: tails ``p`` with ``run_s_p`` (or ``ms_per_trial_p``)."""
    parts: list[str] = []
    for key in data:
        for metric in ("run_s", "ms_per_trial"):
            if key.startswith(metric + "_"):
                tail = key[len(metric) + 1:]
                if tail and tail not in parts:
                    parts.append(tail)
    return parts


def summarise(name: str, data: dict[str, Any]) -> list[str]:
    """The lines of one benchmark file."""
    lines = [f"== {name} " + "=" * max(0, WIDTH - len(name) - 4)]
    used: set[str] = set()
    goals = [(k, v) for k, v in data.items() if k.startswith("goal") or k.endswith("_goal")]
    if goals:
        lines.append("goals: " + ", ".join(f"{k} {v}" for k, v in goals))
        used |= {k for k, _ in goals}
    rows = variant_rows(data)
    if rows:
        lines.append(f"  {'variant':40s} {'seconds':>9s} {'frames/s':>12s} {'ratio':>7s}")
        for row in rows:
            cells = [data.get(f"{row}{suffix}", "") for suffix in ("_s", "_fps", "_ratio")]
            lines.append(f"  {row:40s} {fmt(cells[0]):>9s} {fmt(cells[1]):>12s} "
                         f"{fmt(cells[2]):>7s}")
            used |= {f"{row}{suffix}" for suffix in ("_s", "_fps", "_ratio")}
    parts = part_names(data)
    if parts:
        metrics = [m for m in PART_METRICS if any(f"{m}_{p}" in data for p in parts)]
        labels = [PART_LABELS.get(m, m) for m in metrics]
        widths = [max(len(label), 9) + 1 for label in labels]
        lines.append("  " + f"{'part':8s}" + "".join(
            f"{label:>{w}s}" for label, w in zip(labels, widths, strict=True)))
        for part in parts:
            lines.append("  " + f"{part:8s}" + "".join(
                f"{fmt(data.get(f'{m}_{part}', '')):>{w}s}"
                for m, w in zip(metrics, widths, strict=True)))
            used |= {f"{m}_{part}" for m in metrics}
    rest = [f"{k} = {fmt(v)}" for k, v in data.items() if k not in used]
    line = " "
    for item in rest:
        if len(line) + len(item) + 3 > WIDTH:
            lines.append(line)
            line = " "
        line += f" {item};"
    if line.strip():
        lines.append(line)
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", type=Path, help="benchmark JSON files")
    args = parser.parse_args(argv)
    failed = 0
    for path in args.files:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
        except (OSError, ValueError) as exc:
            print(f"== {path.name}: cannot read ({exc})")
            failed += 1
            continue
        print("\n".join(summarise(path.stem, data)))
    return 1 if failed == len(args.files) else 0


if __name__ == "__main__":
    raise SystemExit(main())
