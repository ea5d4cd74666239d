"""``hamp synth``: generate a virtual-participant data set with planted truth."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from pipeline.io.manifest import HELDOUT_DIR
from pipeline.synth.dataset import generate_dataset
from pipeline.synth.presets import SynthParams, apply_overrides, preset


def params_from_args(args: argparse.Namespace) -> SynthParams:
    """Preset, then ``--noise-mm``, then every ``--set KEY=VALUE`` (validated)."""
    params = preset(args.preset)
    if args.noise_mm is not None:
        params = dataclasses.replace(params, noise_mm=float(args.noise_mm))
    return apply_overrides(params, list(args.set))


def cli_main(args: argparse.Namespace) -> int:
    """Run ``hamp synth`` (arguments defined in ``pipeline.cli``); returns the exit code."""
    params = params_from_args(args)
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=None, desc="participants", unit="", file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.update(done - bar.n)

    try:
        summary = generate_dataset(args.out, params, args.seed, args.preset,
                                   write_bvh=not args.no_bvh, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    counts = ", ".join(f"{task} {n}" for task, n in summary.n_trials.items())
    held = ", ".join(f"{task} {n}" for task, n in summary.n_heldout.items())
    print(f"hamp synth: {summary.out_dir}: {sum(summary.n_trials.values())} trials ({counts}), "
          f"{summary.n_files} files, {summary.bytes_written / 1e6:.1f} MB in "
          f"{summary.duration_s:.1f} s (preset {args.preset}, seed {args.seed}, "
          f"noise {params.noise_mm} mm)", file=sys.stderr)
    if held:
        print(f"hamp synth: held-out participants (not in manifest.csv): "
              f"{summary.out_dir / HELDOUT_DIR}: {sum(summary.n_heldout.values())} trials "
              f"({held})", file=sys.stderr)
    return 0
