"""Benchmark: time per plan (240 samples, 7 joints) for hmp and mtpe, vs numerical IK.

Run: ``.venv/bin/python benchmarks/plan.py [--repeats N] [--no-ikpy] [--json PATH]``.
The planners are timed end to end (``plan_motion``: postures, HAMP decision, durations,
profiles, analytic arm-angle IK at every sample, speed check) on the paper-number model
(``tests/paper_model.py``), parsed once into a :class:`pipeline.model.types.Model` so that
the times are planning only (a dict would be schema-checked and parsed on every call). For
comparison the same 240 flange poses are solved by numerical IK with the arm angle left
free: pybullet's ``calculateInverseKinematics`` (damped least squares, C++) and ikpy (scipy
optimisation), each warm-started from the previous sample. The planners and pybullet are
timed in turn, round by round, so that a machine shared with other work slows them alike.
The targets are pybullet/HMP >= 50 and pybullet/MTPE >= 25 (timed in the same run: the
ratio, not the absolute time, is the figure); ``--json PATH`` writes the headline figures
as one flat JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

# benchmarks/pipeline.py would shadow the package when this file runs as a script
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]
sys.path.append(str(Path(__file__).resolve().parents[1] / "tests"))  # tests/paper_model.py

import numpy as np  # noqa: E402
from paper_model import paper_model  # noqa: E402

from pipeline.model.types import Model  # noqa: E402
from pipeline.planner import plan_motion  # noqa: E402
from pipeline.planner.kinematics import forward_kinematics  # noqa: E402

START, TARGET = (0.7, 0.0, 0.45), (0.6, 0.35, 0.75, 0.3574, -0.0958, 0.8924, 0.2391)
N_SAMPLES = 240
#: Least pybullet-time / plan-time ratios aimed at, per method.
TARGET_RATIO = {"hmp": 50.0, "mtpe": 25.0}


def timed(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), out


def interleaved(fns, repeats, every):
    """Median and best time (s) and the last result of each function, run in turn.

    ``fns`` maps names to functions; ``every`` maps a name to n when it runs on every n-th
    round only (a slow one); all run ``repeats`` rounds.
    """
    times: dict[str, list[float]] = {name: [] for name in fns}
    out = {}
    for i in range(repeats):
        for name, fn in fns.items():
            if i % every.get(name, 1):
                continue
            t0 = time.perf_counter()
            out[name] = fn()
            times[name].append(time.perf_counter() - t0)
    return {name: (statistics.median(t), min(t), out[name]) for name, t in times.items()}


def pybullet_ik(poses, q0):
    import pybullet
    import pybullet_data

    client = pybullet.connect(pybullet.DIRECT)
    robot = pybullet.loadURDF(f"{pybullet_data.getDataPath()}/kuka_iiwa/model.urdf",
                              useFixedBase=True, physicsClientId=client)

    def solve():
        q = q0.copy()
        out = np.empty((poses.shape[0], 7))
        for i, pose in enumerate(poses):  # one numerical solve per sample
            for j in range(7):
                pybullet.resetJointState(robot, j, float(q[j]), physicsClientId=client)
            link7 = pose[:3, 3] - 0.045 * pose[:3, 2]  # the URDF ends 0.045 m short
            w, x, y, z = _quaternion(pose[:3, :3])
            q = np.array(pybullet.calculateInverseKinematics(
                robot, 6, link7.tolist(), [x, y, z, w], maxNumIterations=100,
                residualThreshold=1e-6, physicsClientId=client))
            out[i] = q
        return out

    return solve, lambda: pybullet.disconnect(client)


def ikpy_ik(poses, q0):
    import ikpy.chain
    import pybullet_data

    chain = ikpy.chain.Chain.from_urdf_file(
        f"{pybullet_data.getDataPath()}/kuka_iiwa/model.urdf",
        base_elements=["lbr_iiwa_link_0"], active_links_mask=[False] + [True] * 7)

    def solve():
        q = np.concatenate([[0.0], q0])
        out = np.empty((poses.shape[0], 7))
        for i, pose in enumerate(poses):
            link7 = pose[:3, 3] - 0.045 * pose[:3, 2]
            q = chain.inverse_kinematics(link7, pose[:3, :3], orientation_mode="all",
                                         initial_position=q)
            out[i] = q[1:]
        return out

    return solve


def _quaternion(rot):
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    return w, x, y, z


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--no-ikpy", action="store_true", help="skip the (slow) ikpy run")
    parser.add_argument("--json", type=Path, help="write the headline figures to this file")
    args = parser.parse_args()
    model = Model.from_json(paper_model(), "paper_model()")
    rate_hz = 120.0
    for _ in range(3):  # the rate that gives N_SAMPLES samples (the stretch depends on it)
        first = plan_motion(model, "delivery", START, TARGET, rate_hz=rate_hz)
        rate_hz *= (N_SAMPLES - 1) / (first.t_s.size - 1)
    first = plan_motion(model, "delivery", START, TARGET, rate_hz=rate_hz)
    load = os.getloadavg()[0]
    print(f"pose pair: {START} -> {TARGET}, rate {rate_hz:.2f} Hz, load average "
          f"{load:.2f} (1 min)")
    figures: dict[str, float | int | str] = {"samples": N_SAMPLES, "load_average": load}
    poses = forward_kinematics(first.q_rad)
    solve, close = pybullet_ik(poses, first.q_rad[0])
    fns = {m: (lambda m=m: plan_motion(model, "delivery", START, TARGET, method=m,
                                       rate_hz=rate_hz)) for m in ("hmp", "mtpe")}
    results = interleaved({**fns, "pybullet": solve}, args.repeats, {"pybullet": 5})
    close()
    for method in ("hmp", "mtpe"):
        med, best, motion = results[method]
        print(f"{method:5s}: {motion.q_rad.shape[0]} samples x {motion.q_rad.shape[1]} joints, "
              f"median {med * 1e3:.2f} ms, best {best * 1e3:.2f} ms per plan "
              f"(stretch {motion.info['stretch_factor']:.3f})")
        figures[f"{method}_median_ms"] = med * 1e3
        figures[f"{method}_best_ms"] = best * 1e3
    med, best, q = results["pybullet"]
    err = np.abs(forward_kinematics(q)[:, :3, 3] - poses[:, :3, 3]).max()
    print(f"pybullet calculateInverseKinematics: median {med * 1e3:.2f} ms per {N_SAMPLES} "
          f"poses of the HMP plan (max position error {err * 1e3:.3f} mm, arm angle free)")
    figures["pybullet_median_ms"] = pybullet_ms = med * 1e3
    if not args.no_ikpy:
        ikpy_s, _, q = timed(ikpy_ik(poses, first.q_rad[0]), 1)
        err = np.abs(forward_kinematics(q)[:, :3, 3] - poses[:, :3, 3]).max()
        print(f"ikpy inverse_kinematics: {ikpy_s * 1e3:.1f} ms per {N_SAMPLES} poses "
              f"(max position error {err * 1e3:.3f} mm, arm angle free)")
        figures["ikpy_ms"] = ikpy_s * 1e3
    all_pass = True
    for method, target in TARGET_RATIO.items():
        ratio = pybullet_ms / (results[method][0] * 1e3)
        verdict = "pass" if ratio >= target else "FAIL"
        all_pass &= ratio >= target
        print(f"pybullet / {method}: {ratio:.1f}x (target >= {target:g}x): {verdict}")
        figures[f"pybullet_over_{method}"] = ratio
        figures[f"pybullet_over_{method}_target"] = target
    figures["verdict"] = "pass" if all_pass else "fail"
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=1) + "\n", encoding="utf-8")
        print(f"figures written to {args.json}")


if __name__ == "__main__":
    main()
