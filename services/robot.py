"""The robot service: the simulated UR5 on the bus, streaming its state, taking commands.

    tplfd router &                                         # or: tplfd launch
    python -m tplfd_services.robot --state-rate 100        # Ctrl-C stops it
    tplfd echo tplfd/cell1/robot/state                     # watch it

Subscribes to ``robot/command`` (:class:`~tplfd.bus.messages.RobotCommand`: execute a trajectory
given inline, stop, set_gripper, home) and publishes ``robot/state``
(:class:`~tplfd.bus.messages.RobotState`). A command the robot rejects (a trajectory off the
robot, at another rate or breaking the joint limits; a move while busy; malformed JSON) is
answered on ``robot/error`` with the reason, and the service goes on.

Timing: the simulator is stepped at its control rate (500 Hz, ``MotionConfig.rate``) in real
time: every tick advances it by as many control cycles as wall-clock time has passed. The state is
published once per tick, at ``--state-rate`` Hz (default 100; up to the control rate). Measured on
the 2-core machine with the recorder and router, 5 s: at 100 Hz the robot takes 6 % of a core,
the recorder 3 %, the router 2 %; at 500 Hz 20 %, 11 % and 4 % (387 B per state, none lost). 500 Hz
works, 100 Hz leaves the cores to vision and the learner.
"""

from __future__ import annotations

import argparse
import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable

from scipy.spatial.transform import Rotation

from tplfd.bus import messages
from tplfd.bus.keys import Keys
from tplfd.bus.service import Publication, Service, stop_on_signals
from tplfd.bus.session import BusConfig, add_bus_arguments, bus_config_from_args
from tplfd.errors import InputError, TplfdError
from tplfd.motion import Trajectory
from tplfd.sim.robot import (Command, Execute, Home, RobotConfig, SetGripper, SimulatedUR5, Stop,
                             make_robot)
from tplfd.sim.robot import RobotState as SimState
from tplfd_services.convert import trajectory_from_message

DEFAULT_STATE_RATE = 100.0   # Hz
MAX_CATCH_UP_S = 0.5         # at most this much simulated time per tick after a stall
STATUS_OF_MODE = {"idle": "idle", "executing": "moving", "stopping": "moving", "moving": "moving"}


@dataclass
class RobotServiceState:
    """What the handlers share: the robot, the key space and the real-time clock.

    clock : seconds of a monotonic clock (``time.monotonic``; a test gives its own)
    started : the clock's time at which the simulated time 0 was
    stopped : whether the last command was a stop (status "stopped" once at rest)
    """

    robot: SimulatedUR5
    keys: Keys
    clock: Callable[[], float] = time.monotonic
    started: float | None = None
    stopped: bool = False

    def __post_init__(self) -> None:
        if self.started is None:
            self.started = self.clock()


# -- conversions between the wire and the simulator ----------------------------------------------
def robot_command(command: messages.RobotCommand, robot: SimulatedUR5) -> Command:
    """The simulator's command of a wire command; InputError for a gripper outside [0, 1]."""
    if command.command == "execute":
        return Execute(trajectory_from_message(command.trajectory, robot))
    if command.command == "set_gripper":
        if not 0.0 <= command.gripper <= 1.0:
            raise InputError(f"RobotCommand.gripper must lie in [0, 1] (0 open, 1 closed), "
                             f"got {command.gripper}")
        return SetGripper(closed=command.gripper >= 0.5)
    return Stop() if command.command == "stop" else Home()


def state_message(state: SimState, stopped: bool = False) -> messages.RobotState:
    """The wire RobotState of the simulator's state; quaternion (x, y, z, w)."""
    status = STATUS_OF_MODE[state.mode]
    return messages.RobotState(t=state.t, q=state.q, qd=state.qd, tool_position=state.tool_position,
                               tool_quaternion=Rotation.from_matrix(state.tool_rotation).as_quat(),
                               gripper=state.gripper,
                               status="stopped" if stopped and status == "idle" else status)


# -- the handlers ----------------------------------------------------------------------------------
def handle_command(command: messages.RobotCommand, state: RobotServiceState) -> list[Publication]:
    """Start ``command`` on the robot and publish the state right away.

    Raises TrajectoryError (rejected trajectory, robot busy) or InputError (bad gripper value):
    the service base answers them on ``robot/error``.
    """
    state.robot.send_command(robot_command(command, state.robot))
    state.stopped = command.command == "stop"
    return [Publication(state.keys.robot_state(), state_message(state.robot.get_state(), state.stopped))]


def tick(state: RobotServiceState) -> list[Publication]:
    """Step the simulator up to the wall clock (control cycles of ``dt``) and publish its state."""
    robot = state.robot
    now = state.clock()
    due = int(round((now - state.started) / robot.dt, 6)) - round(robot.t / robot.dt)
    for _ in range(min(due, int(MAX_CATCH_UP_S / robot.dt))):
        robot.step()
    if due * robot.dt > MAX_CATCH_UP_S:  # after a stall, simulated time does not run after the clock
        state.started = now - robot.t
    return [Publication(state.keys.robot_state(), state_message(robot.get_state(), state.stopped))]


def main(config: BusConfig, robot_config: RobotConfig | None = None,
         state_rate: float = DEFAULT_STATE_RATE) -> None:
    """Serve the simulated UR5 until SIGINT / SIGTERM; state published at ``state_rate`` Hz."""
    robot_config = robot_config or RobotConfig()
    if not 0 < state_rate <= robot_config.motion.rate:
        raise InputError(f"state rate {state_rate!r} Hz must lie in (0, {robot_config.motion.rate:g}] "
                         f"(the control rate)")
    stop = threading.Event()
    stop_on_signals(stop)  # first, so that SIGTERM during start-up is a clean stop too
    robot = make_robot(robot_config)
    robot.connect()
    try:
        with Service("robot", config, state=RobotServiceState(robot, config.keys)) as service:
            service.on_message(config.keys.robot_command(), messages.RobotCommand, handle_command)
            service.every(1.0 / state_rate, tick)
            service.run_forever(stop)
    finally:
        robot.disconnect()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--state-rate", type=float, default=DEFAULT_STATE_RATE,
                        help=f"robot/state publications per second (default {DEFAULT_STATE_RATE:g})")
    add_bus_arguments(parser)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO)
    try:
        main(bus_config_from_args(args), state_rate=args.state_rate)
    except TplfdError as error:
        parser.exit(2, f"robot: error: {error}\n")
