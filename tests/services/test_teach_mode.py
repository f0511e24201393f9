"""Teach mode of the robot service (section 3.2): its pure handler on a simulated UR5, the demo's
way points of a demonstrator path, then the real robot process over a real router on loopback
(a taught demonstration published, bad teach commands answered on the error key)."""

import contextlib
import subprocess
import sys
import threading

import numpy as np
import pytest

from tplfd.bus import messages as m
from tplfd.bus.keys import Keys
from tplfd.bus.service import Later
from tplfd.bus.session import Bus, BusConfig, open_session, wait_for_services
from tplfd.bus.client import pace_speed, teach_demonstration, teach_waypoints
from tplfd.errors import BusError, InputError, TrajectoryError
from tplfd.sim import simulate_demos
from tplfd.sim.robot import SimulatedUR5
from tplfd_services.robot import RobotServiceState, handle_command, handle_teach

from test_robot_service import Collector

# way points (x, y, z, g): above a part, down, grasp (the same point closed), up, over, release
WAYPOINTS = np.array([[0.40, 0.00, 0.28, 0], [0.50, 0.10, 0.10, 0], [0.50, 0.10, 0.02, 0],
                      [0.50, 0.10, 0.02, 1], [0.45, -0.10, 0.10, 1], [0.45, -0.10, 0.10, 0]])
IMAGE = m.CameraImage(image_id="scene-7", width=960, height=720, encoding="image/png", stamp=0.0,
                      camera={"image_to_table": [[0.0, -1e-3, 0.75], [-1e-3, 0.0, 0.35], [0, 0, 1]],
                              "table_z": 0.0})
UNREACHABLE = [2.0, 0.0, 0.2]   # 2 m from the base: beyond the UR5's reach and the workspace


@pytest.fixture
def state() -> RobotServiceState:
    robot = SimulatedUR5()
    robot.connect()
    return RobotServiceState(robot, Keys("test"))


def teach(state: RobotServiceState, command: str, **fields):
    """The handler's answer; a move's (Later) once the stepped robot has done it."""
    answer = handle_teach(m.decode(m.encode(m.TeachCommand(command=command, **fields)), m.TeachCommand), state)
    if isinstance(answer, Later):
        assert command in ("move_to", "jog", "set_gripper") and not answer.done(state)
        state.robot.wait_until_idle(timeout=60.0)
        assert answer.done(state)
        answer = answer.answer(state)
    return answer


def begin(state: RobotServiceState, index: int = 3):
    return teach(state, "begin", task="pick_place", index=index, image_id=IMAGE.image_id, camera=IMAGE.camera)


def rows_of_waypoints(path: np.ndarray, waypoints: np.ndarray, speed: float, pause: float) -> np.ndarray:
    """Rows of ``path`` (T, 5) at the times of the way points (K, 4): the tool moves at ``speed``
    between them, ``pause`` s at least (Teacher.path)."""
    gaps = np.maximum(np.linalg.norm(np.diff(waypoints[:, :3], axis=0), axis=1) / speed, pause)
    rows = np.searchsorted(path[:, 0], np.r_[0.0, np.cumsum(gaps)] - 1e-9)
    np.testing.assert_allclose(path[rows, 0], np.r_[0.0, np.cumsum(gaps)], atol=1e-9)
    return rows


# -- the pure handler, no bus -----------------------------------------------------------------------
def test_a_taught_demonstration_passes_through_the_saved_waypoints_with_the_gripper_changes(state):
    assert begin(state).publish[-1].message.status == "teaching"
    closed = False
    for *point, g in WAYPOINTS:
        teach(state, "move_to", point=point)
        if bool(g) != closed:
            teach(state, "set_gripper", gripper=float(g))
            closed = bool(g)
        saved = teach(state, "save").reply
        np.testing.assert_allclose(saved.tool_position, point, atol=1e-6)   # the IK put it there
    answer = teach(state, "end", speed=0.1, rate=50.0, pause=0.5)
    demo, status = answer.publish
    assert demo.key == "tplfd/test/demo/pick_place/3" == answer.reply.demo_key
    assert (demo.message.index, demo.message.image_id, demo.message.camera) == (3, "scene-7", IMAGE.camera)
    path = np.asarray(demo.message.path)
    assert answer.reply.samples == len(path) and answer.reply.waypoints == len(WAYPOINTS)
    rows = rows_of_waypoints(path, WAYPOINTS, speed=0.1, pause=0.5)
    np.testing.assert_allclose(path[rows, 1:4], WAYPOINTS[:, :3], atol=1e-6)
    # g switches exactly at the way points saved with the new state (rows 3: closed, 5: opened)
    assert list(np.flatnonzero(np.diff(path[:, 4])) + 1) == [rows[3], rows[5]]
    assert np.all(np.diff(path[:, 0]) > 0)
    assert status.message.status == "idle" and state.teaching is None


