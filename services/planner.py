"""The planner service: a new scene -> TP-GMR path -> cut-in -> IK + Ruckig -> the robot moves.

    python -m tplfd_services.planner --models models/

Holds the models published on ``learner/model/<task>`` (and those in ``--models`` at start) and the
robot's last state (``robot/state``). Answers ``planner/plan`` (PlanRequest: task, image id, optional
start point): asks the vision service to localise the model's frames in the image
(``vision/localise``: the model in full the first time, then named by its digest), reproduces the path by TP-GMR (eqs. 17-24), cuts it in from the robot's tool
point (section 3.8), plans the jerk-limited joint trajectory from the robot's joints, publishes
``planner/path`` (Path) and ``planner/trajectory`` (Trajectory, with the plan's id), and sends
``robot/command`` execute unless the robot is not at rest (moving, teaching, fault) or
``--no-execute``: the PlanReply says whether it was sent (``executed``) and why not, and names the
trajectory by its ``plan_id`` (it is not inside the reply: ~1 MB of JSON, encoded once).
A path the UR5 cannot follow or that leaves the cell's workspace is answered on the error key
(naming the row and the reason) and nothing is sent to the robot.
"""

from __future__ import annotations

import argparse
import dataclasses
import threading
import pathlib
import uuid

import numpy as np

from tplfd.bus import messages
from tplfd.bus.service import Answer, Publication, Service, run_service, stop_on_signals
from tplfd.bus.session import Bus, BusConfig
from tplfd.bus.stages import Stages
from tplfd.errors import BusError, InputError, UnknownModelError
from tplfd.hw.cell import load_workspace
from tplfd.hw.safety import check_path_in_workspace
from tplfd.hw.workspace import Workspace
from tplfd.motion import HOME_Q, MotionConfig, UR5Kinematics, plan_trajectory
from tplfd.model import TaskModel, saved_models
from tplfd.reproduce_flow import reproduce_from_poses
from tplfd_services.convert import located_of, path_message, trajectory_message


@dataclasses.dataclass
class PlannerState:
    """Models by task (and each as the JSON dict vision's LocaliseRequest carries and its digest,
    made once when the model arrives, not per plan), the digests of the models vision was sent
    (then named by digest alone), the robot's last state, the motion settings, the cell's
    workspace."""

    motion: MotionConfig
    models: dict[str, TaskModel] = dataclasses.field(default_factory=dict)
    wire_models: dict[str, dict] = dataclasses.field(default_factory=dict)
    digests: dict[str, str] = dataclasses.field(default_factory=dict)
    vision_holds: set[str] = dataclasses.field(default_factory=set)
    robot: messages.RobotState | None = None
    execute: bool = True
    kinematics: UR5Kinematics | None = None
    workspace: Workspace = dataclasses.field(default_factory=Workspace)


def on_model(message: messages.Model, state: PlannerState) -> None:
    add_model(state, message.task, TaskModel.from_dict(message.model, f"model of {message.task!r}"), message.model)


def add_model(state: PlannerState, task: str, model: TaskModel, wire: dict) -> None:
    """Hold ``model`` for ``task``, with its dict ``wire`` (``model.to_dict()``) and its digest."""
    state.models[task], state.wire_models[task] = model, wire
    state.digests[task] = messages.model_digest(wire)


def ask_vision(task: str, image_id: str, state: PlannerState, bus: Bus, timeout_s: float) -> messages.LocaliseReply:
    """Vision's localisation of ``task``'s model in image ``image_id``: the model named by its
    digest once vision was sent it, in full the first time and whenever vision says it does not
    hold it (restarted, or the model dropped: UnknownModelError)."""
    digest = state.digests[task]
    if digest in state.vision_holds:
        try:
            return bus.query(bus.keys.localise(), messages.LocaliseRequest(image_id=image_id, model_digest=digest),
                             messages.LocaliseReply, timeout_s=timeout_s)
        except BusError as error:
            if UnknownModelError.__name__ not in str(error):
                raise
            state.vision_holds.discard(digest)
    reply = bus.query(bus.keys.localise(),
                      messages.LocaliseRequest(image_id=image_id, models=state.wire_models[task], model_digest=digest),
                      messages.LocaliseReply, timeout_s=timeout_s)
    state.vision_holds.add(digest)
    return reply


def on_robot_state(message: messages.RobotState, state: PlannerState) -> None:
    state.robot = message


