"""Benchmark figures of the motion stage (``tplfd bench motion [--quick]``).

Per benchmark path (pick-and-place and glue, their true paths and the paths reproduced from a model
taught on five simulated demonstrations, a line, a wavy line): the planned duration, TOPP-RA's
(joint velocity and acceleration limits, the same tool-speed cap, no jerk limit, the same joint
path and gripper dwells: the ``toppra`` package's, and ours on the same grid, which creeps across a
cusp where the package crawls) and the ratio to the shorter of the two, the planning time per
second of motion (wall clock and this process's CPU time, which a loaded machine inflates less),
the peak use of each limit (joint velocity, acceleration, jerk from the trajectory's own
derivatives, tool speed from its forward kinematics at 500 Hz) and the tool's largest distance from
the path. Then IK time per point, Ruckig's online update per cycle and the simulated UR5's
real-time factor.
"""

from __future__ import annotations

import time

import numpy as np
import ruckig

from tplfd.bench.timing import best_time, best_times
from tplfd.motion.config import MotionConfig
from tplfd.motion.kinematics import HOME_Q, UR5Kinematics
from tplfd.motion.trajectory import Trajectory, plan_trajectory

SEED = 1


def pick_and_place(n: int) -> np.ndarray:
    """A path (n, 5): down to a part at (0.5, 0, 0.02), close, up and across, 0.3 m high."""
    s = np.linspace(0.0, 1.0, n)
    z = np.where(s < 0.5, 0.30 - 0.28 * np.sin(np.pi * s),
                 0.02 + 0.23 * np.sin(np.pi * (s - 0.5)))
    return np.column_stack([4.0 * s, 0.35 + 0.3 * s, -0.2 + 0.4 * s, z, s >= 0.5])


def wavy_line(n: int) -> np.ndarray:
    """A path (n, 5) across the table with a 5 cm side-to-side wave, gripper open."""
    s = np.linspace(0.0, 1.0, n)
    y = -0.3 + 0.6 * s + 0.05 * np.sin(6 * np.pi * s)
    return np.column_stack([4.0 * s, 0.3 + 0.4 * s, y, np.full(n, 0.1), np.zeros(n)])


def line(n: int) -> np.ndarray:
    """A straight path (n, 5) across the table, 0.6 m at 0.15 m height, gripper open."""
    s = np.linspace(0.0, 1.0, n)
    return np.column_stack([4.0 * s, 0.35 + 0.3 * s, -0.3 + 0.5 * s, np.full(n, 0.15), np.zeros(n)])


def reproduced_path(task: str, quick: bool) -> np.ndarray:
    """The path (T, 5) reproduced for scene 0 of ``task`` by a model taught on 5 simulated
    demonstrations (seed SEED; quick: 12 Gaussians instead of the held-out choice, the model kept
    even if its held-out check fails)."""
    from tplfd.demos import DemoSet
    from tplfd.learn import GMMConfig
    from tplfd.pipeline import TeachConfig, reproduce, teach
    from tplfd.sim import simulate_demos, simulate_scene

    camera, images, paths, _ = simulate_demos(task, 5, SEED)
    names = [f"demo_{m + 1:02d}" for m in range(len(images))]
    config = TeachConfig(hands="off", **({"gmm": GMMConfig(n_components=12)} if quick else {}))
    model, _ = teach(DemoSet(camera, images, paths, names, [], []), config, task=task, force=quick)
    image, truth, _ = simulate_scene(task, SEED, 0)
    path, _ = reproduce(model, image, start=tuple(truth[0, 1:4]), camera=camera)
    return path


def benchmark_paths(quick: bool) -> dict[str, np.ndarray]:
    """The benchmark paths by name, each (T, 5)."""
    from tplfd.sim import simulate_scene

    paths = {"line": line(61), "wavy line": wavy_line(161)}
    for task in ("pick_place", "glue"):
        paths[f"{task} true"] = simulate_scene(task, SEED, 0)[1]
        paths[f"{task} reproduced"] = reproduced_path(task, quick)
    return paths


def limit_use(trajectory: Trajectory, config: MotionConfig) -> dict[str, float]:
    """Peak share of each limit the trajectory uses."""
    limits = config.limits.arrays()
    tool_speed = np.linalg.norm(np.diff(trajectory.tool, axis=0), axis=1) * config.rate
    return {"v": float((np.abs(trajectory.qd) / limits["velocity"]).max()),
            "a": float((np.abs(trajectory.qdd) / limits["acceleration"]).max()),
            "j": float((np.abs(trajectory.jerk) / limits["jerk"]).max()),
            "tool": float(tool_speed.max() / config.limits.tool_speed)}


