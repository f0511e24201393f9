"""The service base over a real router: handlers wired, bad input answered on the error key while
the service goes on, queries replied or refused, liveliness, progress, clean shutdown."""

import threading
import time

import pytest

from tplfd.bus import messages as m
from tplfd.bus.examples import robot_state
from tplfd.bus.service import Answer, Publication, Service
from tplfd.bus.session import Bus, RawSample
from tplfd.errors import BusError, InputError


class Collector:
    """Collects the decoded messages of one key; ``wait(n)`` until n arrived."""

    def __init__(self, bus: Bus, key: str):
        self.items: list = []
        self._cond = threading.Condition()
        bus.subscribe(key, self._add)

    def _add(self, sample: RawSample) -> None:
        with self._cond:
            self.items.append(m.decode(sample.payload))
            self._cond.notify_all()

    def wait(self, n: int, timeout_s: float = 5.0) -> list:
        with self._cond:
            assert self._cond.wait_for(lambda: len(self.items) >= n, timeout_s), self.items
            return list(self.items)


def shift_state(state_in: m.RobotState, keys) -> list[Publication]:
    """A pure handler: the state moved 1 s later, republished on the command key's neighbour."""
    moved = m.RobotState(**{**{f: getattr(state_in, f) for f in state_in.__struct_fields__},
                            "t": state_in.t + 1.0})
    return [Publication(keys.planner_path() + "/echo", moved)]


def plan(request: m.PlanRequest, known_tasks: set[str]) -> m.Message:
    if request.task not in known_tasks:
        raise InputError(f"unknown task {request.task!r}; known: {sorted(known_tasks)}")
    return m.TrainReply(task=request.task, model_key="k", n_demonstrations=0)


@pytest.fixture
def service(bus_config):
    with Service("planner", bus_config, state={"pick"}) as service:
        yield service


def test_pure_handler_runs_without_a_bus():
    from tplfd.bus.keys import Keys
    [out] = shift_state(robot_state(t=2.0), Keys())
    assert out.message.t == 3.0


def test_subscription_handler_outputs_are_published(bus_config):
    with Service("robot", bus_config, state=bus_config.keys) as service, Bus(bus_config) as client:
        service.on_message(client.keys.robot_state(), m.RobotState, shift_state)
        out = Collector(client, client.keys.planner_path() + "/echo")
        client.wait_for_subscribers(client.keys.robot_state())
        service.bus.wait_for_subscribers(client.keys.planner_path() + "/echo")
        client.publish(client.keys.robot_state(), robot_state(t=0.5))
        assert out.wait(1)[0].t == 1.5


def test_malformed_json_and_wrong_version_go_to_the_error_key_and_the_service_goes_on(bus_config):
    with Service("robot", bus_config, state=bus_config.keys) as service, Bus(bus_config) as client:
        key = client.keys.robot_state()
        service.on_message(key, m.RobotState, shift_state)
        errors = Collector(client, client.keys.error("robot"))
        out = Collector(client, client.keys.planner_path() + "/echo")
        client.wait_for_subscribers(key)
        service.bus.wait_for_subscribers(service.error_key)
        good = m.encode(robot_state(t=0.0))
        client.publish_bytes(key, b'{"schema": "tplfd.RobotState/1", "t": ', "application/json")
        client.publish_bytes(key, good.replace(b"RobotState/1", b"RobotState/9"), "application/json")
        client.publish(key, robot_state(t=4.0))
        malformed, version = errors.wait(2)
        assert out.wait(1)[0].t == 5.0
    assert isinstance(malformed, m.Error) and malformed.service == "robot" and malformed.key == key
    assert "malformed JSON" in malformed.reason and malformed.input_summary.startswith('{"schema"')
    assert "has version 9, this tplfd reads 'tplfd.RobotState/1'" in version.reason


def test_query_is_answered_and_a_bad_one_gets_an_error_reply_and_error_message(service, bus_config):
    service.on_query(service.keys.plan(), m.PlanRequest, plan)
    with Bus(bus_config) as client:
        errors = Collector(client, client.keys.error("planner"))
        service.bus.wait_for_subscribers(service.error_key)
        with pytest.raises(BusError, match="unknown task 'place'"):
            client.query(client.keys.plan(), m.PlanRequest(task="place", image_id="i"), m.TrainReply)
        with pytest.raises(BusError, match="expected a tplfd.PlanRequest/1"):
            client.query(client.keys.plan(), robot_state(), m.TrainReply)
        reply = client.query(client.keys.plan(), m.PlanRequest(task="pick", image_id="i"), m.TrainReply)
        assert reply.task == "pick"
        reasons = [e.reason for e in errors.wait(2)]
    assert "InputError: unknown task 'place'" in reasons[0]


def test_answer_publishes_alongside_the_reply(service, bus_config):
    def plan_and_publish(request, state):
        return Answer(m.TrainReply(task=request.task, model_key="k", n_demonstrations=1),
                      publish=[Publication(service.keys.planner_path(), m.Path(task=request.task,
                                                                               points=[[0, 1, 2, 3, 0]]))])
    service.on_query(service.keys.plan(), m.PlanRequest, plan_and_publish)
    with Bus(bus_config) as client:
        paths = Collector(client, client.keys.planner_path())
        service.bus.wait_for_subscribers(service.keys.planner_path())
        client.query(client.keys.plan(), m.PlanRequest(task="pick", image_id="i"), m.TrainReply)
        assert paths.wait(1)[0].points == [[0.0, 1.0, 2.0, 3.0, 0.0]]


