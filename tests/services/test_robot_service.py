"""The robot service: its pure handlers on a simulated UR5, then the real process over a real
router on loopback (execute to the path end, bad commands answered on the error key, stop)."""

import subprocess
import sys
import threading

import numpy as np
import pytest

from tplfd.bus import messages as m
from tplfd.bus.keys import Keys
from tplfd.bus.session import Bus, BusConfig, RawSample, open_session, wait_for_services
from tplfd.cli import main as tplfd
from tplfd.errors import InputError, TrajectoryError
from tplfd.motion import HOME_Q, plan_trajectory
from tplfd.sim.robot import SimulatedUR5
from tplfd_services.convert import trajectory_from_message, trajectory_message
from tplfd.hw.robot import Home, MoveTo, SetGripper
from tplfd.hw.robots import SimUR5Config
from tplfd_services.robot import RobotServiceState, handle_command, state_message, tick


def straight_path(robot: SimulatedUR5, offset) -> np.ndarray:
    """A path (2, 5) from the robot's tool point to that point + ``offset`` (3,), gripper open."""
    start = robot.get_state().tool_position
    return np.array([[0.0, *start, 0.0], [1.0, *(start + np.asarray(offset)), 0.0]])


def execute(robot: SimulatedUR5, offset) -> m.RobotCommand:
    trajectory = plan_trajectory(straight_path(robot, offset), q_start=robot.get_state().q)
    return m.RobotCommand(command="execute", trajectory=trajectory_message(trajectory))


def too_fast(robot: SimulatedUR5) -> m.RobotCommand:
    """A trajectory at the control rate that moves joint 1 by 0.1 rad in one cycle (50 rad/s)."""
    t = np.arange(3) * robot.dt
    q = np.repeat(robot.get_state().q[None], 3, axis=0)
    q[1:, 0] += 0.1
    return m.RobotCommand(command="execute", trajectory=m.Trajectory(
        t=t, q=q, qd=np.zeros((3, 6)), g=np.zeros(3), duration=float(t[-1])))


@pytest.fixture
def state() -> RobotServiceState:
    robot = SimulatedUR5()
    robot.connect()
    return RobotServiceState(robot, Keys("test"))


# -- pure handlers, no bus -------------------------------------------------------------------------
def test_execute_runs_the_trajectory_to_the_path_end(state):
    command = m.decode(m.encode(execute(state.robot, [0.05, 0.0, -0.05])), m.RobotCommand)
    end = straight_path(state.robot, [0.05, 0.0, -0.05])[-1, 1:4]
    [published] = handle_command(command, state)
    assert published.key == "tplfd/test/robot/state" and published.message.status == "moving"
    final = state.robot.wait_until_idle(timeout=5.0)
    assert np.linalg.norm(final.tool_position - end) < 1e-3
    assert state_message(final).status == "idle"


def test_state_message_quaternion_is_the_tool_rotation(state):
    message = state_message(state.robot.get_state())
    x, y, z, w = message.tool_quaternion
    # the tool points down at home: its z axis is the base's -z, i.e. a half turn about a
    # horizontal axis, so w = 0 and z = 0
    assert abs(w) < 1e-9 and abs(z) < 1e-9 and np.isclose(x * x + y * y, 1.0)
    assert message.q == pytest.approx(list(HOME_Q))


def test_a_trajectory_breaking_the_velocity_limit_is_rejected(state):
    with pytest.raises(TrajectoryError, match="above its limit"):
        handle_command(too_fast(state.robot), state)
    assert state.robot.get_state().mode == "idle"


def test_a_gripper_outside_0_1_is_rejected(state):
    with pytest.raises(InputError, match=r"gripper must lie in \[0, 1\].*1.5"):
        handle_command(m.RobotCommand(command="set_gripper", gripper=1.5), state)


def test_stop_comes_to_rest_and_reports_stopped(state):
    handle_command(execute(state.robot, [0.2, 0.1, -0.1]), state)
    for _ in range(200):
        state.robot.step()
    [published] = handle_command(m.RobotCommand(command="stop"), state)
    assert published.message.status == "moving"  # still decelerating
    final = state.robot.wait_until_idle(timeout=5.0)
    assert state_message(final, state.stopped).status == "stopped"
    assert np.all(final.qd == 0.0)


def test_wire_round_trip_keeps_the_samples(state):
    planned = plan_trajectory(straight_path(state.robot, [0.0, 0.05, 0.0]), q_start=HOME_Q)
    back = trajectory_from_message(m.decode(m.encode(trajectory_message(planned)), m.Trajectory),
                                   state.robot)
    np.testing.assert_allclose(back.q, planned.q)
    np.testing.assert_allclose(back.tool, planned.tool, atol=1e-9)
    np.testing.assert_allclose(back.g, planned.g)


