"""Plan a path: a tool path (t, x, y, z, g) in the robot base frame -> a jerk-limited UR5 trajectory.

    python examples/02_plan_a_path.py

IK on the real UR5 model (Pinocchio, example-robot-data's URDF), timing within the UR5's limits.
"""

import argparse

import numpy as np

from tplfd.motion import plan_trajectory


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(argv)
    s = np.linspace(0.0, 1.0, 50)
    path = np.column_stack([4.0 * s,                                  # t (s): the demonstration's pace
                            0.35 + 0.15 * s, 0.10 * np.sin(np.pi * s),  # x, y (m): an arc over the table
                            0.25 - 0.10 * s, (s > 0.8).astype(float)])  # z (m), gripper closes at the end
    trajectory = plan_trajectory(path)
    print(f"{len(path)} path points -> {len(trajectory.q)} joint samples over {trajectory.duration:.2f} s, "
          f"tool within {trajectory.max_deviation * 1000:.2f} mm of the path")
    return trajectory


if __name__ == "__main__":
    main()