def test_jog_moves_the_joints_and_the_saved_point_is_the_tool_point_there(state):
    begin(state)
    q0 = state.robot.get_state().q
    reply = teach(state, "jog", dq=[0.1, 0.0, 0.0, 0.0, 0.0, 0.0]).reply
    np.testing.assert_allclose(state.robot.get_state().q, q0 + [0.1, 0, 0, 0, 0, 0], atol=1e-6)
    # joint 1 turns about the base's z axis: the tool keeps its height and distance from the axis
    before = state.robot.kinematics.fk(q0)[0]
    assert reply.tool_position[2] == pytest.approx(before[2], abs=1e-9)
    assert np.hypot(*reply.tool_position[:2]) == pytest.approx(np.hypot(*before[:2]), abs=1e-9)


def test_teach_commands_without_begin_are_refused(state):
    for command in ("save", "end", "cancel"):
        with pytest.raises(InputError, match=f"teach command '{command}' without a demonstration"):
            teach(state, command)


def test_end_with_fewer_than_two_waypoints_is_refused_and_the_demonstration_stays_open(state):
    begin(state)
    teach(state, "save")
    with pytest.raises(InputError, match="at least 2 saved waypoints, got 1"):
        teach(state, "end")
    assert state.teaching is not None
    teach(state, "move_to", point=[0.45, 0.05, 0.2])
    teach(state, "save")
    assert teach(state, "end").reply.samples > 2


def test_an_unreachable_point_is_refused_the_arm_stays_and_teaching_goes_on(state):
    begin(state)
    where = state.robot.get_state().tool_position
    with pytest.raises(TrajectoryError, match="x outside the workspace"):
        teach(state, "move_to", point=UNREACHABLE)
    np.testing.assert_allclose(state.robot.get_state().tool_position, where)
    assert teach(state, "save").reply.waypoints == 1


def test_a_point_below_the_table_is_refused_and_no_demonstration_goes_there(state):
    begin(state)
    teach(state, "save")
    where = state.robot.get_state().tool_position
    with pytest.raises(TrajectoryError, match=r"move_to \[0.45, 0.0, -0.3\]: the point is 302.0 mm below the table"):
        teach(state, "move_to", point=[0.45, 0.0, -0.3])
    np.testing.assert_allclose(state.robot.get_state().tool_position, where)
    with pytest.raises(TrajectoryError, match=r"at \d+ % of it the tool point .* below the table"):
        teach(state, "jog", dq=[0.0, 0.6, 0.0, 0.0, 0.0, 0.0])   # the shoulder down: the tool into the table
    teach(state, "move_to", point=[0.45, 0.0, 0.01])
    teach(state, "save")
    path = np.asarray(teach(state, "end").publish[0].message.path)
    assert path[:, 3].min() >= state.robot.config.workspace.floor


def test_in_freedrive_way_points_are_saved_where_the_hand_left_the_arm_and_moves_wait_for_hold(state):
    begin(state)
    assert teach(state, "freedrive").publish[-1].message.status == "teaching"
    assert state.robot.get_state().mode == "freedrive"
    where = state.robot.get_state().tool_position        # in the simulator no hand moves it
    with pytest.raises(TrajectoryError, match="the arm is in freedrive .* send 'hold' first"):
        teach(state, "move_to", point=[0.45, 0.05, 0.2])
    with pytest.raises(InputError, match="teach mode"):
        handle_command(m.RobotCommand(command="home"), state)
    np.testing.assert_allclose(teach(state, "save").reply.tool_position, where)
    teach(state, "set_gripper", gripper=1.0)               # the gripper works in freedrive
    teach(state, "hold")
    teach(state, "move_to", point=[0.45, 0.05, 0.2])
    teach(state, "save")
    teach(state, "freedrive")
    path = np.asarray(teach(state, "end").publish[0].message.path)
    np.testing.assert_allclose(path[0, 1:4], where, atol=1e-9)
    assert state.robot.get_state().mode == "idle" and state.teaching is None   # held again at the end


