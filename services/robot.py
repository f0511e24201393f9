"""The robot service: the cell's robot on the bus, streaming its state, taking commands.

    tplfd router &                                         # or: tplfd launch
    python -m tplfd_services.robot --state-rate 100        # Ctrl-C stops it
    python -m tplfd_services.robot --cell-config deploy/cell.toml   # its [robot] and [workspace]
    tplfd echo tplfd/cell1/robot/state                     # watch it

The robot is whatever :class:`tplfd.hw.robot.Robot` the cell file's ``[robot]`` names (default the
simulated UR5, ``sim_ur5``); the service knows only the interface, so a real driver plugs in
without touching it (docs/hardware.md). Every motion is checked by the interface before the arm
moves (:mod:`tplfd.hw.safety`: the trajectory's times, positions against velocities, limits, start,
gripper values, the cell's workspace).

Subscribes to ``robot/command`` (:class:`~tplfd.bus.messages.RobotCommand`: execute a trajectory
given inline, stop, set_gripper, home; the planner's) and ``robot/stop`` (a RobotCommand "stop"
and nothing else: the operator's stop, ``tplfd stop``), and publishes ``robot/state``
(:class:`~tplfd.bus.messages.RobotState`). A command the robot rejects (an unsafe trajectory; a
move while busy or teaching; malformed JSON) is answered on ``robot/error`` with the reason, and
the service goes on.

Teach mode (section 3.2) is the queryable ``robot/teach``
(:class:`~tplfd.bus.messages.TeachCommand` -> :class:`~tplfd.bus.messages.TeachReply`): "begin" a
demonstration (task, index, image id of its scene), "move_to" tool points or "jog" the joints,
"set_gripper", "save" way points ("freedrive" frees the arm for a person's hand, who drags it
and saves way points, "hold" holds it again), then "end": the robot publishes ``demo/<task>/<index>``
(:class:`~tplfd.bus.messages.Demonstration`, the path interpolated between the way points by
:class:`tplfd.sim.teach.Teacher`). The state says "teaching" until the end (or "cancel", which
also stops a move under way). A move in teach mode runs on the robot's clock (the simulator's sped up by
[robot] move_time_scale, docs/hardware.md) and is answered
once done; meanwhile the service goes on (robot/state flows, a stop is taken) and other teach
commands are refused until it is. A bad teach command (no "begin", fewer than 2 way points at
"end", a point outside the workspace) is answered with the reason on the query and on
``robot/error``; the demonstration stays open.

Timing: the robot runs its own clock (the simulator: a thread stepping it at the 500 Hz control
rate with the wall clock, ``tplfd.hw.robots.SimUR5Config``); the state is published at
``--state-rate`` Hz (default 100; up to the control rate). What a state rate costs:
docs/hardware.md.
"""

from __future__ import annotations

import argparse
import threading
from dataclasses import dataclass

from scipy.spatial.transform import Rotation

from tplfd.bus import messages
from tplfd.bus.keys import Keys
from tplfd.bus.service import Answer, Later, Publication, Service, run_service, stop_on_signals
from tplfd.bus.session import BusConfig
from tplfd.errors import InputError, TrajectoryError
from tplfd.hw.cell import SERVICE_ROBOT, load_robot_config
from tplfd.hw.robot import (Command, Execute, Freedrive, Home, Robot, RobotConfig, RobotState, SetGripper,
                            Stop)
from tplfd.hw.robots import make_robot
from tplfd.hw.safety import check_path_in_workspace, gripper_closed
from tplfd.sim.teach import MOVE_TIMEOUT, Teacher
from tplfd_services.convert import trajectory_from_message

DEFAULT_STATE_RATE = 100.0   # Hz
STATUS_OF_MODE = {"idle": "idle", "executing": "moving", "stopping": "moving", "moving": "moving",
                  "freedrive": "teaching"}
TEACH_MOVES = ("move_to", "jog", "set_gripper")
TEACH_POLL_S = 0.002         # s between checks that a teach move is done (a cheap check under the lock;
                             # at Later's 10 ms a way point of the demo took 74 ms, at 2 ms 64: docs/hardware.md)