def _trajectory_figures(kinematics: UR5Kinematics, config: MotionConfig, quick: bool) -> list:
    from tplfd.motion.reference import toppra_duration

    repeats = 1 if quick else 3
    print("path                  points  duration s  TOPP-RA s  ours s  ratio  plan ms  cpu ms"
          "  ms per s  cpu per s  peak use v / a / j / tool  max dev mm")
    planned, ratios, per_second, cpu_per_second = [], [], [], []
    for name, path in benchmark_paths(quick).items():
        trajectory = plan_trajectory(path, config, kinematics=kinematics)
        seconds, cpu = best_times(lambda: plan_trajectory(path, config, kinematics=kinematics),
                                  repeats)
        package = toppra_duration(path, config, kinematics)
        own = toppra_duration(path, config, kinematics, own=True)
        use = limit_use(trajectory, config)
        ratios.append(trajectory.duration / min(package, own))
        per_second.append(seconds * 1e3 / trajectory.duration)
        cpu_per_second.append(cpu * 1e3 / trajectory.duration)
        print(f"{name:<21} {len(path):7d} {trajectory.duration:11.3f} {package:10.3f} {own:7.3f}"
              f" {ratios[-1]:6.3f} {seconds * 1e3:8.1f} {cpu * 1e3:7.1f} {per_second[-1]:9.1f}"
              f" {cpu_per_second[-1]:10.1f}"
              f"  {use['v']:.2f} / {use['a']:.2f} / {use['j']:.2f} / {use['tool']:.2f}"
              f" {trajectory.max_deviation * 1e3:11.3f}")
        planned.append((name, path, trajectory))
    print(f"worst ratio to TOPP-RA {max(ratios):.3f} (to the shorter of the toppra package's and "
          f"ours), worst planning {max(per_second):.1f} ms per s of motion, "
          f"{max(cpu_per_second):.1f} ms of CPU (best of repeats, one process, shared machine)")
    return planned


def _ik_figures(kinematics: UR5Kinematics, repeats: int) -> None:
    points = pick_and_place(400)[:, 1:4]
    along = best_time(lambda: kinematics.ik_path(points), repeats) / len(points)
    cold = best_time(lambda: kinematics.ik(points[len(points) // 2], HOME_Q), repeats)
    print(f"IK along a path (seeded by the previous point): {along * 1e6:8.1f} us per point")
    print(f"IK from HOME_Q (cold seed):                      {cold * 1e6:8.1f} us per point")


def _ruckig_cycle(config: MotionConfig, repeats: int) -> None:
    """Time of one online update of a 6-DoF Ruckig over a joint move (the simulated robot's stop
    and move commands): the first (which computes the trajectory) and the mean of the others."""
    limits = config.limits.arrays()
    first, later = np.inf, np.inf
    for _ in range(repeats):
        inp = ruckig.InputParameter(6)
        inp.current_position = list(HOME_Q)
        inp.target_position = list(HOME_Q + [0.8, -0.4, 0.5, 0.3, 0.6, -1.0])
        inp.max_velocity = list(limits["velocity"])
        inp.max_acceleration = list(limits["acceleration"])
        inp.max_jerk = list(limits["jerk"])
        otg, out = ruckig.Ruckig(6, config.dt), ruckig.OutputParameter(6)
        start = time.perf_counter()
        otg.update(inp, out)
        first = min(first, time.perf_counter() - start)
        out.pass_to_input(inp)
        cycles, start = 0, time.perf_counter()
        while otg.update(inp, out) == ruckig.Result.Working:
            out.pass_to_input(inp)
            cycles += 1
        later = min(later, (time.perf_counter() - start) / max(cycles, 1))
    print(f"Ruckig online update (6 DoF, {config.rate:g} Hz): first cycle {first * 1e6:.1f} us "
          f"(computes), then {later * 1e6:.1f} us per cycle")


def _robot_figures(planned: list) -> None:
    from tplfd.sim.robot import Execute, MoveTo, SimulatedUR5

    robot = SimulatedUR5()
    robot.connect()
    try:
        for name, path, trajectory in planned:
            robot.send_command(MoveTo(tuple(trajectory.q[0])))
            robot.wait_until_idle(timeout=60.0)
            started, wall = robot.get_state().t, time.perf_counter()
            robot.send_command(Execute(trajectory))
            state = robot.wait_until_idle(timeout=trajectory.duration + 5.0)
            wall = time.perf_counter() - wall
            error = np.linalg.norm(state.tool_position - path[-1, 1:4]) * 1e3
            print(f"simulated UR5, {name:<21} real-time factor {(state.t - started) / wall:7.0f}x,"
                  f" ends {error:.4f} mm from the path end")
    finally:
        robot.disconnect()


def main(quick: bool = False) -> None:
    """Print the figures; ``quick`` takes fewer repetitions and a fixed number of Gaussians."""
    config = MotionConfig()
    kinematics = UR5Kinematics.from_config(config)
    limits = config.limits
    print(f"limits: joint velocity {limits.velocity[0]:.3f} rad/s, acceleration "
          f"{limits.acceleration[0]:.2f} rad/s^2, jerk {limits.jerk[0]:.0f} rad/s^3, tool speed "
          f"{limits.tool_speed:.2f} m/s; path tolerance {config.path_tolerance * 1e3:.0f} mm")
    planned = _trajectory_figures(kinematics, config, quick)
    _ik_figures(kinematics, 1 if quick else 5)
    _ruckig_cycle(config, 1 if quick else 5)
    _robot_figures(planned)


if __name__ == "__main__":
    main()
