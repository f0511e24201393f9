"""One guarded call of Ruckig's offline calculation.

Ruckig 0.19 raises ``RuckigError`` ("error in step 1") on inputs exactly at the boundary between
two profile types, e.g. a distance of 2 J (A / J)^3 = 0.1 rad at A = 5, J = 50: a rest-to-rest
move that just reaches the acceleration limit. Shaving the jerk limit by a few parts per million
moves the input off the boundary; the answer stays within the original limits.
"""

from __future__ import annotations

import ruckig

from tplfd.errors import TrajectoryError

JERK_SHAVE = 1e-6
ATTEMPTS = 3


def calculate(inp: ruckig.InputParameter) -> ruckig.Trajectory:
    """Ruckig's time-optimal trajectory for ``inp``; on a boundary failure ``inp.max_jerk`` is
    shaved (in place, so an online loop on ``inp`` stays consistent) and the call retried.

    Raises TrajectoryError if Ruckig finds no trajectory.
    """
    trajectory = ruckig.Trajectory(inp.degrees_of_freedom)
    for _ in range(ATTEMPTS):
        try:
            result = ruckig.Ruckig(inp.degrees_of_freedom).calculate(inp, trajectory)
        except ruckig.RuckigError:
            inp.max_jerk = [j * (1 - JERK_SHAVE) for j in inp.max_jerk]
            continue
        if result == ruckig.Result.Working:
            return trajectory
        break
    raise TrajectoryError(f"Ruckig found no trajectory from position {list(inp.current_position)}"
                          f" velocity {list(inp.current_velocity)} to position "
                          f"{list(inp.target_position)} velocity {list(inp.target_velocity)}")
