"""Identity check for planner changes: a fixed set of plans, before against after.

    .venv/bin/python benchmarks/plan_identity.py snapshot OUT.json
    .venv/bin/python benchmarks/plan_identity.py compare BEFORE.json AFTER.json [--q-atol RAD]

``snapshot`` plans a fixed, seeded set of requests (:func:`requests`: both tasks of the
paper-number model ``tests/paper_model.py``, both methods, 100 / 120 / 250 Hz, flange-pose
and joint-space starts, and requests the planner refuses) and writes per request the
SHA-256 of the bytes of ``q_rad``, ``t_s``, ``phi_rad`` and the primitive labels, the HAMP
strings and decision (``info``'s strings, GC and rank), the rest of ``info``, or the
refusal's exception type and message; the raw ``q_rad`` and ``t_s`` go into
``OUT.npz`` beside it. ``compare`` prints each request that differs (what differs, and the
largest |Δq| in rad where the shapes agree) and exits 1 if any does; with ``--q-atol`` a
request whose only difference is |Δq| ≤ that bound (times, strings, decision and refusal
identical) is counted apart as a rounding difference and does not fail the comparison.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path
from typing import Any

# benchmarks/pipeline.py would shadow the package when this file runs as a script
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]
sys.path.append(str(Path(__file__).resolve().parents[1] / "tests"))  # tests/paper_model.py

import numpy as np  # noqa: E402
from paper_model import paper_model  # noqa: E402

from pipeline.model.types import Model  # noqa: E402
from pipeline.planner import plan_motion  # noqa: E402
from pipeline.planner.kinematics import Q_LIMIT_RAD, forward_kinematics  # noqa: E402

TASKS = ("pickup", "delivery")
METHODS = ("hmp", "mtpe")
RATES_HZ = (100.0, 120.0, 250.0)
#: Random scenarios; each is planned for every task, method and rate (12 requests).
N_SCENARIOS = 60
SEED = 20261217
#: ``info`` keys compared exactly as the plan's decision (strings, GC, flags, rank).
DECISION_KEYS = ("method", "task", "hamp_whole", "hamp_1", "hamp_2", "decided_hamp_whole",
                 "decided_hamp_1", "decided_hamp_2", "global_configuration",
                 "global_configurations_rejected", "phi_limited_by",
                 "phi_human_like_feasible", "global_configuration_rank")
#: The benchmark's pose pair (benchmarks/plan.py).
BENCH_START, BENCH_TARGET = (0.7, 0.0, 0.45), (0.6, 0.35, 0.75, 0.3574, -0.0958, 0.8924,
                                              0.2391)


def _within_reach(p: np.ndarray) -> bool:
    """Flange 0.3–0.8 m from the shoulder and above the base (most such poses reachable)."""
    return bool(0.3 <= np.linalg.norm(p - [0.0, 0.0, 0.36]) <= 0.8 and p[2] > 0.1)


def _position(rng: np.random.Generator) -> list[float]:
    """A flange position (m) in front of the robot, around the benchmark's pair."""
    while True:
        p = rng.uniform([0.35, -0.4, 0.3], [0.7, 0.4, 0.8])
        if _within_reach(p):
            return [float(x) for x in p]


def _near(rng: np.random.Generator, p: list[float]) -> list[float]:
    """A position 0.1–0.35 m from ``p`` in a random direction (one in 12 not checked)."""
    while True:
        d = rng.normal(size=3)
        q = np.asarray(p) + rng.uniform(0.1, 0.35) * d / np.linalg.norm(d)
        if _within_reach(q) or rng.uniform() < 1 / 12:
            return [float(x) for x in q]


def _orientation(rng: np.random.Generator, kind: int) -> list[float]:
    """No quaternion (the default), a random one, or the default turned a little."""
    if kind == 0:
        return []
    if kind == 1:
        q = rng.normal(size=4)
    else:
        half = np.deg2rad(rng.uniform(-30.0, 30.0)) / 2.0
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        turn = np.array([np.cos(half), *(np.sin(half) * axis)])
        w0, x0, y0, z0 = np.cos(3 * np.pi / 8), 0.0, np.sin(3 * np.pi / 8), 0.0
        w1, x1, y1, z1 = turn
        q = np.array([w1 * w0 - x1 * x0 - y1 * y0 - z1 * z0,
                      w1 * x0 + x1 * w0 + y1 * z0 - z1 * y0,
                      w1 * y0 - x1 * z0 + y1 * w0 + z1 * x0,
                      w1 * z0 + x1 * y0 - y1 * x0 + z1 * w0])
    return [float(x) for x in q / np.linalg.norm(q)]


