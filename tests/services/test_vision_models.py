"""The model sent once: vision keeps the models it was sent and answers a LocaliseRequest that names
one by its digest alone; a digest it does not hold (a restarted vision), a malformed digest or one
that is not its model's is answered with an error naming the problem, and vision goes on; the
planner's side (:func:`tplfd_services.planner.ask_vision`) sends the model again when vision asks
for it (a real vision process over a loopback router; the model from ``taught_session``)."""

import contextlib
import os
import signal
import threading

from tplfd.bus import messages as m
from tplfd.bus.client import publish_image
from tplfd.bus.session import Bus, BusConfig, open_session, wait_for_services
from tplfd.errors import BusError, TplfdError
from tplfd.model import TaskModel
from tplfd.motion import MotionConfig
from tplfd.sim import simulate_scene
from tplfd.sim.scene import CellConfig
from tplfd_services.planner import PlannerState, add_model, ask_vision

from service_cells import CELL, TASK, free_endpoint
from test_vision_restart import start_vision


class VisionCell:
    """A real vision process on a loopback router, and a client session to it."""

    def __init__(self, bus: Bus, config: BusConfig, folder) -> None:
        self.bus, self.config, self.folder = bus, config, folder
        self.process = None

    def start(self) -> None:
        self.process = start_vision(self.config, self.folder)
        wait_for_services(self.bus, ["vision"], timeout_s=60)


@contextlib.contextmanager
def vision_cell(tmp_path):
    """A :class:`VisionCell`, vision started and up; killed at the end."""
    endpoint = free_endpoint()
    config = BusConfig(endpoint=endpoint, cell=CELL)
    with open_session(BusConfig(endpoint=endpoint, mode="router")), Bus(config) as bus:
        cell = VisionCell(bus, config, tmp_path / "vision")
        try:
            cell.start()
            yield cell
        finally:
            if cell.process is not None:
                cell.process.kill()
                cell.process.wait(10)


def localise(bus: Bus, **fields) -> m.LocaliseReply | str:
    try:
        return bus.query(bus.keys.localise(), m.LocaliseRequest(image_id="kept-scene", **fields),
                         m.LocaliseReply, timeout_s=60.0)
    except TplfdError as error:
        return str(error)


class Requests:
    """The LocaliseRequests vision was sent (its echo on ``vision/localise/request``), in order."""

    def __init__(self, bus: Bus) -> None:
        self.seen: list[m.LocaliseRequest] = []
        self.changed = threading.Condition()
        bus.subscribe(bus.keys.query_log(bus.keys.localise(), "request"), self._on_sample)

    def _on_sample(self, sample) -> None:
        with self.changed:
            self.seen.append(m.decode(sample.payload, m.LocaliseRequest))
            self.changed.notify_all()

    def after(self, n: int, k: int) -> list[bool]:
        """Whether each of the ``k`` requests after the first ``n`` carried the model in full (waits
        for their echoes)."""
        with self.changed:
            assert self.changed.wait_for(lambda: len(self.seen) >= n + k, 10.0), self.seen[n:]
            return [r.models is not None for r in self.seen[n:]]


def test_vision_localises_by_digest_once_sent_the_model_and_asks_for_it_again_after_a_restart(
        taught_session, tmp_path):
    model = TaskModel.load(taught_session.models / f"{TASK}.model.json")
    wire = model.to_dict()
    digest = m.model_digest(wire)
    with vision_cell(tmp_path) as cell:
        bus = cell.bus
        requests = Requests(bus)
        seen = threading.Event()
        bus.subscribe(bus.keys.vision_features(), lambda s: seen.set())
        bus.wait_for_subscribers(bus.keys.camera_image())
        publish_image(bus, "kept-scene", simulate_scene(TASK, 0, 1)[0], CellConfig().camera.to_dict(), keep=True)
        assert seen.wait(60), "no features of kept-scene"

        unknown = localise(bus, model_digest=digest)
        assert "UnknownModelError" in unknown and digest in unknown and "send the model in full" in unknown
        full = localise(bus, models=wire, model_digest=digest)
        assert isinstance(full, m.LocaliseReply) and full.frames, full
        by_digest = localise(bus, model_digest=digest)
        assert isinstance(by_digest, m.LocaliseReply) and by_digest.frames == full.frames
        assert "model" in by_digest.stages

        # malformed or mismatched: a clear error each, and vision goes on
        assert "model_digest must be 64 lower-case hex digits" in localise(bus, model_digest="not-a-digest")
        assert "give the model (models), its model_digest, or both" in localise(bus)
        wrong = "0" * 64
        assert f"model_digest {wrong} is not the digest of its models" in localise(bus, models=wire,
                                                                                  model_digest=wrong)
        assert localise(bus, model_digest=digest).frames == full.frames

        # the planner's side: in full the first time, then by digest; again in full after a restart
        state = PlannerState(MotionConfig())
        add_model(state, TASK, model, wire)
        before = len(requests.seen)
        assert ask_vision(TASK, "kept-scene", state, bus, 60.0).frames == full.frames
        assert ask_vision(TASK, "kept-scene", state, bus, 60.0).frames == full.frames
        assert requests.after(before, 2) == [True, False] and digest in state.vision_holds
        os.kill(cell.process.pid, signal.SIGKILL)
        assert cell.process.wait(10) == -signal.SIGKILL
        cell.start()
        before = len(requests.seen)
        assert ask_vision(TASK, "kept-scene", state, bus, 60.0).frames == full.frames
        assert requests.after(before, 2) == [False, True]       # by digest, refused; then in full
        assert ask_vision(TASK, "kept-scene", state, bus, 60.0).frames == full.frames
        assert requests.after(before, 3) == [False, True, False]


def test_the_planner_raises_vision_s_other_errors_as_they_are(taught_session, tmp_path):
    """An error other than an unknown model (here: an image vision never saw) is raised to the
    plan as it is, the model sent in full at most once per localisation."""
    model = TaskModel.load(taught_session.models / f"{TASK}.model.json")
    with vision_cell(tmp_path) as cell:
        bus = cell.bus
        requests = Requests(bus)
        state = PlannerState(MotionConfig())
        add_model(state, TASK, model, model.to_dict())
        state.vision_holds.add(state.digests[TASK])     # as if sent to a vision since restarted
        for _ in range(2):
            try:
                ask_vision(TASK, "never-seen", state, bus, 60.0)
                raise AssertionError("an image vision never saw was localised")
            except BusError as error:
                assert "is not among the last" in str(error) and "UnknownModelError" not in str(error)
        assert requests.after(0, 3) == [False, True, True]
