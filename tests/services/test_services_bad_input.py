"""Bad input on the bus and killed services, on a whole cell of real processes (the model comes
from ``taught_session``'s models folder; the planner plans without executing).

Each bad input is answered by an Error on the service's error key naming the problem, the service
goes on (same process) and answers valid requests after it, and the recorder records it all. A
service killed with SIGKILL is restarted by the Launcher and the pipeline goes on.
"""

import dataclasses
import json
import hashlib
import os
import shutil
import signal
import struct
import time
import zlib

import cv2

import numpy as np
import pytest

from tplfd import limits
from tplfd.bus import messages as m
from tplfd.bus.session import Bus
from tplfd.bus.client import plan as plan_over_bus, publish_image
from tplfd.tools.simulated_cell import teach_over_bus
from tplfd.errors import BusError
from tplfd.model import TaskModel
from tplfd.record.reader import read_samples
from tplfd.sim import simulate_scene

from service_cells import (CELL, N_DEMOS, SEED, TASK, TEACH_CONFIG, BusTap, RunningCell,
                           launched_cell)

KEY = f"tplfd/{CELL}"


@dataclasses.dataclass
class LiveCell:
    cell: RunningCell
    bus: Bus
    tap: BusTap            # everything in the cell
    camera: dict           # the model's camera, for the scene images

    def show_scene(self, image_id: str, index: int) -> None:
        """Publish new scene ``index`` as image ``image_id``; wait until vision has its features."""
        scene, _, _ = simulate_scene(TASK, SEED, index=index)
        publish_image(self.bus, image_id, scene, self.camera)
        assert self.tap.wait_for(lambda _: any(m.decode(s.payload, m.ImageFeatures).image_id == image_id
                                               for s in self.tap.on(f"{KEY}/vision/features")))

    def plan(self, image_id: str) -> tuple[m.PlanReply, m.Trajectory]:
        """Plan the scene of ``image_id`` (the reply and its trajectory); a just-restarted planner
        may have no robot state yet: ask again then (that answer comes at once, before the first
        state at 100 Hz)."""
        deadline = time.monotonic() + 10.0
        while True:
            try:
                return plan_over_bus(self.bus, m.PlanRequest(task=TASK, image_id=image_id), timeout_s=60.0)
            except BusError as error:
                if "no robot state" not in str(error) or time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def error_of(self, service: str, key: str, since: int = 0) -> m.Error:
        """The first Error ``service`` published about input on ``key`` after its first ``since``
        errors on that key (waits for it)."""
        assert self.tap.wait_for(lambda _: len(self.errors(service, key)) > since, timeout_s=20.0), \
            f"no error from {service} on {key}"
        return self.errors(service, key)[since]

    def errors(self, service: str, key: str) -> list[m.Error]:
        """The Errors ``service`` published about input on ``key`` so far."""
        return [e for e in (m.decode(s.payload, m.Error) for s in self.tap.on(f"{KEY}/{service}/error"))
                if e.key == key]


@pytest.fixture(scope="module")
def live(taught_session, tmp_path_factory):
    folder = tmp_path_factory.mktemp("live")
    shutil.copytree(taught_session.models, folder / "models")
    camera = TaskModel.load(folder / "models" / f"{TASK}.model.json").camera.to_dict()
    with launched_cell(folder, models=folder / "models", options={"planner": {"no-execute": True}}) as cell, \
            Bus(cell.bus_config) as bus:
        tap = BusTap(bus, cell.bus_config.keys.everything())
        bus.wait_for_subscribers(bus.keys.camera_image())
        yield LiveCell(cell, bus, tap, camera)
        tap.close()


# -- bad input: (what is sent, the service that must answer, on which key, what the reason says) ----
def demo_payload(index: int) -> bytes:
    """The JSON of a well-formed Demonstration of ``index`` (a 2-sample path)."""
    return m.encode(m.Demonstration(task=TASK, index=index, image_id="none", path=[[0, 0.4, 0, 0.2, 0]] * 2,
                                    camera={"image_to_table": np.eye(3).tolist(), "table_z": 0.0}))


def send_malformed_demo(bus: Bus) -> None:
    bus.publish_bytes(bus.keys.demo(TASK, 7), b'{"schema": "tplfd.Demonstration/1", "task": "pick', "application/json")


def send_wrong_version_demo(bus: Bus) -> None:
    payload = demo_payload(8).replace(b"tplfd.Demonstration/1", b"tplfd.Demonstration/2")
    bus.publish_bytes(bus.keys.demo(TASK, 8), payload, "application/json;tplfd.Demonstration/2")


def send_garbage_image(bus: Bus) -> None:
    meta = m.CameraImage(image_id="garbage", width=640, height=480, encoding="image/png", stamp=time.time())
    bus.publish_bytes(bus.keys.camera_image(), b"these bytes are no PNG", "image/png", meta)