def _scenarios() -> list[dict[str, Any]]:
    """The fixed scenarios: start (pose or joints), target, R_Φ seed."""
    rng = np.random.default_rng(SEED)
    out: list[dict[str, Any]] = [
        {"name": "benchmark pair", "start": list(BENCH_START), "target": list(BENCH_TARGET),
         "seed": 0},
        {"name": "coincident positions", "start": [0.6, 0.1, 0.5], "target": [0.6, 0.1, 0.5],
         "seed": 0},
        {"name": "target out of reach", "start": [0.6, 0.0, 0.5], "target": [1.4, 0.0, 0.5],
         "seed": 0},
        {"name": "start joints beyond a limit", "start_joints": [0.0, 2.2, 0, 1.0, 0, 1.0, 0],
         "target": [0.6, 0.2, 0.5], "seed": 0},
    ]
    for k in range(N_SCENARIOS):
        seed = int(rng.integers(0, 2**32))
        start_p = _position(rng)
        if k % 3 == 2:  # a joint-space start inside the limits, its flange above the base
            q = rng.uniform(-0.85, 0.85, 7) * Q_LIMIT_RAD
            while forward_kinematics(q)[2, 3] < 0.2:
                q = rng.uniform(-0.85, 0.85, 7) * Q_LIMIT_RAD
            start_p = forward_kinematics(q)[:3, 3].tolist()
        target = _near(rng, start_p) + _orientation(rng, int(rng.choice(3, p=[0.4, 0.2, 0.4])))
        if k % 3 == 2:
            out.append({"name": f"scenario {k} (joints)", "start_joints": q.tolist(),
                        "target": target, "seed": seed})
        else:
            start = start_p + _orientation(rng, int(rng.choice(3, p=[0.4, 0.2, 0.4])))
            out.append({"name": f"scenario {k}", "start": start, "target": target,
                        "seed": seed})
    return out


def requests() -> list[dict[str, Any]]:
    """Every request: each scenario for each task, method and rate."""
    return [{**sc, "id": f"{sc['name']} | {task} | {method} | {rate:g} Hz", "task": task,
             "method": method, "rate_hz": rate}
            for sc in _scenarios() for task in TASKS for method in METHODS for rate in RATES_HZ]


