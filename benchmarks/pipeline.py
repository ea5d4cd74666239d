"""Time `hamp run` per stage on the `paper` preset (8,190 trials), its scale curve, peak memory.

Targets (2-core machine): `hamp run` on the whole preset within 1.5x of numpy.loadtxt
tokenising alone of its BVH files, peak memory (the resident set of `hamp run` and its
worker processes together) under 1.5 GB, and a flat per-trial cost from a quarter of the
preset to all of it (`--scale`: the run on every 4th, every 2nd and every trial of the
manifest, each a fresh database).

    .venv/bin/python benchmarks/pipeline.py [--data DIR] [--preset paper] [--workers N]
        [--scale] [--json build/bench/pipeline.json]

The data set is generated with `hamp synth` into DIR when DIR has no manifest.csv (that
generation is timed separately: it is not part of the pipeline). A quarter or half is a
folder of hard links (copies where links fail) to the manifest's files, its other files and
`heldout/`, with every 4th / 2nd manifest row. The database and model go to a fresh
temporary folder (or `--out`, after removing its database), so every stage runs. The
tokenising reference reads each file's MOTION block with one ``numpy.loadtxt`` call (the
lines split beforehand); ratio = tokenising seconds / run seconds (>= 1: faster than it).
`--json PATH` writes the headline figures as one flat JSON object (benchmarks/summary.py).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import psutil

HAMP = [sys.executable, "-m", "pipeline"]
TARGET_S = 120.0
TARGET_BYTES = 1.5 * 1024**3
#: `hamp run` at most this many times numpy.loadtxt tokenising of the same files
TARGET_TIMES_TOKENISING = 1.5
#: per-trial cost of the whole preset at most this many times that of a quarter
TARGET_FLAT = 1.2
STAGE_LINE = re.compile(r"^\s+(\w+)\s+([\d.]+) s\b")
FRACTIONS = {"quarter": 4, "half": 2, "all": 1}  # name: every n-th manifest row


def _tree_rss(proc: psutil.Process) -> int:
    """Resident bytes of a process and all its descendants."""
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:  # exited between listing and reading
            pass
    return total


def run_measured(cmd: list[str], echo: bool = True) -> tuple[float, int, str]:
    """Run a command; return wall time, peak tree RSS (sampled every 50 ms) and stdout."""
    start = time.perf_counter()
    child = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    proc = psutil.Process(child.pid)
    peak = 0
    done = threading.Event()

    def sample() -> None:
        nonlocal peak
        while not done.is_set():
            try:
                peak = max(peak, _tree_rss(proc))
            except psutil.Error:
                return
            time.sleep(0.05)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    out, _ = child.communicate()
    done.set()
    sampler.join()
    elapsed = time.perf_counter() - start
    if echo:
        sys.stdout.write(out)
    if child.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed with exit code {child.returncode}")
    return elapsed, peak, out


def manifest_rows(root: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(root / "manifest.csv", newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def _link(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def make_subset(data: Path, every: int, folder: Path) -> Path:
    """A dataset root with every ``every``-th manifest row of ``data`` (hard links)."""
    fields, rows = manifest_rows(data)
    picked = rows[::every]
    for row in picked:
        _link(data / row["path"], folder / row["path"])
    data_dirs = {r["path"].split("/")[0] for r in rows}
    for item in data.iterdir():  # ground truth, held-out recordings: as they are
        if item.name == "manifest.csv" or item.name in data_dirs:
            continue
        if item.is_file():
            _link(item, folder / item.name)
        elif item.is_dir():
            for member in item.rglob("*"):
                if member.is_file():
                    _link(member, folder / member.relative_to(data))
    with open(folder / "manifest.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(picked)
    return folder


def tokenise_s(root: Path) -> tuple[float, int]:
    """Seconds of numpy.loadtxt over the MOTION blocks of the manifest's BVH files, frames."""
    _, rows = manifest_rows(root)
    total, frames = 0.0, 0
    for row in rows:
        if not row["path"].endswith(".bvh"):
            continue
        text = (root / row["path"]).read_text()
        start = text.index("\n", text.index("Frame Time:")) + 1
        lines = text[start:].split("\n")
        t0 = time.perf_counter()
        values = np.loadtxt(lines, comments=None, delimiter=" ", ndmin=2)
        total += time.perf_counter() - t0
        frames += values.shape[0]
    return total, frames


def run_pipeline(root: Path, out_dir: Path, workers: int | None, echo: bool
                 ) -> tuple[float, int, list[tuple[str, float]]]:
    """`hamp run` on a fresh database: wall seconds, peak tree RSS bytes, stage seconds."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "hamp.duckdb").unlink(missing_ok=True)  # every stage must run
    shutil.rmtree(out_dir / "hamp.frames", ignore_errors=True)
    cmd = [*HAMP, "run", "--raw", str(root), "--db", str(out_dir / "hamp.duckdb"),
           "--model", str(out_dir / "model.json"), "--no-progress"]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    wall_s, peak_bytes, out = run_measured(cmd, echo=echo)
    stages = [(m.group(1), float(m.group(2))) for line in out.splitlines()
              if (m := STAGE_LINE.match(line))]
    return wall_s, peak_bytes, stages


CODE_HASH = """
import time
from pipeline.runner import ImportGraph, stage_code_sha256
from pipeline.stages import REGISTRY
start = time.perf_counter()
graph = ImportGraph()
for stage in REGISTRY:
    stage_code_sha256(stage, graph)