@dataclass
class RobotServiceState:
    """What the handlers share: the robot (running its own clock) and the key space.

    stopped : whether the last command was a stop (status "stopped" once at rest)
    teaching : the demonstration being taught, None outside teach mode
    """

    robot: Robot
    keys: Keys
    stopped: bool = False
    teaching: "TeachSession | None" = None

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


# -- conversions between the wire and the robot interface ----------------------------------------
def robot_command(command: messages.RobotCommand, robot: Robot) -> Command:
    """The robot's command of a wire command; InputError for a gripper outside [0, 1]."""
    if command.command == "execute":
        return Execute(trajectory_from_message(command.trajectory, robot))
    if command.command == "set_gripper":
        return SetGripper(closed=gripper_closed(command.gripper, "RobotCommand.gripper"))
    return Stop() if command.command == "stop" else Home()


def state_message(state: RobotState, stopped: bool = False, teaching: bool = False) -> messages.RobotState:
    """The wire RobotState of the robot's state; quaternion (x, y, z, w)."""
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
def handle_stop(command: messages.RobotCommand, state: RobotServiceState) -> list[Publication]:
    """``robot/stop``: stop the robot (in teach mode too); any other command is refused, so that an
    identity allowed this key alone (the operator) can stop the arm but never move it."""
    if command.command != "stop":
        raise InputError(f"rejected {command.command!r} on robot/stop: only 'stop' is taken there "
                         "(the robot is moved on robot/command, by the planner)")
    return handle_command(command, state)


def handle_teach(command: messages.TeachCommand, state: RobotServiceState) -> Answer | Later:
    """Do one teach-mode step; the reply says where the tool is and how many way points are saved.

    A move ("move_to", "jog", "set_gripper") is started here and answered once done (Later): the
    service goes on meanwhile (robot/state flows, a stop is taken). "end" publishes the
    Demonstration (path (T, 5): t, x, y, z, g, from ``Teacher.path``; (T, 6) with the yaw when a
    "move_to" gave one) on ``demo/<task>/<index>``
    and leaves teach mode. Raises InputError (no demonstration begun, one already begun, fewer
    than 2 way points, bad path timing), UnreachableError (a point the IK cannot reach) or
    TrajectoryError (a point or move outside the workspace or the joint limits, the robot busy).
    """
    if command.command == "begin":
        begin_teaching(command, state)
    elif state.teaching is None:
        raise InputError(f"teach command {command.command!r} without a demonstration: send "
                         f"'begin' (task, index, image_id) first")
    session = state.teaching
    teacher = session.teacher
    mode = state.robot.get_state().mode
    if command.command == "cancel":
        state.teaching = None
        if mode in ("executing", "stopping", "moving"):
            state.robot.send_command(Stop())
        state.robot.send_command(Freedrive(False))
        return teach_answer(command, state, session)
    if mode not in ("idle", "freedrive"):
        raise TrajectoryError(f"teach command {command.command!r} refused: the robot is {mode} "
                              f"(wait for the reply of the last move, or send stop)")
    if mode == "freedrive" and command.command in ("move_to", "jog"):
        raise TrajectoryError(f"teach command {command.command!r} refused: the arm is in freedrive "
                              f"(a hand moves it); send 'hold' first")
    if command.command in ("freedrive", "hold"):
        state.robot.send_command(Freedrive(command.command == "freedrive"))
        return teach_answer(command, state, session)
    if command.command in TEACH_MOVES:
        if command.command == "move_to":
            teacher.start_move_tool_to(command.point, command.yaw)
        elif command.command == "jog":
            teacher.start_jog(command.dq)
        else:
            teacher.start_gripper(gripper_closed(command.gripper, "TeachCommand.gripper"))
        return Later(done=lambda s: s.robot.is_idle(), answer=lambda s: teach_answer(command, s, session),
                     timeout_s=MOVE_TIMEOUT, poll_s=TEACH_POLL_S)
    published = []
    if command.command == "save":
        teacher.save()
    elif command.command == "end":
        published = [demonstration_publication(session, command, state.keys)]
        state.teaching = None
        state.robot.send_command(Freedrive(False))
    return teach_answer(command, state, session, published)


