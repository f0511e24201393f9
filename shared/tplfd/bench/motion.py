"""Benchmark figures of the motion stage (``tplfd bench motion [--quick]``).

IK time per path point, trajectory generation time per second of motion, Ruckig's online update
time per control cycle, the simulated UR5's real-time factor, and the planned durations against
their lower bound and against TOPP-RA (time-optimal under velocity and acceleration limits only,
no jerk limit), when ``toppra`` is installed.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import ruckig

from tplfd.bench.timing import best_time
from tplfd.motion.config import MotionConfig
from tplfd.motion.joint_path import JointPath, build_joint_path
from tplfd.motion.kinematics import HOME_Q, UR5Kinematics
from tplfd.motion.trajectory import plan_trajectory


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



def _ik_figures(kinematics: UR5Kinematics, repeats: int) -> None:
    points = pick_and_place(400)[:, 1:4]
    along = best_time(lambda: kinematics.ik_path(points), repeats) / len(points)
    cold = best_time(lambda: kinematics.ik(points[len(points) // 2], HOME_Q), repeats)
    print(f"IK along a path (seeded by the previous point): {along * 1e6:8.1f} us per point")
    print(f"IK from HOME_Q (cold seed):                      {cold * 1e6:8.1f} us per point")


def _toppra_duration(piece: JointPath, config: MotionConfig) -> float | None:
    """TOPP-RA's duration along ``piece`` under the joint velocity and acceleration limits."""
    try:
        import toppra
        import toppra.algorithm
        import toppra.constraint
    except ImportError:
        return None
    limits = config.limits.arrays()
    constraints = [toppra.constraint.JointVelocityConstraint(
                       np.column_stack([-limits["velocity"], limits["velocity"]])),
                   toppra.constraint.JointAccelerationConstraint(
                       np.column_stack([-limits["acceleration"], limits["acceleration"]]))]
    solver = toppra.algorithm.TOPPRA(constraints, toppra.SplineInterpolator(piece.s, piece.q),
                                     parametrizer="ParametrizeConstAccel")
    return float(solver.compute_trajectory().duration)


def _trajectory_figures(kinematics: UR5Kinematics, repeats: int) -> list:
    print("path                points  plan ms  ms per s of motion  duration s  lower bound s"
          "  max dev mm")
    planned = []
    for name, path in (("pick and place", pick_and_place(81)), ("wavy line", wavy_line(161))):
        trajectory = plan_trajectory(path, kinematics=kinematics)
        seconds = best_time(lambda: plan_trajectory(path, kinematics=kinematics), repeats)
        per_second = seconds * 1e3 / trajectory.duration
        print(f"{name:<18} {len(path):7d} {seconds * 1e3:8.1f} {per_second:19.1f}"
              f" {trajectory.duration:11.3f} {trajectory.lower_bound:14.3f}"
              f" {trajectory.max_deviation * 1e3:11.3f}")
        planned.append((name, path, trajectory))
    return planned


def _optimality_figures(kinematics: UR5Kinematics) -> None:
    """The wavy line without the tool speed cap: ours (jerk-limited) against TOPP-RA (not)."""
    config = dataclasses.replace(MotionConfig(), max_tool_speed=100.0)
    path = wavy_line(161)
    trajectory = plan_trajectory(path, config, kinematics=kinematics)
    piece = build_joint_path(kinematics, path[:, 1:4], kinematics.ik_path(path[:, 1:4]),
                             np.arange(len(path)), config.path_tolerance)
    reference = _toppra_duration(piece, config)
    print(f"wavy line, no tool speed cap: {trajectory.duration:.3f} s (lower bound "
          f"{trajectory.lower_bound:.3f} s); TOPP-RA without jerk limit: "
          + ("toppra not installed" if reference is None else f"{reference:.3f} s"))


def _ruckig_cycle(config: MotionConfig, repeats: int) -> None:
    """Time of one online update of a 6-DoF Ruckig over a joint move: the first (which computes
    the trajectory) and the mean of the others (which sample it)."""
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
            robot.wait_until_idle(timeout=30.0)
            started, wall = robot.get_state().t, time.perf_counter()
            robot.send_command(Execute(trajectory))
            state = robot.wait_until_idle(timeout=trajectory.duration + 5.0)
            wall = time.perf_counter() - wall
            error = np.linalg.norm(state.tool_position - path[-1, 1:4]) * 1e3
            print(f"simulated UR5, {name:<15} real-time factor {(state.t - started) / wall:7.0f}x,"
                  f" ends {error:.4f} mm from the path end")
    finally:
        robot.disconnect()


def main(quick: bool = False) -> None:
    """Print the figures; ``quick`` takes fewer repetitions."""
    repeats = 1 if quick else 5
    config = MotionConfig()
    kinematics = UR5Kinematics.from_config(config)
    _ik_figures(kinematics, repeats)
    planned = _trajectory_figures(kinematics, repeats)
    _optimality_figures(kinematics)
    _ruckig_cycle(config, repeats)
    _robot_figures(planned)


if __name__ == "__main__":
    main()
