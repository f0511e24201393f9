"""A picture of a trajectory: joints against their limits, and the tool path."""

from __future__ import annotations

import numpy as np

from tplfd.motion.trajectory import Trajectory


def plot_trajectory(trajectory: Trajectory, path: np.ndarray, png) -> None:
    """Write a PNG: joint positions and velocities with their limits, the tool path from above
    and its height over time, the path's points over the trajectory's tool points.

    path : array, shape (T, 5), the planned path (t, x, y, z, g).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    limits = trajectory.limits.arrays()
    t = trajectory.t
    figure, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j in range(6):
        colour = colours[j % len(colours)]
        axes[0, 0].plot(t, trajectory.q[:, j], color=colour, label=f"q{j + 1}")
        axes[0, 1].plot(t, trajectory.qd[:, j], color=colour, label=f"q{j + 1}")
        for bound in (limits["velocity"][j], -limits["velocity"][j]):
            axes[0, 1].axhline(bound, color=colour, linestyle=":", linewidth=0.8)
    for bound in (limits["position_lower"].min(), limits["position_upper"].max()):
        axes[0, 0].axhline(bound, color="grey", linestyle=":", linewidth=0.8)
    axes[0, 0].set(title="joint positions (dotted: widest joint range)", xlabel="t (s)",
                   ylabel="rad")
    axes[0, 1].set(title="joint velocities (dotted: limits)", xlabel="t (s)", ylabel="rad/s")
    axes[0, 0].legend(loc="upper right", fontsize="small", ncol=3)
    closed = trajectory.g >= 0.5
    axes[1, 0].plot(path[:, 1], path[:, 2], "o", color="grey", markersize=3, label="path points")
    axes[1, 0].plot(trajectory.tool[:, 0], trajectory.tool[:, 1], color=colours[0],
                    label="tool (FK)")
    axes[1, 0].plot(trajectory.tool[closed, 0], trajectory.tool[closed, 1], ".",
                    color=colours[3], markersize=2, label="gripper closed")
    axes[1, 0].set(title=f"tool path from above, max deviation "
                         f"{trajectory.max_deviation * 1e3:.2f} mm", xlabel="x (m)",
                   ylabel="y (m)", aspect="equal")
    axes[1, 0].legend(fontsize="small")
    axes[1, 1].plot(t, trajectory.tool[:, 2], color=colours[0], label="tool z")
    axes[1, 1].fill_between(t, 0, trajectory.tool[:, 2].max(), where=closed, color=colours[3],
                            alpha=0.15, label="gripper closed")
    axes[1, 1].set(title=f"tool height; duration {trajectory.duration:.2f} s, lower bound "
                         f"{trajectory.lower_bound:.2f} s", xlabel="t (s)", ylabel="z (m)")
    axes[1, 1].legend(fontsize="small")
    figure.savefig(png, dpi=100)
    plt.close(figure)