def send_image_decoding_to_20000x20000(bus: Bus) -> None:
    """A 16x16 PNG whose header says 20000x20000 (1.2 GB decoded)."""
    png = bytearray(cv2.imencode(".png", np.zeros((16, 16, 3), np.uint8))[1].tobytes())
    png[16:24] = struct.pack(">II", 20000, 20000)                      # the IHDR's size
    png[29:33] = struct.pack(">I", zlib.crc32(bytes(png[12:29])))      # and its CRC
    meta = m.CameraImage(image_id="huge", width=640, height=480, encoding="image/png", stamp=time.time())
    bus.publish_bytes(bus.keys.camera_image(), bytes(png), "image/png", meta)


def send_trajectory_over_the_points_limit(bus: Bus) -> None:
    n, row = limits.MAX_TRAJECTORY_POINTS + 1, "[0,0,0,0,0,0]"
    payload = ('{"schema":"tplfd.RobotCommand/1","command":"execute","trajectory":{"t":['
               + ",".join(["0"] * n) + '],"q":[' + ",".join([row] * n) + '],"qd":['
               + ",".join([row] * n) + '],"g":[' + ",".join(["0"] * n) + '],"duration":1.0}}')
    bus.publish_bytes(bus.keys.robot_command(), payload.encode(), "application/json")


def ask_teach_end_at(**fields):
    def ask(bus: Bus) -> None:
        payload = json.dumps({"schema": "tplfd.TeachCommand/1", "command": "end", **fields}).encode()
        raw_query(bus, bus.keys.robot_teach(), payload)
    return ask


def ask_train_over_the_byte_limit(bus: Bus) -> None:
    padding = " " * limits.MAX_SMALL_MESSAGE_BYTES
    raw_query(bus, bus.keys.train(), f'{{"schema": "tplfd.TrainRequest/1", "task": "x"{padding}}}'.encode())


def raw_query(bus: Bus, key: str, payload: bytes) -> None:
    """Query ``key`` with raw bytes; BusError with the service's reason if it answers an error."""
    for reply in bus.session.get(key, payload=payload, timeout=30.0):
        if reply.ok is None:
            raise BusError(m.decode(reply.err.payload.to_bytes(), m.Error).reason)


def send_robot_command_of_another_type(bus: Bus) -> None:
    bus.publish(bus.keys.robot_command(), m.Path(task=TASK, points=[[0, 0.4, 0, 0.2, 0]] * 2))


def ask_plan_for_unknown_task(bus: Bus) -> None:
    bus.query(bus.keys.plan(), m.PlanRequest(task="no_such_task", image_id="any"), m.PlanReply)


def ask_train_without_demos(bus: Bus) -> None:
    bus.query(bus.keys.train(), m.TrainRequest(task="never_shown"), m.TrainReply)


BAD_INPUTS = {
    "malformed JSON": (send_malformed_demo, "learner", f"demo/{TASK}/7", "InputError: malformed JSON"),
    "wrong schema version": (send_wrong_version_demo, "learner", f"demo/{TASK}/8",
                             "'tplfd.Demonstration/2' has version 2, this tplfd reads 'tplfd.Demonstration/1'"),
    "image that does not decode": (send_garbage_image, "vision", "camera/image",
                                   "image garbage: not a PNG, JPEG, BMP or WebP image"),
    "image decoding to 20000x20000": (send_image_decoding_to_20000x20000, "vision", "camera/image",
                                      "image huge: an image of 20000x20000 pixels is over the limit"),
    "trajectory over the points limit": (send_trajectory_over_the_points_limit, "robot", "robot/command",
                                         "Trajectory.t has 150,001 rows, over the limit of 150,000 rows"),
    "teach end at 1 MHz": (ask_teach_end_at(rate=1e6), "robot", "robot/teach",
                           "TeachCommand.rate must be a number in (0, 500] Hz, got 1000000.0"),
    "teach end pausing 1e300 s": (ask_teach_end_at(pause=1e300), "robot", "robot/teach",
                                  "TeachCommand.pause must be a number in (0, 60] s, got 1e+300"),
    "train request over its byte limit": (ask_train_over_the_byte_limit, "learner", "learner/train",
                                          "a tplfd.TrainRequest/1 message of 1,048,6"),
    "message of another type": (send_robot_command_of_another_type, "robot", "robot/command",
                                "expected a tplfd.RobotCommand/1 message here, got tplfd.Path/1"),
    "plan for an unknown task": (ask_plan_for_unknown_task, "planner", "planner/plan",
                                 "unknown task 'no_such_task': no model received (known: ['pick_place'])"),
    "train without demos": (ask_train_without_demos, "learner", "learner/train",
                            "no demonstrations of task 'never_shown' received"),
}


@pytest.fixture(scope="module")
def rejected(live):
    """Every bad input sent once: name -> (the Error published, the caller's BusError or None)."""
    pids = {name: live.cell.launcher.pid(name) for name in ("vision", "learner", "planner", "robot", "recorder")}
    answers = {}
    for name, (send, service, key, _) in BAD_INPUTS.items():
        since = len(live.errors(service, f"{KEY}/{key}"))
        try:
            send(live.bus)
            refused = None
        except BusError as error:
            refused = error
        answers[name] = (live.error_of(service, f"{KEY}/{key}", since), refused)
    return answers, pids