def on_plan(request: messages.PlanRequest, state: PlannerState, bus: Bus, timeout_s: float) -> Answer:
    """Plan ``request.task`` for image ``request.image_id`` and, by default, execute it. The reply
    says where the time went (``stages``: localise, vision's own as vision.*, reproduce, plan,
    messages)."""
    model = state.models.get(request.task)
    if model is None:
        raise InputError(f"unknown task {request.task!r}: no model received (known: {sorted(state.models) or 'none'});"
                         " train it first")
    if state.robot is None:
        raise InputError("no robot state received on robot/state: is the robot service running?")
    stages = Stages()
    with stages("localise"):
        reply = ask_vision(request.task, request.image_id, state, bus, timeout_s)
    stages.add(reply.stages, "vision.")
    located = located_of(model, reply.frames)
    if state.kinematics is None:
        warm_up(state)
    with stages("reproduce"):
        start = state.robot.tool_position if request.start is None else request.start
        if model.yaw is not None and request.start is None:     # the cut-in turns from the robot's yaw
            start = [*start, state.kinematics.yaw_of(state.kinematics.fk(state.robot.q)[1])]
        path = reproduce_from_poses(model, located, start=np.asarray(start, float))
        check_path_in_workspace(path[:, 1:4], state.workspace, what=f"the path of {request.task!r}")
    with stages("plan"):
        trajectory = plan_trajectory(path, state.motion, q_start=np.asarray(state.robot.q, float),
                                     kinematics=state.kinematics)
    plan_id = uuid.uuid4().hex
    with stages("messages"):    # the trajectory encoded once, for planner/trajectory and the robot
        path_msg = path_message(request.task, path)
        trajectory_json = messages.encode(trajectory_message(trajectory, plan_id))
    keys = bus.keys
    publish = [Publication(keys.planner_path(), path_msg),
               Publication(keys.planner_trajectory(), trajectory_json, messages.encoding_of(messages.Trajectory))]
    not_executed = why_not_execute(state)
    if not not_executed:
        publish.append(Publication(keys.robot_command(), messages.execute_command(trajectory_json),
                                   messages.encoding_of(messages.RobotCommand)))
    return Answer(messages.PlanReply(task=request.task, image_id=request.image_id, path=path_msg,
                                     plan_id=plan_id, duration=float(trajectory.duration), frames=reply.frames,
                                     executed=not not_executed, not_executed_reason=not_executed,
                                     stages=stages.as_dict()),
                  publish=publish)


def why_not_execute(state: PlannerState) -> str:
    """Why the planned trajectory is not sent to the robot ("" if it is): the planner plans only,
    or the robot's last state is not at rest (it would refuse a new trajectory)."""
    if not state.execute:
        return "the planner plans only (--no-execute)"
    if state.robot.status not in ("idle", "stopped"):
        return (f"the robot is {state.robot.status} (robot/state at t = {state.robot.t:.3f} s): "
                "nothing was sent; plan again once it is idle")
    return ""


def warm_up(state: PlannerState) -> None:
    """Build the UR5 model and plan a 2 cm move once, so that the first request pays for neither."""
    state.kinematics = UR5Kinematics.from_config(state.motion)
    start, _ = state.kinematics.fk(HOME_Q)
    line = start + np.linspace(0.0, 0.02, 5)[:, None] * [1.0, 0.0, 0.0]
    plan_trajectory(np.column_stack([np.arange(5.0), line, np.zeros(5)]), state.motion,
                    kinematics=state.kinematics)


def main(bus_config: BusConfig, models_dir: pathlib.Path, motion: MotionConfig, execute: bool = True,
         localise_timeout_s: float = 30.0, workspace: Workspace | None = None) -> None:
    """Serve the planner (models in; ``planner/plan``) until SIGINT / SIGTERM.

    Parameters
    ----------
    bus_config : BusConfig
        Where the bus is (endpoint, mode, cell).
    models_dir : pathlib.Path
        The saved models loaded at start (newer ones come on ``learner/model/<task>``).
    motion : MotionConfig
        The limits, tool and rate of the trajectories planned.
    execute : bool
        Send the trajectory to the robot (``robot/command``) when a plan asks it.
    localise_timeout_s : float
        s to wait for vision's answer to ``vision/localise``.
    workspace : Workspace or None
        The cell's workspace the paths are checked against; None: ``Workspace()``.
    """
    stop = threading.Event()
    stop_on_signals(stop)
    state = PlannerState(motion, execute=execute, workspace=workspace or Workspace())
    for _, model in saved_models(models_dir):
        add_model(state, model.task, model, model.to_dict())
    warm_up(state)
    with Service("planner", bus_config, state) as service:
        keys = service.keys
        service.on_message(keys.learner_models(), messages.Model, on_model)
        service.on_message(keys.robot_state(), messages.RobotState, on_robot_state)
        service.on_query(keys.plan(), messages.PlanRequest,
                         lambda r, s: on_plan(r, s, service.bus, localise_timeout_s))
        service.run_forever(stop)


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--models", type=pathlib.Path, default=pathlib.Path("models"),
                        help="folder of trained models loaded at start (default ./models)")
    parser.add_argument("--no-execute", action="store_true", help="plan only; send nothing to the robot")
    parser.add_argument("--cell-config", metavar="CELL.toml",
                        help="the cell file whose [workspace] paths must stay in (default: the "
                             "simulated cell's)")


def _serve(config: BusConfig, args: argparse.Namespace) -> None:
    main(config, args.models, MotionConfig(), execute=not args.no_execute,
         workspace=load_workspace(args.cell_config))


if __name__ == "__main__":
    run_service("planner", __doc__, _serve, _arguments)
