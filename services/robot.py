"""The robot service: the simulated UR5 on the bus, streaming its state, taking commands.

    tplfd router &                                         # or: tplfd launch
    python -m tplfd_services.robot --state-rate 100        # Ctrl-C stops it
    tplfd echo tplfd/cell1/robot/state                     # watch it

Subscribes to ``robot/command`` (:class:`~tplfd.bus.messages.RobotCommand`: execute a trajectory
given inline, stop, set_gripper, home) and publishes ``robot/state``
(:class:`~tplfd.bus.messages.RobotState`). A command the robot rejects (a trajectory off the
robot, at another rate or breaking the joint limits; a move while busy or teaching; malformed
JSON) is answered on ``robot/error`` with the reason, and the service goes on.

Teach mode (section 3.2) is the queryable ``robot/teach``
(:class:`~tplfd.bus.messages.TeachCommand` -> :class:`~tplfd.bus.messages.TeachReply`): "begin" a
demonstration (task, index, image id of its scene), "move_to" tool points or "jog" the joints,
"set_gripper", "save" way points, then "end": the robot publishes ``demo/<task>/<index>``
(:class:`~tplfd.bus.messages.Demonstration`, the path interpolated between the way points by
:class:`tplfd.sim.teach.Teacher`). The state says "teaching" until the end (or "cancel"). A move
in teach mode is done within the command, in simulated time (the simulated hand drags the arm
at once); the real-time clock then restarts from the robot's time. A bad teach command (no
"begin", fewer than 2 way points at "end", an unreachable point) is answered with the reason on
the query and on ``robot/error``; the demonstration stays open.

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
from tplfd.bus.service import Answer, Publication, Service, stop_on_signals
from tplfd.bus.session import BusConfig, add_bus_arguments, bus_config_from_args
from tplfd.errors import InputError, TplfdError, TrajectoryError
from tplfd.hw.safety import check_path_in_workspace, gripper_closed
from tplfd.sim.robot import (Command, Execute, Home, RobotConfig, SetGripper, SimulatedUR5, Stop,
                             make_robot)
from tplfd.sim.robot import RobotState as SimState
from tplfd.sim.teach import Teacher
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
    teaching : the demonstration being taught, None outside teach mode
    """

    robot: SimulatedUR5
    keys: Keys
    clock: Callable[[], float] = time.monotonic
    started: float | None = None
    stopped: bool = False
    teaching: "TeachSession | None" = None

    def __post_init__(self) -> None:
        if self.started is None:
            self.started = self.clock()

    def state_publication(self) -> Publication:
        """The robot's state now, on ``robot/state``."""
        return Publication(self.keys.robot_state(), state_message(
            self.robot.get_state(), self.stopped, teaching=self.teaching is not None))


@dataclass
class TeachSession:
    """A demonstration in teach mode: its "begin" command (task, index, image id, camera) and the
    teacher that moves the arm and keeps the saved way points."""

    begin: messages.TeachCommand
    teacher: Teacher


# -- conversions between the wire and the simulator ----------------------------------------------
def robot_command(command: messages.RobotCommand, robot: SimulatedUR5) -> Command:
    """The simulator's command of a wire command; InputError for a gripper outside [0, 1]."""
    if command.command == "execute":
        return Execute(trajectory_from_message(command.trajectory, robot))
    if command.command == "set_gripper":
        return SetGripper(closed=gripper_closed(command.gripper, "RobotCommand.gripper"))
    return Stop() if command.command == "stop" else Home()


def state_message(state: SimState, stopped: bool = False, teaching: bool = False) -> messages.RobotState:
    """The wire RobotState of the simulator's state; quaternion (x, y, z, w)."""
    status = "teaching" if teaching else STATUS_OF_MODE[state.mode]
    return messages.RobotState(t=state.t, q=state.q, qd=state.qd, tool_position=state.tool_position,
                               tool_quaternion=Rotation.from_matrix(state.tool_rotation).as_quat(),
                               gripper=state.gripper,
                               status="stopped" if stopped and status == "idle" else status)