def _sha(array: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


def plan_one(model: Model, req: dict[str, Any]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The record of one request and its raw arrays."""
    joints = req.get("start_joints")
    try:
        motion = plan_motion(model, req["task"], req.get("start"), req["target"],
                             method=req["method"], rate_hz=req["rate_hz"], seed=req["seed"],
                             start_joints_rad=None if joints is None else np.asarray(joints))
    except Exception as exc:  # a refusal is a result to record
        return {"refused": {"type": type(exc).__name__, "message": str(exc)}}, {}
    info = motion.info
    labels = np.asarray(motion.primitive).astype("U")
    record = {"q_sha256": _sha(motion.q_rad), "t_sha256": _sha(motion.t_s),
              "phi_sha256": _sha(motion.phi_rad), "labels_sha256": _sha(labels),
              "phase_sha256": _sha(motion.phase), "shape": list(motion.q_rad.shape),
              "decision": {k: info.get(k) for k in DECISION_KEYS},
              "info": {k: v for k, v in info.items() if k not in DECISION_KEYS}}
    return record, {"q": motion.q_rad, "t": motion.t_s}


def snapshot(out: Path) -> None:
    """Plan every request and write the records (``out``) and arrays (``out`` .npz)."""
    model = Model.from_json(paper_model(), "paper_model()")
    records: dict[str, Any] = {}
    arrays: dict[str, np.ndarray] = {}
    t0 = time.perf_counter()
    for i, req in enumerate(requests()):
        record, raw = plan_one(model, req)
        records[req["id"]] = {"index": i, **record}
        for key, value in raw.items():
            arrays[f"{key}_{i}"] = value
    refused = sum("refused" in r for r in records.values())
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(records, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    np.savez_compressed(out.with_suffix(".npz"), **arrays)  # type: ignore[arg-type]
    print(f"{len(records)} requests ({refused} refused) in {time.perf_counter() - t0:.1f} s "
          f"-> {out}, {out.with_suffix('.npz')}")


def _info_diff(a: dict[str, Any], b: dict[str, Any]) -> str:
    """The ``info`` keys that differ, with the largest relative difference of numbers."""
    keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    parts = []
    for k in keys:
        va, vb = np.asarray(a.get(k), dtype=object), np.asarray(b.get(k), dtype=object)
        try:
            x, y = va.astype(float), vb.astype(float)
            rel = float(np.nanmax(np.abs(x - y) / np.maximum(np.abs(x), 1e-300)))
            parts.append(f"{k} (rel {rel:.1e})")
        except (TypeError, ValueError):
            parts.append(k)
    return ", ".join(parts)


def compare(before: Path, after: Path, q_atol: float | None) -> int:
    """Print every request that differs; 1 if any does (beyond ``q_atol`` on q only)."""
    a = json.loads(before.read_text(encoding="utf-8"))
    b = json.loads(after.read_text(encoding="utf-8"))
    npz_a, npz_b = np.load(before.with_suffix(".npz")), np.load(after.with_suffix(".npz"))
    failed = rounding = 0
    worst = 0.0
    for rid in sorted(set(a) | set(b), key=lambda r: a.get(r, b.get(r))["index"]):
        ra, rb = a.get(rid), b.get(rid)
        if ra is None or rb is None:
            print(f"{rid}: only in {'after' if ra is None else 'before'}")
            failed += 1
            continue
        if "refused" in ra or "refused" in rb:
            if ra.get("refused") != rb.get("refused"):
                print(f"{rid}: refusal {ra.get('refused')} -> {rb.get('refused')}")
                failed += 1
            continue
        what = [name for name in ("q", "t", "phi", "labels", "phase")
                if ra[f"{name}_sha256"] != rb[f"{name}_sha256"]]
        if ra["decision"] != rb["decision"]:
            what.append("decision " + ", ".join(
                k for k in DECISION_KEYS if ra["decision"][k] != rb["decision"][k]))
        info = _info_diff(ra["info"], rb["info"])
        if info:
            what.append(f"info: {info}")
        if not what:
            continue
        dq = np.nan
        qa, qb = npz_a[f"q_{ra['index']}"], npz_b[f"q_{rb['index']}"]
        if qa.shape == qb.shape:
            dq = float(np.max(np.abs(qa - qb)))
            worst = max(worst, dq)
        only_q = all(w == "q" or w == "phi" or w.startswith("info:") for w in what)
        if q_atol is not None and only_q and dq <= q_atol:
            rounding += 1
            print(f"{rid}: rounding only, max |dq| = {dq:.3e} rad ({'; '.join(what)})")
            continue
        failed += 1
        print(f"{rid}: {'; '.join(what)}; max |dq| = {dq:.3e} rad")
    print(f"{len(a)} requests before, {len(b)} after: {failed} differ"
          + (f", {rounding} by rounding only (|dq| <= {q_atol:g} rad)" if q_atol is not None
             else "") + f"; largest |dq| {worst:.3e} rad")
    return 1 if failed else 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    snap = sub.add_parser("snapshot", help="plan every request and write OUT.json + OUT.npz")
    snap.add_argument("out", type=Path)
    comp = sub.add_parser("compare", help="compare two snapshots")
    comp.add_argument("before", type=Path)
    comp.add_argument("after", type=Path)
    comp.add_argument("--q-atol", type=float, help="accept |dq| up to this (rad) on q alone")
    args = parser.parse_args()
    if args.command == "snapshot":
        snapshot(args.out)
    else:
        sys.exit(compare(args.before, args.after, args.q_atol))


if __name__ == "__main__":
    main()