print((time.perf_counter() - start) * 1e3)
"""


def code_hash_ms() -> float:
    """Milliseconds to hash the code of every stage once (imports excluded), in a fresh process."""
    out = subprocess.run([sys.executable, "-c", CODE_HASH], check=True, capture_output=True,
                         text=True, cwd=Path(__file__).resolve().parents[1])
    return round(float(out.stdout.strip().splitlines()[-1]), 1)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(Path(tempfile.gettempdir()) / "hamp-bench-paper"),
                        help="dataset root (generated there when it has no manifest.csv)")
    parser.add_argument("--preset", default="paper", choices=("paper", "demo"))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", default=None,
                        help="keep the database and model here (default: a temporary folder)")
    parser.add_argument("--scale", action="store_true",
                        help="also run a quarter and a half of the manifest (per-trial cost)")
    parser.add_argument("--json", type=Path, default=None, help="write the headline figures")
    args = parser.parse_args()

    data = Path(args.data)
    figures: dict[str, Any] = {"preset": args.preset, "data": str(data)}
    if not (data / "manifest.csv").exists():
        print(f"generating the {args.preset} preset into {data} ...")
        gen_s, _, _ = run_measured([*HAMP, "synth", "--out", str(data), "--preset",
                                    args.preset, "--seed", str(args.seed), "--no-progress"])
        print(f"hamp synth: {gen_s:.1f} s (not part of the pipeline timing)")
        figures["synth_s"] = round(gen_s, 2)

    figures["stage_code_hash_ms"] = code_hash_ms()
    print(f"code hash of every stage (the cache key's code part): "
          f"{figures['stage_code_hash_ms']:.1f} ms")
    names = list(FRACTIONS) if args.scale else ["all"]
    results: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="hamp-bench-") as tmp:
        for name in names:
            every = FRACTIONS[name]
            root = data if every == 1 else make_subset(data, every, Path(tmp) / f"raw-{name}")
            n_trials = len(manifest_rows(root)[1])
            token_s, n_frames = tokenise_s(root)
            out_dir = Path(args.out or tmp) / (f"out-{name}" if args.out is None else "")
            print(f"\n== hamp run on {name} of the manifest: {n_trials:,} trials, "
                  f"{n_frames:,} frames")
            wall_s, peak, stages = run_pipeline(root, out_dir, args.workers, echo=every == 1)
            results[name] = {"trials": n_trials, "frames": n_frames, "run_s": wall_s,
                             "peak": peak, "stages": stages, "tokenise_s": token_s}

    full = results["all"]
    n_trials = full["trials"]
    print(f"\nhamp run on {n_trials:,} trials ({data})")
    for stage, seconds in full["stages"]:
        print(f"  {stage:<11} {seconds:8.2f} s  {1000 * seconds / max(n_trials, 1):7.2f} ms/trial")
        figures[f"stage_{stage}_s"] = round(seconds, 3)
    other = full["run_s"] - sum(s for _, s in full["stages"])
    print(f"  {'other':<11} {other:8.2f} s  (start-up, export)")
    print(f"  {'total':<11} {full['run_s']:8.2f} s  target < {TARGET_S:.0f} s: "
          f"{'met' if full['run_s'] < TARGET_S else 'MISSED'}")
    print(f"\n{'part':<8} {'trials':>7} {'frames':>10} {'run s':>8} {'ms/trial':>9} "
          f"{'ingest ms/trial':>15} {'numpy s':>8} {'run/numpy':>9} {'ratio':>6} "
          f"{'peak GB':>8}")
    for name, r in results.items():
        ms = 1000 * r["run_s"] / max(r["trials"], 1)
        ingest_ms = 1000 * dict(r["stages"]).get("ingest", float("nan")) / max(r["trials"], 1)
        times = r["run_s"] / max(r["tokenise_s"], 1e-9)
        print(f"{name:<8} {r['trials']:7,} {r['frames']:10,} {r['run_s']:8.2f} {ms:9.2f} "
              f"{ingest_ms:15.2f} {r['tokenise_s']:8.2f} {times:9.2f} {1 / times:6.2f} "
              f"{r['peak'] / 1024**3:8.2f}")
        figures[f"ingest_ms_per_trial_{name}"] = round(ingest_ms, 3)
        figures[f"trials_{name}"] = r["trials"]
        figures[f"frames_{name}"] = r["frames"]
        figures[f"run_s_{name}"] = round(r["run_s"], 2)
        figures[f"ms_per_trial_{name}"] = round(ms, 3)
        figures[f"tokenise_s_{name}"] = round(r["tokenise_s"], 2)
        figures[f"run_over_numpy_{name}"] = round(times, 3)
        figures[f"ratio_{name}"] = round(1 / times, 3)
        figures[f"peak_gb_{name}"] = round(r["peak"] / 1024**3, 3)
    times = full["run_s"] / max(full["tokenise_s"], 1e-9)
    figures["goal_times_numpy"] = ("met" if times <= TARGET_TIMES_TOKENISING else "MISSED")
    figures["goal_peak"] = "met" if full["peak"] < TARGET_BYTES else "MISSED"
    print(f"  hamp run = {times:.2f} x numpy tokenising, target <= {TARGET_TIMES_TOKENISING}: "
          f"{figures['goal_times_numpy']}")
    print(f"  peak memory {full['peak'] / 1024**3:.2f} GB, target < "
          f"{TARGET_BYTES / 1024**3:.1f} GB: {figures['goal_peak']}")
    if "quarter" in results:
        q = results["quarter"]
        flat = (full["run_s"] / full["trials"]) / (q["run_s"] / q["trials"])
        figures["per_trial_all_over_quarter"] = round(flat, 3)
        figures["goal_flat"] = "met" if flat <= TARGET_FLAT else "MISSED"
        print(f"  per-trial cost, all / quarter = {flat:.2f}, target <= {TARGET_FLAT}: "
              f"{figures['goal_flat']}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
