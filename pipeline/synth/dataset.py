"""Write a virtual-participant data set: BVH files, ``manifest.csv``, ``ground_truth.json``.

Participants are generated in a process pool (each job seeds its own generator, so the
result does not depend on the pool); every file is written via a temporary file and a
rename (:func:`pipeline.io.files.write_atomic`, mode ``0o666 & ~umask``, not fsynced: a set is
made again from its seed), the manifest and the ground truth last.

Besides the main set, ``HELDOUT_PARTICIPANTS`` held-out participants per task (``P90``–
``P92``, ``D90``–``D92``: same generator, same planted population, 12 trials each; see
:func:`pipeline.synth.presets.heldout_params`) are written into ``DIR/heldout/`` with their
own ``manifest.csv``; ``DIR/manifest.csv`` does not name them, so the analysis never sees
them, and ``ground_truth.json`` lists them under ``heldout``. The main set's files are the
same bytes with or without them (their generators are seeded apart).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.domain.vocabulary import TASKS
from pipeline.io.bvh import format_bvh
from pipeline.io.files import write_atomic
from pipeline.io.manifest import HELDOUT_DIR
from pipeline.synth.generate import (
    TASK_CODES,
    TaskEffects,
    compute_participant,
    participant_id,
)
from pipeline.synth.presets import (
    SynthParams,
    TaskParams,
    heldout_indices,
    heldout_params,
)
from pipeline.synth.truth import (
    format_ground_truth,
    format_manifest,
    ground_truth,
    heldout_truth,
    trial_rows,
)


@dataclass(frozen=True)
class DatasetSummary:
    """What ``generate_dataset`` wrote."""

    out_dir: Path
    n_trials: dict[str, int]
    n_files: int
    bytes_written: int
    duration_s: float
    n_heldout: dict[str, int] = field(default_factory=dict)  # trials in DIR/heldout per task


def trial_path(participant: str, task: str, start_id: int, target_id: int,
               repetition: int) -> str:
    """Path of a trial's BVH relative to the data-set root."""
    return (f"{participant}/{task}/{participant}_{task}_s{start_id:02d}_t{target_id:03d}"
            f"_r{repetition}.bvh")


def heldout_effects(tp: TaskParams, task: str, seed: int, index: int) -> TaskEffects:
    """Participant effects of a held-out participant: one new draw from the population.

    Arrays of length ``index + 1`` (only the last entry is used). Its generator is seeded by
    (seed, task, 0, index + 1), apart from the main set's (seed, task, 0), and its Fitts
    offset is not centred (a new person, not one of a centred group).
    """
    rng = np.random.default_rng([seed, TASK_CODES[task], 0, index + 1])
    values = rng.normal(0.0, [tp.participant_a_sd_s, tp.r_phi_participant_sd,
                              tp.swivel.habit_sd_deg])
    n = index + 1
    return TaskEffects(fitts_a_offset_s=np.full(n, values[0]),
                       r_phi_offset=np.full(n, values[1]),
                       swivel_habit_deg=np.full(n, values[2]))


def _participant_job(params: SynthParams, task: str, index: int, seed: int, out_dir: str,
                     write_files: bool, heldout: bool = False
                     ) -> tuple[str, str, dict[str, Any], list[dict[str, Any]], int]:
    if heldout:  # own design and effects, files under DIR/heldout
        effects = heldout_effects(getattr(params, task), task, seed, index)
        params = heldout_params(params)
        out_dir = str(Path(out_dir) / HELDOUT_DIR)
        data = compute_participant(params, task, index, seed, effects)
    else:
        data = compute_participant(params, task, index, seed)
    tr = data.trials
    paths = [trial_path(data.participant, task, int(s), int(t), int(r))
             for s, t, r in zip(tr["start_id"], tr["target_id"], tr["repetition"], strict=True)]
    written = 0
    if write_files:
        frame_time = 1.0 / params.frame_rate_hz
        for path, motion in zip(paths, data.motions, strict=True):
            text = format_bvh(data.skeleton, frame_time, motion, params.precision)
            write_atomic(Path(out_dir) / path, text, fsync=False)
            written += len(text)
    body = data.body
    info = {
        "task": task,
        "phi_M_rad": round(float(tr["delta_phi_rad"].max()), 9),
        "p_M_m": round(float(tr["delta_p_m"].max()), 9),
        "segment_lengths_m": {"upper_arm": round(data.geometry.upper_arm_m, 9),
                              "forearm": round(data.geometry.forearm_m, 9),
                              "hand": round(data.geometry.hand_m, 9)},
        "stature_m": round(body.stature_m, 9),
        "shoulder_m": [round(float(v), 9) for v in data.geometry.shoulder_m],
        "up_axis": "+y", "forward": [0.0, 0.0, 1.0],
        "skeleton_naming": params.skeleton_naming, "unit": params.unit,
        "n_trials": len(paths),
    }
    return task, data.participant, info, trial_rows(tr, paths), written