def test_a_jog_beyond_the_joint_limits_is_refused_and_the_arm_stays(state):
    begin(state)
    q = state.robot.get_state().q
    with pytest.raises(TrajectoryError, match="joint 3 .* is outside"):
        teach(state, "jog", dq=[0.0, 0.0, 2.0, 0.0, 0.0, 0.0])   # the elbow beyond pi
    np.testing.assert_array_equal(state.robot.get_state().q, q)


def test_a_second_begin_and_robot_commands_are_refused_while_teaching(state):
    begin(state)
    with pytest.raises(InputError, match="already teaching demonstration 3 of 'pick_place'"):
        begin(state, index=4)
    with pytest.raises(InputError, match="teach mode"):
        handle_command(m.RobotCommand(command="home"), state)
    teach(state, "cancel")
    assert handle_command(m.RobotCommand(command="set_gripper", gripper=1.0), state)[0].message.status == "idle"


@pytest.mark.parametrize("fields, problem", [
    ({"command": "begin", "task": "pick_place"}, r"'begin' takes \['image_id', 'index', 'task'\]"),
    ({"command": "save", "point": [0.4, 0.0, 0.2]}, r"'save' takes no fields, got \['point'\]"),
    ({"command": "move_to", "point": [0.4, 0.0]}, r"TeachCommand.point must have shape \(3,\)"),
    ({"command": "jog", "dq": [0.1] * 5}, r"TeachCommand.dq must have shape \(6,\)"),
])
def test_malformed_teach_commands_are_named(fields, problem):
    with pytest.raises(InputError, match=problem):
        m.TeachCommand(**fields)


# -- the demo's way points of a demonstration ----------------------------------------------------------
def test_waypoints_of_a_demonstration_keep_its_pace_and_its_gripper_changes():
    _, _, [path], _ = simulate_demos("pick_place", n_demos=1, seed=0)
    waypoints = teach_waypoints(path, period=0.2)
    changes = np.flatnonzero(np.diff(path[:, 4])) + 1
    # every 0.2 s of the path (20 Hz: every 4th sample), the end, and both sides of each change
    expected = np.unique(np.r_[np.arange(0, len(path), 4), changes - 1, changes, len(path) - 1])
    assert path.shape[1] == 6                  # the demonstrator records the tool's yaw: the way points keep it
    np.testing.assert_array_equal(waypoints, np.column_stack([path[expected, 1:4], path[expected, 4],
                                                              path[expected, 5]]))
    for change in changes:   # saved twice at rest: with the old gripper state, then the new
        before, after = np.searchsorted(expected, [change - 1, change])
        np.testing.assert_array_equal(waypoints[before, :3], waypoints[after, :3])
        assert waypoints[before, 3] != waypoints[after, 3]
    assert pace_speed(waypoints, 0.2) * 0.2 >= 2 * np.linalg.norm(np.diff(waypoints[:, :3], axis=0), axis=1).max()


def test_waypoints_refuse_a_bad_path_or_period():
    with pytest.raises(InputError, match=r"path must have shape \(T, 5\)"):
        teach_waypoints(np.zeros((4, 3)))
    with pytest.raises(InputError, match="period must be"):
        teach_waypoints(np.zeros((4, 5)), period=0.0)


# -- the robot process over a real router -------------------------------------------------------------
@contextlib.contextmanager
def service_processes(endpoint: str, *modules: str):
    """A router on ``endpoint`` and each service module as its own process (cell ``test``); a Bus
    client once their liveliness tokens are up; every process stopped cleanly (SIGTERM) at the end."""
    with open_session(BusConfig(endpoint=endpoint, mode="router")):
        processes = [subprocess.Popen([sys.executable, "-m", f"tplfd_services.{module}",
                                       "--endpoint", endpoint, "--cell", "test"]) for module in modules]
        try:
            with Bus(BusConfig(endpoint=endpoint, cell="test")) as bus:
                wait_for_services(bus, modules, timeout_s=30.0)
                yield bus
        finally:
            for process in processes:
                process.terminate()
            assert [process.wait(timeout=10) for process in processes] == [0] * len(processes)