class Clock:
    """A clock that moves only when told."""

    def __init__(self):
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_the_realtime_robot_follows_its_clock_and_not_after_a_stall():
    clock = Clock()
    config = SimUR5Config(clock="realtime", tick_s=0.005)
    robot = SimulatedUR5(config, wall_clock=clock)
    robot.connect()             # its own thread steps it with ``clock`` (which moves only when told)
    try:
        state = RobotServiceState(robot, Keys("test"))
        clock.now += 0.1
        robot.advance()
        assert tick(state)[0].message.t == pytest.approx(0.1)
        clock.now += 3.0                       # a 3 s stall: at most max_catch_up_s is simulated
        robot.advance()
        assert tick(state)[0].message.t == pytest.approx(0.1 + config.max_catch_up_s)
        clock.now += 0.02                      # and the clock is followed again from there
        robot.advance()
        assert tick(state)[0].message.t == pytest.approx(0.12 + config.max_catch_up_s)
    finally:
        robot.disconnect()


def wall_time_until_idle(robot: SimulatedUR5, clock: Clock) -> float:
    """Wall-clock seconds (in steps of 10 ms of ``clock``) until ``robot`` is idle."""
    wall = 0.0
    while not robot.is_idle():
        clock.now += 0.01
        wall += 0.01
        robot.advance()
    return wall


def test_a_sped_up_robot_moves_its_joints_faster_than_the_clock_and_executes_in_real_time():
    """move_time_scale: a joint move (teach mode, home) and a gripper change outside a trajectory
    take 1/scale of their time on the wall clock; a trajectory keeps the wall clock's pace."""
    clock = Clock()
    robot = SimulatedUR5(SimUR5Config(clock="realtime", tick_s=0.005, move_time_scale=10), wall_clock=clock)
    reference = SimulatedUR5()                          # stepped: how long the move takes the arm
    robot.connect(), reference.connect()
    try:
        target = tuple(np.asarray(HOME_Q) + 0.2)
        for arm in (robot, reference):
            arm.send_command(MoveTo(target))
        move_s = reference.wait_until_idle(10.0).t
        assert move_s > 0.5 and wall_time_until_idle(robot, clock) == pytest.approx(move_s / 10, abs=0.011)
        np.testing.assert_allclose(robot.get_state().q, target, atol=1e-9)
        robot.send_command(SetGripper(True))
        gripper_s = robot.config.motion.gripper_time
        assert wall_time_until_idle(robot, clock) == pytest.approx(gripper_s / 10, abs=0.011)
        robot.send_command(Home())                      # the same move back
        assert wall_time_until_idle(robot, clock) == pytest.approx(move_s / 10, abs=0.011)

        command = execute(robot, [0.0, 0.05, 0.0])
        handle_command(command, RobotServiceState(robot, Keys("test")))
        duration, start = command.trajectory.duration, robot.get_state().t
        clock.now += duration / 2
        robot.advance()
        assert robot.get_state().mode == "executing"
        assert robot.get_state().t - start == pytest.approx(duration / 2, abs=0.01)
    finally:
        robot.disconnect(), reference.disconnect()


# -- the service process over a real router --------------------------------------------------------
class Collector:
    """The decoded messages of one key, in arrival order; ``wait_for(predicate)``."""

    def __init__(self, bus: Bus, key: str):
        self.items: list = []
        self._cond = threading.Condition()
        self._subscriber = bus.subscribe(key, self._add)

    def _add(self, sample: RawSample) -> None:
        with self._cond:
            self.items.append(m.decode(sample.payload))
            self._cond.notify_all()

    def wait_for(self, predicate, timeout_s: float = 10.0):
        """The first item for which ``predicate`` holds (waiting for it); fails after the timeout."""
        def first():
            return next((item for item in self.items if predicate(item)), None)
        with self._cond:
            assert self._cond.wait_for(lambda: first() is not None, timeout_s), self.items[-3:]
            return first()


@pytest.fixture
def bus(loopback_endpoint):
    """A client of a fresh router with the robot service running as its own process."""
    with open_session(BusConfig(endpoint=loopback_endpoint, mode="router")):
        config = BusConfig(endpoint=loopback_endpoint, cell="test")
        process = subprocess.Popen([sys.executable, "-m", "tplfd_services.robot", "--endpoint",
                                    loopback_endpoint, "--cell", "test", "--state-rate", "100"])
        try:
            with Bus(config) as bus:
                wait_for_services(bus, ["robot"], timeout_s=20.0)
                yield bus
        finally:
            process.terminate()
            assert process.wait(timeout=10) == 0  # SIGTERM stops it cleanly