def generate_dataset(out_dir: str | Path, params: SynthParams, seed: int, preset_name: str,
                     write_bvh: bool = True, workers: int | None = None,
                     progress: Callable[[int, int], None] | None = None,
                     heldout: bool = True) -> DatasetSummary:
    """Generate every participant and write the data set under ``out_dir``.

    Parameters
    ----------
    out_dir
        Data-set root (created).
    params
        Planted parameters (a preset with overrides).
    seed
        Data-set seed.
    preset_name
        Recorded in the ground truth.
    write_bvh
        False: manifest and ground truth only (the truth is identical).
    workers
        Process-pool size (default: CPUs; 1 = in this process).
    progress
        Called as ``progress(done, total)`` after each participant.
    heldout
        Also write the held-out participants (``DIR/heldout/``, ``ground_truth.heldout``).
    """
    start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(task, i, False) for task in TASKS
            for i in range(getattr(params, task).n_participants)]
    if heldout:
        jobs += [(task, i, True) for task in TASKS
                 for i in heldout_indices(getattr(params, task))]
    workers = min(workers or os.cpu_count() or 1, len(jobs))
    results: dict[tuple[str, int, bool], Any] = {}
    if workers <= 1:
        for n_done, job in enumerate(jobs, start=1):
            results[job] = _participant_job(params, job[0], job[1], seed, str(out), write_bvh,
                                            job[2])
            if progress:
                progress(n_done, len(jobs))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {job: pool.submit(_participant_job, params, job[0], job[1], seed, str(out),
                                        write_bvh, job[2]) for job in jobs}
            for n_done, job in enumerate(jobs, start=1):
                results[job] = futures[job].result()
                if progress:
                    progress(n_done, len(jobs))
    participants: dict[str, dict[str, Any]] = {}
    rows: list[dict[str, Any]] = []
    held_participants: dict[str, dict[str, Any]] = {}
    held_rows: list[dict[str, Any]] = []
    written = 0
    for job in jobs:
        task, pid, info, task_rows, n_bytes = results[job]
        assert pid == participant_id(task, job[1])
        (held_participants if job[2] else participants)[pid] = info
        (held_rows if job[2] else rows).extend(task_rows)
        written += n_bytes
    manifest = format_manifest(rows)
    held: dict[str, Any] | None = None
    if heldout:
        held = heldout_truth(heldout_params(params), held_participants, held_rows)
        held_manifest = format_manifest(held_rows)
        write_atomic(out / HELDOUT_DIR / "manifest.csv", held_manifest, fsync=False)
        written += len(held_manifest)
    truth = format_ground_truth(ground_truth(params, preset_name, seed, participants, rows,
                                             heldout=held))
    write_atomic(out / "manifest.csv", manifest, fsync=False)
    write_atomic(out / "ground_truth.json", truth, fsync=False)
    written += len(manifest) + len(truth.encode("utf-8"))
    counts = {task: sum(1 for r in rows if r["task"] == task) for task in TASKS}
    held_counts = {task: sum(1 for r in held_rows if r["task"] == task) for task in TASKS
                   } if heldout else {}
    n_files = ((len(rows) + len(held_rows) if write_bvh else 0) + 2 + (1 if heldout else 0))
    return DatasetSummary(out_dir=out, n_trials=counts, n_files=n_files, bytes_written=written,
                          duration_s=time.perf_counter() - start, n_heldout=held_counts)
