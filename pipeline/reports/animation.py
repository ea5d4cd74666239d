"""GIF of a human reach and the same task planned for the robot: arm stick figures side by side.

The human arm is drawn in its body frame (forward, left, up) relative to its shoulder at the
first frame; the robot in its base frame (x forward, y left, z up) with the base–shoulder
link. Both run on a common normalised time, so the two panels start and end together.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from pipeline.kinematics.arm_motion import ArmMotion

FloatArray = NDArray[np.float64]


def body_frame_points(motion: ArmMotion) -> dict[str, FloatArray]:
    """S, E, W, F (N, 3) of a motion in its trunk frame (forward, left, up), origin S(0)."""
    up, fwd, left = motion.trunk.axes()
    body = np.stack([fwd, left, up])
    origin = motion.s[0]
    return {k: (v - origin) @ body.T for k, v in
            (("S", motion.s), ("E", motion.e), ("W", motion.w), ("F", motion.f))}


def _chain(points: dict[str, FloatArray], index: FloatArray, base: bool) -> FloatArray:
    names = ["S", "E", "W", "F"]
    chain = np.stack([points[n][index] for n in names], axis=1)  # (M, 4, 3)
    if base:
        foot = chain[:, :1].copy()
        foot[..., 2] = 0.0
        chain = np.concatenate([foot, chain], axis=1)
    return chain


def animate_arms(human: ArmMotion, robot: ArmMotion, path: str | Path, fps: int = 12,
                 n_frames: int = 30, title: str = "") -> Path:
    """Write a GIF (PillowWriter) of the human arm and the robot arm side by side.

    Parameters
    ----------
    human, robot
        The human movement (its window) and the planned robot motion.
    path
        The ``.gif`` to write.
    fps, n_frames
        Playback rate and number of frames (both motions resampled to it).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    grid = np.linspace(0.0, 1.0, n_frames)

    def frames_of(motion: ArmMotion) -> FloatArray:
        tau = (motion.t_s - motion.t_s[0]) / max(float(motion.t_s[-1] - motion.t_s[0]), 1e-9)
        return np.clip(np.searchsorted(tau, grid), 0, len(tau) - 1)

    human_chain = _chain(body_frame_points(human), frames_of(human), base=False)
    robot_points = {"S": robot.s, "E": robot.e, "W": robot.w, "F": robot.f}
    robot_chain = _chain(robot_points, frames_of(robot), base=True)

    fig = Figure(figsize=(10, 5.2))
    FigureCanvasAgg(fig)
    panels = []
    for k, (chain, label, colour) in enumerate(
            ((human_chain, "human arm (body frame)", "tab:red"),
             (robot_chain, "robot, HMP plan (base frame)", "tab:blue"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        lo, hi = chain.reshape(-1, 3).min(axis=0), chain.reshape(-1, 3).max(axis=0)
        centre, half = (lo + hi) / 2.0, float(np.max(hi - lo)) / 2.0 + 0.05
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1.0, 1.0, 1.0))
        ax.set_xlabel("forward (m)", fontsize=8)
        ax.set_ylabel("left (m)", fontsize=8)
        ax.set_zlabel("up (m)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(label, fontsize=9)
        ax.view_init(elev=12, azim=-75)
        tip = chain[:, -1]
        ax.plot(tip[:, 0], tip[:, 1], tip[:, 2], color="0.6", lw=0.8)  # the fingertip path
        (line,) = ax.plot([], [], [], "-o", color=colour, lw=3, ms=4)
        panels.append((line, chain))
    if title:
        fig.suptitle(title)

    def update(i: int) -> list[Artist]:
        for line, chain in panels:
            line.set_data_3d(chain[i, :, 0], chain[i, :, 1], chain[i, :, 2])
        return [line for line, _ in panels]

    animation = FuncAnimation(fig, update, frames=n_frames, blit=False)
    animation.save(str(path), writer=PillowWriter(fps=fps), dpi=80)
    return path
