"""Ingest benchmark: frames/s and MB/s of the whole ingest.

Generates an OptiTrack-style file set (Motive bone names, 21 joints, 120 Hz, metres, Y up,
root 6 channels, ``Zrotation Xrotation Yrotation`` elsewhere), then times, in one process
and on the same files:

1. the whole ingest — parse + FK + Φ + speeds + DuckDB write (``run_ingest``, 1 worker);
2. bvhio's own per-frame hierarchy evaluation (``readAsHierarchy`` + ``loadPose`` +
   ``PositionWorld`` of every joint) and bvhio's parse alone (``readAsBvh``), on one file;
3. bare float tokenising of the MOTION blocks (``numpy.loadtxt`` over the frame lines, the
   reader's call: ``delimiter=" "`` for these single-space lines).

Peak traced memory of a second ingest run is compared with the largest file.

Usage: ``python benchmarks/ingest.py [--files 6] [--frames 6000] [--bvhio-frames 240]``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

# benchmarks/pipeline.py (the pipeline benchmark) would shadow the ``pipeline`` package
# when this script is run as ``python benchmarks/ingest.py``: drop the script folder.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

import bvhio  # noqa: E402
import duckdb  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.config import Config  # noqa: E402
from pipeline.io.bvh import format_bvh, make_skeleton  # noqa: E402
from pipeline.stages.ingest import run_ingest  # noqa: E402

ROT = ("Zrotation", "Xrotation", "Yrotation")
POS = ("Xposition", "Yposition", "Zposition")
# (name, parent, offset m): Motive's 21-segment baseline skeleton, T-pose, Y up, facing +z
MOTIVE_21 = [
    ("Hip", -1, (0.0, 0.95, 0.0)), ("Ab", 0, (0.0, 0.08, 0.0)), ("Chest", 1, (0.0, 0.24, 0.0)),
    ("Neck", 2, (0.0, 0.22, 0.0)), ("Head", 3, (0.0, 0.10, 0.0)),
    ("LShoulder", 2, (0.04, 0.22, 0.0)), ("LUArm", 5, (0.12, 0.0, 0.0)),
    ("LFArm", 6, (0.30, 0.0, 0.0)), ("LHand", 7, (0.22, 0.0, 0.0)),
    ("RShoulder", 2, (-0.04, 0.22, 0.0)), ("RUArm", 9, (-0.12, 0.0, 0.0)),
    ("RFArm", 10, (-0.30, 0.0, 0.0)), ("RHand", 11, (-0.22, 0.0, 0.0)),
    ("LThigh", 0, (0.09, 0.0, 0.0)), ("LShin", 13, (0.0, -0.42, 0.0)),
    ("LFoot", 14, (0.0, -0.40, 0.0)), ("LToe", 15, (0.0, -0.05, 0.14)),
    ("RThigh", 0, (-0.09, 0.0, 0.0)), ("RShin", 17, (0.0, -0.42, 0.0)),
    ("RFoot", 18, (0.0, -0.40, 0.0)), ("RToe", 19, (0.0, -0.05, 0.14)),
]
END_SITES = {4: (0.0, 0.18, 0.0), 8: (0.15, 0.0, 0.0), 12: (-0.15, 0.0, 0.0),
             16: (0.0, 0.0, 0.04), 20: (0.0, 0.0, 0.04)}


def make_file_set(folder: Path, n_files: int, n_frames: int, seed: int = 0) -> list[Path]:
    """Write ``n_files`` BVH files of ``n_frames`` smooth random frames each."""
    rows = [(n, p, o, (POS + ROT) if p < 0 else ROT) for n, p, o in MOTIVE_21]
    skeleton = make_skeleton(rows, END_SITES)
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / 120.0
    paths = []
    for i in range(n_files):
        freq = rng.uniform(0.1, 1.0, size=(1, skeleton.n_channels))
        phase = rng.uniform(0, 2 * np.pi, size=(1, skeleton.n_channels))
        values = 25.0 * np.sin(2 * np.pi * freq * t[:, None] + phase)
        values[:, :3] = [0.0, 0.95, 0.0] + 0.05 * values[:, :3] / 25.0
        values[:, 3 * 11 + 3] += 40.0  # keep the right elbow bent (Φ defined)
        path = folder / f"P{i + 1:02d}_trial.bvh"
        path.write_text(format_bvh(skeleton, 1 / 120, values))
        paths.append(path)
    return paths


def motion_block(text: str) -> str:
    """The frame lines of a BVH text."""
    start = text.index("Frame Time:")
    return text[text.index("\n", start) + 1:]


def best_of(repeats: int, run) -> float:
    """The shortest wall time (s) of ``repeats`` calls (the machine is shared: least noise)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--files", type=int, default=6)
    parser.add_argument("--frames", type=int, default=6000)
    parser.add_argument("--repeats", type=int, default=3, help="runs per method; best is shown")
    parser.add_argument("--bvhio-frames", type=int, default=240,
                        help="frames evaluated by bvhio's per-frame hierarchy")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "raw"
        raw.mkdir()
        paths = make_file_set(raw, args.files, args.frames)
        sizes = [p.stat().st_size for p in paths]
        total_mb = sum(sizes) / 1e6
        n_total = args.files * args.frames
        print(f"file set: {args.files} files x {args.frames} frames (120 Hz, 21 joints, "
              f"66 values/frame), {total_mb:.1f} MB, largest {max(sizes) / 1e6:.1f} MB; "
              f"best of {args.repeats} runs")
        runs = iter(range(10**6))

        def ingest_once() -> None:
            con = duckdb.connect(str(Path(tmp) / f"bench{next(runs)}.duckdb"))
            summary = run_ingest(raw, con, Config(), workers=1, progress=False)
            rows = con.execute("SELECT count(*) FROM arm_frames").fetchone()
            con.close()
            assert summary.n_read == args.files and rows == (n_total,), summary.format()

        def tokenise_once() -> None:
            for p in paths:
                lines = motion_block(p.read_text()).split("\n")
                values = np.loadtxt(lines, comments=None, delimiter=" ")  # as the reader
                assert values.shape == (args.frames, 66)

        ingest_s = best_of(args.repeats, ingest_once)
        tokenise_s = best_of(args.repeats, tokenise_once)
        bvhio_parse_s = best_of(1, lambda: bvhio.readAsBvh(str(paths[0])))
        t0 = time.perf_counter()
        root = bvhio.readAsHierarchy(str(paths[0]))
        build_s = time.perf_counter() - t0
        joints = [j for j, _, _ in root.layout()]
        n_eval = min(args.bvhio_frames, args.frames)
        t0 = time.perf_counter()
        for frame in range(n_eval):
            root.loadPose(frame)
            _ = [j.PositionWorld for j in joints]
        per_frame_s = (time.perf_counter() - t0) / n_eval
        bvhio_eval_s = build_s + per_frame_s * args.frames  # whole file, extrapolated

        peaks = []
        for subset in (paths[:1], paths):
            sub = Path(tmp) / f"subset{len(subset)}"
            sub.mkdir()
            for p in subset:
                (sub / p.name).write_bytes(p.read_bytes())
            tracemalloc.start()
            con = duckdb.connect(str(Path(tmp) / f"mem{len(subset)}.duckdb"))
            run_ingest(sub, con, Config(), workers=1, progress=False)
            con.close()
            peaks.append(tracemalloc.get_traced_memory()[1])
            tracemalloc.stop()

    per_file_mb = total_mb / args.files
    rows = [
        ("whole ingest (parse+FK+phi+speeds+DuckDB), 1 process", n_total / ingest_s,
         total_mb / ingest_s),
        ("bare tokenising (numpy.loadtxt of MOTION)", n_total / tokenise_s,
         total_mb / tokenise_s),
        ("bvhio parse only (readAsBvh, 1 file)", args.frames / bvhio_parse_s,
         per_file_mb / bvhio_parse_s),
        (f"bvhio hierarchy + per-frame loadPose (1 file, {n_eval} fr. timed)",
         args.frames / bvhio_eval_s, per_file_mb / bvhio_eval_s),
    ]
    print(f"{'method':60s} {'frames/s':>10s} {'MB/s':>7s}")
    for name, fps, mbps in rows:
        print(f"{name:60s} {fps:10,.0f} {mbps:7.2f}")
    print(f"peak traced memory: {peaks[0] / 1e6:.1f} MB for 1 file, {peaks[1] / 1e6:.1f} MB for "
          f"{args.files} files (largest file {max(sizes) / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
