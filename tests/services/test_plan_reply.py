"""A plan request while the robot executes: the reply says the trajectory was not sent, and why
(robot, vision and planner as real processes; the model from ``taught_session``)."""

import shutil
import time

from tplfd.bus import messages as m
from tplfd.bus.session import Bus
from tplfd.bus.client import publish_image
from tplfd.model import TaskModel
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
        assert third.executed and len(tap.on(f"{KEY}/robot/command")) == 2
        tap.close()
