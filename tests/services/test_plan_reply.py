"""A plan request while the robot executes: the reply says the trajectory was not sent, and why;
one whose yaw the wrist cannot reach from the robot's pose is refused, nothing sent (robot, vision
and planner as real processes; the model from ``taught_session``)."""

import shutil
import time

import numpy as np
import pytest

from tplfd_services.convert import trajectory_message
from tplfd.bus import messages as m
from tplfd.bus.session import Bus
from tplfd.bus.client import publish_image
from tplfd.errors import BusError
from tplfd.model import TaskModel
from tplfd.motion import UR5Kinematics, plan_trajectory
from tplfd.reproduce_flow import reproduce, reproduce_from_poses
from tplfd.sim import simulate_scene

from service_cells import CELL, SEED, TASK, BusTap, launched_cell

KEY = f"tplfd/{CELL}"


def test_a_plan_while_the_robot_moves_is_answered_not_executed_with_the_reason(taught_session, tmp_path):
    shutil.copytree(taught_session.models, tmp_path / "models")
    camera = TaskModel.load(tmp_path / "models" / f"{TASK}.model.json").camera.to_dict()
    with launched_cell(tmp_path, services=("robot", "vision", "planner"), models=tmp_path / "models") as cell, \
            Bus(cell.bus_config) as bus:
        tap = BusTap(bus, f"{KEY}/**")
        bus.wait_for_subscribers(bus.keys.camera_image())
        scene, _, _ = simulate_scene(TASK, SEED, index=3)
        publish_image(bus, "scene-3", scene, camera)
        assert tap.wait_for(lambda _: tap.on(f"{KEY}/vision/features"))
        assert tap.wait_for(lambda _: tap.on(f"{KEY}/robot/state"))

        def plan() -> m.PlanReply:
            return bus.query(bus.keys.plan(), m.PlanRequest(task=TASK, image_id="scene-3"), m.PlanReply,
                             timeout_s=60.0)
        first = plan()
        assert first.executed and first.not_executed_reason == ""
        # where the time went: the planner's stages and vision's (features ready: no features stage)
        assert {"localise", "vision.model", "vision.locate", "reproduce", "plan", "messages"} <= set(first.stages)
        assert "vision.features" not in first.stages
        for name, (wall, cpu) in first.stages.items():
            assert 0.0 <= cpu <= wall + 0.02, (name, wall, cpu)     # one thread's CPU within its wall time
        assert first.stages["localise"][0] >= sum(first.stages[n][0] for n in first.stages if n.startswith("vision."))
        assert tap.wait_for(lambda _: m.decode(tap.on(f"{KEY}/robot/state")[-1].payload,
                                               m.RobotState).status == "moving")
        second = plan()
        assert not second.executed
        assert "the robot is moving" in second.not_executed_reason and "nothing was sent" in second.not_executed_reason
        assert len(tap.on(f"{KEY}/robot/command")) == 1          # only the first went to the robot
        assert tap.wait_for(lambda _: m.decode(tap.on(f"{KEY}/robot/state")[-1].payload,
                                               m.RobotState).status == "idle", timeout_s=60.0)
        time.sleep(0.05)   # a state or two more, at rest
        third = plan()     # at rest again: sent
        assert third.executed
        # the command (~1 MB) and the small reply travel on different keys: either may arrive first
        commands = f"{KEY}/robot/command"
        assert tap.wait_for(lambda _: len(tap.on(commands)) >= 2, timeout_s=10.0)
        time.sleep(0.2)
        assert len(tap.on(commands)) == 2          # the refused second plan sent nothing
        tap.close()



def test_a_yaw_the_wrist_cannot_reach_from_the_robots_pose_is_refused_and_nothing_is_sent(taught_session, tmp_path):
    """Issue 11's bad input: the robot's last joint wound to within 0.02 rad of its +-2 pi limit,
    the way the path turns it; the path's wrist turn that plans from home is past the limit from
    there: the planner answers why and sends the robot nothing."""
    shutil.copytree(taught_session.models, tmp_path / "models")
    model = TaskModel.load(tmp_path / "models" / f"{TASK}.model.json")
    assert model.yaw is not None
    kinematics = UR5Kinematics()
    with launched_cell(tmp_path, services=("robot", "vision", "planner"), models=tmp_path / "models") as cell, \
            Bus(cell.bus_config) as bus:
        tap = BusTap(bus, f"{KEY}/**")
        bus.wait_for_subscribers(bus.keys.camera_image())
        scene, _, _ = simulate_scene(TASK, SEED, index=1)
        publish_image(bus, "scene-1", scene, model.camera.to_dict())
        assert tap.wait_for(lambda _: tap.on(f"{KEY}/vision/features") and tap.on(f"{KEY}/robot/state"))

        def robot() -> m.RobotState:
            return m.decode(tap.on(f"{KEY}/robot/state")[-1].payload, m.RobotState)
        q_home = np.asarray(robot().q)
        point, rotation = kinematics.fk(q_home)
        _, located = reproduce(model, scene, camera=model.camera)         # the planner's steps, here
        path = reproduce_from_poses(model, located, start=[*point, kinematics.yaw_of(rotation)])
        wrist = plan_trajectory(path, q_start=q_home, kinematics=kinematics).q[:, 5] - q_home[5]
        side = 1.0 if wrist.max() > -wrist.min() else -1.0
        assert max(wrist.max(), -wrist.min()) > 0.05                        # it turns the wrist that way
        wound = side * (2 * np.pi - 0.02)
        u = np.linspace(0.0, 1.0, 41)[:, None]                             # the tool turns on the spot
        spin = np.column_stack([u, np.repeat(point[None], 41, 0), 0 * u,
                                kinematics.yaw_of(rotation) - (wound - q_home[5]) * u * u * (3 - 2 * u)])
        wind = plan_trajectory(spin, q_start=q_home, kinematics=kinematics)
        assert abs(wind.q[-1, 5] - wound) < 1e-3
        bus.publish(bus.keys.robot_command(), m.RobotCommand(command="execute", trajectory=trajectory_message(wind)))
        assert tap.wait_for(lambda _: robot().status == "idle" and abs(robot().q[5] - wound) < 1e-3, timeout_s=60.0)
        commands = len(tap.on(f"{KEY}/robot/command"))
        with pytest.raises(BusError, match=r"path row \d+: .*wrist_3_joint would be"):
            bus.query(bus.keys.plan(), m.PlanRequest(task=TASK, image_id="scene-1"), m.PlanReply, timeout_s=60.0)
        time.sleep(0.2)
        assert len(tap.on(f"{KEY}/robot/command")) == commands             # nothing sent to the robot
        assert not tap.on(f"{KEY}/planner/trajectory")
        tap.close()