@pytest.mark.parametrize("name", BAD_INPUTS)
def test_bad_input_is_answered_on_the_error_key_and_the_service_goes_on(live, rejected, name):
    _, service, key, reason = BAD_INPUTS[name]
    answers, pids = rejected
    error, refused = answers[name]
    assert error.service == service and reason in error.reason
    if key.endswith(("plan", "train", "teach")):                 # a query: the caller gets the reason too
        assert refused is not None and reason in str(refused)
    assert live.cell.launcher.pid(service) == pids[service] and live.cell.launcher.restarts(service) == 0
    assert service in live.cell.launcher.up()


def test_after_the_bad_inputs_every_service_answers_valid_requests_and_the_recorder_has_it_all(live, rejected):
    answers, pids = rejected
    live.show_scene("scene-after-bad-input", index=1)                    # vision
    reply, trajectory = live.plan("scene-after-bad-input")                # planner (+ vision localise)
    assert reply.task == TASK and len(reply.path.points) > 10 and reply.duration == trajectory.duration > 0
    assert not reply.executed and reply.not_executed_reason == "the planner plans only (--no-execute)"
    live.bus.publish(live.bus.keys.robot_command(), m.RobotCommand(command="set_gripper", gripper=1.0))
    assert live.tap.wait_for(lambda _: m.decode(live.tap.on(f"{KEY}/robot/state")[-1].payload,
                                                m.RobotState).gripper == 1.0)   # robot
    trained, _ = teach_over_bus(live.bus, TASK, N_DEMOS, SEED, TEACH_CONFIG, timeout_s=120.0)
    assert trained.n_demonstrations == N_DEMOS      # learner; the rejected demos 7 and 8 were not kept
    assert all(live.cell.launcher.pid(name) == pid for name, pid in pids.items())

    # the recorder, still the same process, wrote the bad inputs, the errors and what came after
    wanted = {(s.key, hashlib.sha1(s.payload).hexdigest()) for s in live.tap.samples
              if s.key.endswith("/error") or s.key in (f"{KEY}/demo/{TASK}/7", f"{KEY}/demo/{TASK}/8")
              or s.key == f"{KEY}/learner/train/reply"}
    assert len(wanted) >= len(BAD_INPUTS) + 3

    def recorded() -> set:   # the live file, read up to its last flush
        return {(s.key, hashlib.sha1(s.payload).hexdigest()) for s in read_samples(live.cell.recording)}
    deadline = time.monotonic() + 10.0
    while not wanted <= recorded() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert wanted <= recorded()


def wait_for_restart(cell: RunningCell, name: str, old_pid: int, restarts: int) -> None:
    deadline = time.monotonic() + 30.0
    while not (cell.launcher.restarts(name) == restarts and cell.launcher.pid(name) not in (None, old_pid)):
        assert time.monotonic() < deadline, cell.output_tail()
        time.sleep(0.05)
    assert name in cell.launcher.wait_until_up(timeout_s=30.0, services=[name])


@pytest.mark.parametrize("service", ["planner", "vision"])
def test_a_killed_service_is_restarted_and_the_pipeline_goes_on(live, service):
    image_id = f"scene-before-killing-{service}"
    live.show_scene(image_id, index=2)
    before, before_trajectory = live.plan(image_id)
    old_pid = live.cell.launcher.pid(service)
    os.kill(old_pid, signal.SIGKILL)
    wait_for_restart(live.cell, service, old_pid, restarts=1)
    crash = live.error_of("launch", service)
    assert f"{service} was killed by SIGKILL; restarting" in crash.reason

    # the restarted planner loaded the model from the models folder; the restarted vision restored
    # the scene (a kept image) from its store (tests/services/test_vision_restart.py)
    after, after_trajectory = live.plan(image_id)
    np.testing.assert_allclose(after.path.points, before.path.points, atol=1e-9)
    np.testing.assert_allclose(after_trajectory.q, before_trajectory.q, atol=1e-9)


def test_a_plan_leaving_the_workspace_is_refused_with_the_row_and_the_reason(live):
    """The planner checks the cut-in path against the cell's [workspace] (the launcher hands it
    deploy/cell.toml): a start 0.7 m high is above the workspace's top."""
    live.show_scene("scene-too-high", index=2)
    since = len(live.errors("planner", f"{KEY}/planner/plan"))
    request = m.PlanRequest(task=TASK, image_id="scene-too-high", start=[0.45, 0.0, 0.7])
    with pytest.raises(BusError, match=r"the path of 'pick_place' row 0: the tool point \[0.45, 0.0, 0.7\] is "
                                       r"above the workspace's top z = 0.6 m"):
        live.bus.query(live.bus.keys.plan(), request, m.PlanReply, timeout_s=60.0)
    assert "row 0" in live.error_of("planner", f"{KEY}/planner/plan", since).reason