def teach_answer(command: messages.TeachCommand, state: RobotServiceState, session: "TeachSession",
                 published: list[Publication] = ()) -> Answer:
    """The TeachReply of ``command`` (where the tool is now), with ``published`` and the state."""
    tool = state.robot.get_state()
    reply = messages.TeachReply(
        command=command.command, task=session.begin.task, index=session.begin.index,
        waypoints=len(session.teacher.waypoints), tool_position=tool.tool_position,
        gripper=tool.gripper, demo_key=published[0].key if published else None,
        samples=len(published[0].message.path) if published else 0)
    return Answer(reply, publish=[*published, state.state_publication()])


def begin_teaching(command: messages.TeachCommand, state: RobotServiceState) -> None:
    """Enter teach mode for the demonstration of ``command`` (a "begin")."""
    state.keys.demo(command.task, command.index)  # a task that is no key segment fails here
    if state.teaching is not None:
        begin = state.teaching.begin
        raise InputError(f"already teaching demonstration {begin.index} of {begin.task!r}: end "
                         f"or cancel it before beginning another")
    mode = state.robot.get_state().mode
    if mode != "idle":
        raise TrajectoryError(f"cannot begin teaching: the robot is {mode}; stop it and wait "
                              f"until idle first")
    state.teaching = TeachSession(command, Teacher(state.robot, state.robot.kinematics))
    state.stopped = False


def demonstration_publication(session: TeachSession, end: messages.TeachCommand, keys: Keys) -> Publication:
    """The Demonstration of the saved way points, on ``demo/<task>/<index>``."""
    begin = session.begin
    path = session.teacher.path(speed=end.speed, rate=end.rate, pause=end.pause)
    check_path_in_workspace(path[:, 1:4], session.teacher.robot.config.workspace,
                            what=f"the demonstration {begin.index} of {begin.task!r}")
    return Publication(keys.demo(begin.task, begin.index), messages.Demonstration.of_path(
        path, task=begin.task, index=begin.index, image_id=begin.image_id, camera=begin.camera))


def tick(state: RobotServiceState) -> list[Publication]:
    """The robot's state now (the robot runs its own clock)."""
    return [state.state_publication()]


def main(config: BusConfig, robot_config: RobotConfig | None = None,
         state_rate: float = DEFAULT_STATE_RATE) -> None:
    """Serve the cell's robot until SIGINT / SIGTERM.

    Parameters
    ----------
    config : BusConfig
        Where the bus is (endpoint, mode, cell).
    robot_config : RobotConfig or None
        The robot; None: the simulated UR5 on a realtime clock.
    state_rate : float
        Hz at which ``robot/state`` is published, in (0, the control rate].

    Raises
    ------
    InputError
        If the robot does not run on a realtime clock or ``state_rate`` is out of range.
    """
    robot_config = robot_config or load_robot_config(None, SERVICE_ROBOT)
    if getattr(robot_config, "clock", "realtime") != "realtime":
        raise InputError(f"the robot service drives a robot on its own clock: [robot] clock must "
                         f"be 'realtime', got {robot_config.clock!r}")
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
            service.on_message(config.keys.robot_stop(), messages.RobotCommand, handle_stop)
            service.on_query(config.keys.robot_teach(), messages.TeachCommand, handle_teach)
            service.every(1.0 / state_rate, tick)
            service.run_forever(stop)
    finally:
        robot.disconnect()


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--state-rate", type=float, default=DEFAULT_STATE_RATE,
                        help=f"robot/state publications per second (default {DEFAULT_STATE_RATE:g})")
    parser.add_argument("--cell-config", metavar="CELL.toml",
                        help="the cell file whose [robot] (type, options) and [workspace] to use "
                             "(default: the simulated UR5, realtime, the default workspace)")


def _serve(config: BusConfig, args: argparse.Namespace) -> None:
    main(config, load_robot_config(args.cell_config, SERVICE_ROBOT), state_rate=args.state_rate)


if __name__ == "__main__":
    run_service("robot", __doc__, _serve, _arguments)