def test_liveliness_token_is_up_while_the_service_runs(bus_config):
    def alive_becomes(expected: list[str]) -> list[str]:
        """The live services once they are ``expected`` (tokens take a moment to reach the router
        and go: a single query right away was flaky under load), or after 10 s."""
        deadline = time.monotonic() + 10.0
        while (alive := client.alive_services()) != expected and time.monotonic() < deadline:
            time.sleep(0.05)
        return alive
    with Bus(bus_config) as client:
        with Service("vision", bus_config), Service("learner", bus_config):
            assert alive_becomes(["learner", "vision"]) == ["learner", "vision"]
        assert alive_becomes([]) == []


def test_progress_and_ticks_are_published(service, bus_config):
    with Bus(bus_config) as client:
        progress = Collector(client, client.keys.progress("planner"))
        ticks = Collector(client, client.keys.robot_state())
        client_ready = threading.Event()
        service.every(0.01, lambda state: [Publication(service.keys.robot_state(), robot_state())]
                      if client_ready.is_set() else None)
        service.bus.wait_for_subscribers(service.keys.progress("planner"))
        service.progress_callback("pick")("relevance", 3, 40, "iteration 3")
        client_ready.set()
        assert progress.wait(1)[0] == m.Progress(service="planner", task="pick", stage="relevance",
                                                 step=3, total=40, message="iteration 3")
        assert len(ticks.wait(3)) >= 3


def test_a_failing_tick_is_reported_and_ticking_goes_on(service, bus_config):
    calls = []

    def tick(state):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("sensor glitch")
    with Bus(bus_config) as client:
        errors = Collector(client, client.keys.error("planner"))
        service.bus.wait_for_subscribers(service.error_key)
        service.every(0.01, tick)
        assert errors.wait(1)[0].reason == "RuntimeError: sensor glitch"
    assert len(calls) >= 2


def test_bad_service_name_is_refused(bus_config):
    with pytest.raises(InputError, match="service 'a/b'"):
        Service("a/b", bus_config)


def test_a_latest_wins_subscription_sheds_what_a_slow_handler_cannot_take_and_reports_it(bus_config):
    import re
    import time

    from tplfd.bus.service import LATEST

    handled, kept = [], []

    def slow(sample: RawSample, _state) -> None:
        handled.append(int(sample.payload))
        time.sleep(0.05)

    def keep(message: m.RobotState, _state) -> None:
        kept.append(message.t)

    with Service("vision", bus_config) as service, Bus(bus_config) as client:
        images, states = bus_config.keys.camera_image(), bus_config.keys.robot_state()
        service.on_message(images, RawSample, slow, policy=LATEST)
        service.on_message(states, m.RobotState, keep)            # the default: every sample kept
        errors = Collector(client, bus_config.keys.error("vision"))
        client.wait_for_subscribers(images)
        for i in range(60):
            client.publish_bytes(images, str(i).encode(), "text/plain")
            client.publish(states, robot_state(t=float(i)))
        deadline = time.monotonic() + 10.0
        while not (len(kept) == 60 and handled and handled[-1] == 59) and time.monotonic() < deadline:
            time.sleep(0.01)
        service.drain(timeout_s=10.0)
        shed = service.shed(images)
        assert handled[-1] == 59 and handled == sorted(handled)     # in order, the latest handled
        assert shed > 0 and len(handled) + shed == 60              # each one handled or shed
        assert kept == [float(i) for i in range(60)]               # the other key lost nothing
        assert service.shed(states) == 0
        errors.wait(1)
        time.sleep(0.2)
        reports = [e for e in errors.items if "shed" in e.reason]
        told = sum(int(re.search(r"shed (\d+) sample", e.reason)[1]) for e in reports)
        assert told == shed and all(e.key == images and "latest wins" in e.reason for e in reports)


def test_a_handler_on_a_lane_of_its_own_does_not_hold_up_the_queries_of_the_main_lane(bus_config):
    release, busy = threading.Event(), threading.Event()

    def slow(sample: RawSample, _state) -> None:
        busy.set()
        release.wait(10.0)               # held until the query below has been answered

    with Service("planner", bus_config, state={"pick"}) as service, Bus(bus_config) as client:
        images = bus_config.keys.camera_image()
        service.on_message(images, RawSample, slow, lane="features")
        service.on_query(bus_config.keys.plan(), m.PlanRequest, plan)
        client.wait_for_subscribers(images)
        client.publish_bytes(images, b"1", "text/plain")
        assert busy.wait(5.0)
        reply = client.query(bus_config.keys.plan(), m.PlanRequest(task="pick", image_id="i"), m.TrainReply,
                             timeout_s=5.0)
        assert reply.task == "pick" and not release.is_set()     # answered while the lane was busy
        release.set()
        service.drain(timeout_s=5.0)


def test_one_latest_wins_subscription_per_key(bus_config):
    from tplfd.bus.service import LATEST

    with Service("vision", bus_config) as service:
        service.on_message(bus_config.keys.camera_image(), RawSample, lambda *_: None, policy=LATEST)
        service.on_message(bus_config.keys.camera_image(), RawSample, lambda *_: None)   # keeping all: fine
        with pytest.raises(InputError, match="bounded subscription already"):
            service.on_message(bus_config.keys.camera_image(), RawSample, lambda *_: None, policy=LATEST,
                               lane="other")