# -- the handlers ----------------------------------------------------------------------------------
def handle_command(command: messages.RobotCommand, state: RobotServiceState) -> list[Publication]:
    """Start ``command`` on the robot and publish the state right away.

    Raises TrajectoryError (rejected trajectory, robot busy) or InputError (bad gripper value, a
    command other than stop in teach mode): the service base answers them on ``robot/error``.
    """
    if state.teaching is not None and command.command != "stop":
        begin = state.teaching.begin
        raise InputError(f"rejected {command.command!r}: the robot is in teach mode (demonstration "
                         f"{begin.index} of {begin.task!r}); end or cancel it on robot/teach first")
    state.robot.send_command(robot_command(command, state.robot))
    state.stopped = command.command == "stop"
    return [state.state_publication()]


# -- teach mode (section 3.2) ------------------------------------------------------------------------
def handle_teach(command: messages.TeachCommand, state: RobotServiceState) -> Answer:
    """Do one teach-mode step; the reply says where the tool is and how many way points are saved.

    "end" publishes the Demonstration (path (T, 5): t, x, y, z, g, from ``Teacher.path``) on
    ``demo/<task>/<index>`` and leaves teach mode. Raises InputError (no demonstration begun, one
    already begun, fewer than 2 way points, bad path timing), UnreachableError (a point the IK
    cannot reach) or TrajectoryError (a jog beyond the joint limits, the robot busy).
    """
    if command.command == "begin":
        begin_teaching(command, state)
    elif state.teaching is None:
        raise InputError(f"teach command {command.command!r} without a demonstration: send "
                         f"'begin' (task, index, image_id) first")
    session = state.teaching
    teacher, published = session.teacher, []
    if command.command == "move_to":
        teacher.move_tool_to(command.point)
    elif command.command == "jog":
        teacher.jog(command.dq)
    elif command.command == "set_gripper":
        teacher.set_gripper(gripper_closed(command.gripper, "TeachCommand.gripper"))
    elif command.command == "save":
        teacher.save()
    elif command.command == "end":
        published = [demonstration_publication(session, command, state.keys)]
    if command.command in ("end", "cancel"):
        state.teaching = None
    state.started = state.clock() - state.robot.t   # the moves ran in simulated time
    tool = state.robot.get_state()
    reply = messages.TeachReply(
        command=command.command, task=session.begin.task, index=session.begin.index,
        waypoints=len(teacher.waypoints), tool_position=tool.tool_position, gripper=tool.gripper,
        demo_key=published[0].key if published else None,
        samples=len(published[0].message.path) if published else 0)
    return Answer(reply, publish=[*published, state.state_publication()])


def begin_teaching(command: messages.TeachCommand, state: RobotServiceState) -> None:
    """Enter teach mode for the demonstration of ``command`` (a "begin")."""
    state.keys.demo(command.task, command.index)  # a task that is no key segment fails here
    if state.teaching is not None:
        begin = state.teaching.begin
        raise InputError(f"already teaching demonstration {begin.index} of {begin.task!r}: end "
                         f"or cancel it before beginning another")
    if state.robot.busy:
        raise TrajectoryError(f"cannot begin teaching: the robot is {state.robot.get_state().mode}; "
                              f"stop it and wait until idle first")
    state.teaching = TeachSession(command, Teacher(state.robot, state.robot.kinematics))
    state.stopped = False


def demonstration_publication(session: TeachSession, end: messages.TeachCommand, keys: Keys) -> Publication:
    """The Demonstration of the saved way points, on ``demo/<task>/<index>``."""
    begin = session.begin
    path = session.teacher.path(speed=end.speed, rate=end.rate, pause=end.pause)
    check_path_in_workspace(path[:, 1:4], session.teacher.robot.config.workspace,
                            what=f"the demonstration {begin.index} of {begin.task!r}")
    return Publication(keys.demo(begin.task, begin.index), messages.Demonstration(
        task=begin.task, index=begin.index, image_id=begin.image_id, path=path, camera=begin.camera))


def tick(state: RobotServiceState) -> list[Publication]:
    """Step the simulator up to the wall clock (control cycles of ``dt``) and publish its state."""
    robot = state.robot
    now = state.clock()
    due = int(round((now - state.started) / robot.dt, 6)) - round(robot.t / robot.dt)
    for _ in range(min(due, int(MAX_CATCH_UP_S / robot.dt))):
        robot.step()
    if due * robot.dt > MAX_CATCH_UP_S:  # after a stall, simulated time does not run after the clock
        state.started = now - robot.t
    return [state.state_publication()]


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
            service.on_query(config.keys.robot_teach(), messages.TeachCommand, handle_teach)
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