@pytest.fixture
def robot_bus(loopback_endpoint):
    with service_processes(loopback_endpoint, "robot") as bus:
        yield bus


def test_the_robot_service_publishes_the_taught_demonstration(robot_bus):
    bus = robot_bus
    demos = Collector(bus, bus.keys.demos("pick_place"))
    states = Collector(bus, bus.keys.robot_state())
    end = teach_demonstration(bus, "pick_place", 2, IMAGE, WAYPOINTS, timeout_s=20.0, period=0.5)
    demo = demos.wait_for(lambda d: True)
    assert end.demo_key == bus.keys.demo("pick_place", 2) and demo.image_id == IMAGE.image_id
    path = np.asarray(demo.path)
    rows = rows_of_waypoints(path, WAYPOINTS, speed=pace_speed(WAYPOINTS, 0.5), pause=0.5)
    np.testing.assert_allclose(path[rows, 1:4], WAYPOINTS[:, :3], atol=1e-6)
    assert list(np.flatnonzero(np.diff(path[:, 4])) + 1) == [rows[3], rows[5]]
    assert states.wait_for(lambda s: s.status == "teaching")
    assert states.wait_for(lambda s: s.status == "idle" and s.t >= path[-1, 0])


def test_bad_teach_commands_are_answered_on_the_error_key_and_the_robot_goes_on(robot_bus):
    bus = robot_bus
    errors = Collector(bus, bus.keys.error("robot"))

    def send(command: str, **fields) -> m.TeachReply:
        return bus.query(bus.keys.robot_teach(), m.TeachCommand(command=command, **fields),
                         m.TeachReply, timeout_s=20.0)

    with pytest.raises(BusError, match="without a demonstration"):
        send("end")
    send("begin", task="pick_place", index=0, image_id="scene-0")
    with pytest.raises(BusError, match="outside the workspace"):
        send("move_to", point=UNREACHABLE)
    send("save")
    with pytest.raises(BusError, match="at least 2 saved waypoints, got 1"):
        send("end")
    reasons = [errors.wait_for(lambda e, text=text: text in e.reason).key for text in
               ("without a demonstration", "outside the workspace", "at least 2 saved waypoints")]
    assert reasons == [bus.keys.robot_teach()] * 3
    send("move_to", point=[0.45, 0.05, 0.2])
    assert send("save").waypoints == 2 and send("end").demo_key == bus.keys.demo("pick_place", 0)


def test_robot_state_flows_during_a_teach_move_and_a_stop_cuts_it_short(robot_bus):
    bus = robot_bus
    states = Collector(bus, bus.keys.robot_state())

    def send(command: str, **fields) -> m.TeachReply:
        return bus.query(bus.keys.robot_teach(), m.TeachCommand(command=command, **fields),
                         m.TeachReply, timeout_s=20.0)

    start = np.asarray(send("begin", task="pick_place", index=0, image_id="scene-0").tool_position)
    target = np.array([0.6, -0.25, 0.05])
    reply = send("move_to", point=target)             # answered once the arm is there
    np.testing.assert_allclose(reply.tool_position, target, atol=1e-6)
    during = [s for s in list(states.items)
              if min(np.linalg.norm(np.asarray(s.tool_position) - p) for p in (start, target)) > 0.01]
    assert len(during) >= 10 and {s.status for s in during} == {"teaching"}   # states on the way
    times = np.array([s.t for s in during])
    assert np.all(np.diff(times) >= 0) and times[-1] - times[0] > 0.2     # the robot's clock ran

    answered: list = []
    before = {id(s) for s in list(states.items)}
    mover = threading.Thread(target=lambda: answered.append(send("move_to", point=start)))
    mover.start()
    far = np.linalg.norm(start - target)
    states.wait_for(lambda s: id(s) not in before
                    and np.linalg.norm(np.asarray(s.tool_position) - target) > 0.2 * far)
    bus.publish(bus.keys.robot_command(), m.RobotCommand(command="stop"))
    mover.join(timeout=20.0)
    stopped_at = np.asarray(answered[0].tool_position)
    # stopped on the way (a braking distance after the stop came in), short of the move's end
    assert np.linalg.norm(stopped_at - target) > 0.2 * far and np.linalg.norm(stopped_at - start) > 0.005
    assert send("save").waypoints == 1                                    # teaching goes on
