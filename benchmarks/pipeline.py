"""Time `hamp run` per stage on the `paper` preset (8,190 trials) and measure peak memory.

Targets: end to end under 2 minutes on a 2-core machine, peak memory (the
resident set of `hamp run` and its worker processes together) under 2 GB.

    .venv/bin/python benchmarks/pipeline.py [--data DIR] [--preset paper] [--workers N]

The data set is generated with `hamp synth` into DIR when DIR has no manifest.csv (that
generation is timed separately: it is not part of the pipeline). The database and model go
to a fresh temporary folder (or `--out`, after removing its database), so every stage runs.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil

HAMP = [sys.executable, "-m", "pipeline"]
TARGET_S = 120.0
TARGET_BYTES = 2 * 1024**3
STAGE_LINE = re.compile(r"^\s+(\w+)\s+([\d.]+) s\b")


def _tree_rss(proc: psutil.Process) -> int:
    """Resident bytes of a process and all its descendants."""
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:  # exited between listing and reading
            pass
    return total


def run_measured(cmd: list[str]) -> tuple[float, int, str]:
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
    sys.stdout.write(out)
    if child.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed with exit code {child.returncode}")
    return elapsed, peak, out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(Path(tempfile.gettempdir()) / "hamp-bench-paper"),
                        help="dataset root (generated there when it has no manifest.csv)")
    parser.add_argument("--preset", default="paper", choices=("paper", "demo"))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", default=None,
                        help="keep the database and model here (default: a temporary folder)")
    args = parser.parse_args()

    data = Path(args.data)
    if not (data / "manifest.csv").exists():
        print(f"generating the {args.preset} preset into {data} ...")
        gen_s, _, _ = run_measured([*HAMP, "synth", "--out", str(data), "--preset",
                                    args.preset, "--seed", str(args.seed), "--no-progress"])
        print(f"hamp synth: {gen_s:.1f} s (not part of the pipeline timing)")

    with tempfile.TemporaryDirectory(prefix="hamp-bench-") as tmp:
        out_dir = Path(args.out or tmp)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "hamp.duckdb").unlink(missing_ok=True)  # every stage must run
        cmd = [*HAMP, "run", "--raw", str(data), "--db", str(out_dir / "hamp.duckdb"),
               "--model", str(out_dir / "model.json"), "--no-progress"]
        if args.workers is not None:
            cmd += ["--workers", str(args.workers)]
        wall_s, peak_bytes, out = run_measured(cmd)

    stages = [(m.group(1), float(m.group(2))) for line in out.splitlines()
              if (m := STAGE_LINE.match(line))]
    n_trials = sum(1 for _ in open(data / "manifest.csv", encoding="utf-8")) - 1
    print(f"\nhamp run on {n_trials:,} trials ({data})")
    for name, seconds in stages:
        print(f"  {name:<11} {seconds:8.2f} s  {1000 * seconds / max(n_trials, 1):7.2f} ms/trial")
    other = wall_s - sum(s for _, s in stages)
    print(f"  {'other':<11} {other:8.2f} s  (start-up, export)")
    print(f"  {'total':<11} {wall_s:8.2f} s  target < {TARGET_S:.0f} s: "
          f"{'met' if wall_s < TARGET_S else 'MISSED'}")
    print(f"  peak memory {peak_bytes / 1024**3:6.2f} GB  target < 2 GB: "
          f"{'met' if peak_bytes < TARGET_BYTES else 'MISSED'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