def robot_at_home(states: Collector) -> SimulatedUR5:
    """The planner's model of the robot, after checking that the streamed state is at home."""
    robot = SimulatedUR5()
    np.testing.assert_allclose(states.wait_for(lambda s: True).q, robot.get_state().q, atol=1e-9)
    return robot


def test_service_executes_a_trajectory_to_the_path_end(bus):
    states = Collector(bus, bus.keys.robot_state())
    robot = robot_at_home(states)
    offset = [0.05, -0.03, -0.05]
    end = straight_path(robot, offset)[-1, 1:4]
    bus.publish(bus.keys.robot_command(), execute(robot, offset))
    moving = states.wait_for(lambda s: s.status == "moving")
    done = states.wait_for(lambda s: s.t > moving.t and s.status == "idle")
    assert np.linalg.norm(np.asarray(done.tool_position) - end) < 1e-3


def test_bad_commands_are_answered_on_the_error_key_and_the_service_goes_on(bus):
    errors = Collector(bus, bus.keys.error("robot"))
    states = Collector(bus, bus.keys.robot_state())
    robot = robot_at_home(states)

    bus.publish_bytes(bus.keys.robot_command(), b'{"schema": "tplfd.RobotCommand/1", "command": ',
                      "application/json")
    assert "malformed JSON" in errors.wait_for(lambda e: True).reason
    bus.publish(bus.keys.robot_command(), too_fast(robot))
    rejected = errors.wait_for(lambda e: "above its limit" in e.reason)
    assert rejected.service == "robot" and rejected.key == bus.keys.robot_command()

    bus.publish_bytes(bus.keys.robot_command(), b'{"command": "set_gripper", "gripper": 1}', "application/json")
    assert "no 'schema' field" in errors.wait_for(lambda e: "schema" in e.reason).reason
    refused_at = states.items[-1].t
    states.wait_for(lambda s: s.t > refused_at + 0.7)             # longer than the gripper takes
    assert all(s.gripper == 0.0 for s in list(states.items))      # the bare command did nothing
    bus.publish(bus.keys.robot_command(), m.RobotCommand(command="set_gripper", gripper=1.0))
    assert states.wait_for(lambda s: s.gripper == 1.0).status == "idle"


def test_stop_mid_motion_decelerates_within_the_limits(bus):
    states = Collector(bus, bus.keys.robot_state())
    robot = robot_at_home(states)
    offset = [0.2, 0.15, -0.1]
    end = straight_path(robot, offset)[-1, 1:4]
    bus.publish(bus.keys.robot_command(), execute(robot, offset))
    moving = states.wait_for(lambda s: s.status == "moving")
    states.wait_for(lambda s: s.t > moving.t + 0.3)
    bus.publish(bus.keys.robot_command(), m.RobotCommand(command="stop"))
    stopped = states.wait_for(lambda s: s.status == "stopped")
    assert np.all(np.asarray(stopped.qd) == 0.0)
    assert np.linalg.norm(np.asarray(stopped.tool_position) - end) > 0.01  # it did stop short

    stream = {s.t: s.qd for s in states.items if moving.t <= s.t <= stopped.t}  # one per instant
    t, qd = np.array(list(stream)), np.array(list(stream.values()))
    mean_acceleration = np.abs(np.diff(qd, axis=0)) / np.diff(t)[:, None]
    assert mean_acceleration.max() <= robot.limits["acceleration"].max() * (1 + 1e-6)


def test_tplfd_stop_stops_the_robot_on_robot_stop_which_takes_nothing_but_a_stop(bus, capsys):
    errors = Collector(bus, bus.keys.error("robot"))
    states = Collector(bus, bus.keys.robot_state())
    robot = robot_at_home(states)
    offset = [0.2, 0.15, -0.1]
    end = straight_path(robot, offset)[-1, 1:4]
    bus.publish(bus.keys.robot_stop(), execute(robot, offset))           # a move on the stop key
    refused = errors.wait_for(lambda e: e.key == bus.keys.robot_stop())
    assert "rejected 'execute' on robot/stop: only 'stop' is taken there" in refused.reason
    refused_at = states.items[-1].t
    states.wait_for(lambda s: s.t > refused_at + 0.3)
    assert {s.status for s in list(states.items)} == {"idle"}             # it did not move

    bus.publish(bus.keys.robot_command(), execute(robot, offset))
    moving = states.wait_for(lambda s: s.status == "moving")
    assert tplfd(["stop", "--endpoint", bus.config.endpoint, "--cell", bus.config.cell]) == 0
    assert "robot stopped" in capsys.readouterr().out
    stopped = states.wait_for(lambda s: s.t > moving.t and s.status == "stopped")
    assert np.linalg.norm(np.asarray(stopped.tool_position) - end) > 0.01  # it stopped short
