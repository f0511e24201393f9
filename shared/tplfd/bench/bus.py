"""Bus figures: per-hop latency between two processes, recorder throughput with no loss, and the
end-to-end time from a new image published to the trajectory published.

    tplfd bench bus [--quick]

Three processes on loopback: a ``tplfd router``, a second process (an echo service built on the
service base, or the recorder service), and this one. Latency: a RobotState goes to the echo
service, which decodes it and publishes it back; one hop is half the round trip. Throughput: a burst
of robot states and of 300 kB images is published as fast as the bus takes it while a recorder
(in this process, its own session) writes them; the file is read back and counted against what
was published. End to end: the whole cell of deploy/cell.toml (recorder, robot, vision, learner,
planner, each its own process; the planner without executing), pick_place taught once; then per run
a new scene's image is published and the planner asked at once (localise, TP-GMR, cut-in, IK,
timing; vision localises in features where the model's objects are, while its features lane
computes the whole image's): times from the image published (after its PNG encoding, printed
apart) to each hop of the chain seen on the bus (the planner and vision starting on their queries,
their echoes on ``<query key>/request``; vision's reply; the trajectory arriving on
``planner/trajectory``) and to the whole image's features on ``vision/features`` (each run waits
for them before the next); then where the time went inside the services, wall and CPU per stage
(``PlanReply.stages``, :mod:`tplfd.bus.stages`), and the load average, without which no wall
figure of this shared machine means much.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import pathlib
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from tplfd.bus import messages
from tplfd.bus.examples import robot_state
from tplfd.bus.service import Publication, Service
from tplfd.bus.session import Bus, BusConfig, router_answers, wait_for_services
from tplfd.record.reader import read_samples
from tplfd.record.recorder import Recorder
from tplfd.record.writer import RecordConfig

CELL = "bench"


def _free_endpoint() -> str:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{sock.getsockname()[1]}"


@contextlib.contextmanager
def _process(*args: str):
    """A child process running ``python -m *args``, stopped with SIGINT (then killed) at the end."""
    child = subprocess.Popen([sys.executable, "-m", *args], stdout=subprocess.DEVNULL)
    try:
        yield child
    finally:
        child.send_signal(signal.SIGINT)
        try:
            child.wait(20)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def _wait_for_router(endpoint: str, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not router_answers(endpoint, timeout_s=0.2):
        if time.monotonic() > deadline:
            raise RuntimeError(f"the benchmark's router on {endpoint} did not come up")


def echo(state: messages.RobotState, keys) -> list[Publication]:
    """The echo service's handler: the state back on the pong key."""
    return [Publication(keys.robot_state() + "/pong", state)]


def serve_echo(endpoint: str) -> None:
    """The second process of the latency benchmark (``python -m tplfd.bench.bus ENDPOINT``)."""
    config = BusConfig(endpoint=endpoint, cell=CELL)
    service = Service("echo", config, state=config.keys)
    service.on_message(config.keys.robot_state() + "/ping", messages.RobotState, echo)
    service.run_forever()


def _percentiles(values_s: list[float]) -> str:
    ms = np.asarray(values_s) * 1e3
    return f"median {np.median(ms):.3f} ms  p99 {np.percentile(ms, 99):.3f} ms  (n={len(ms)})"


def latency(endpoint: str, n: int) -> None:
    config = BusConfig(endpoint=endpoint, cell=CELL)
    with _process("tplfd.bench.bus", endpoint), Bus(config) as bus:
        wait_for_services(bus, ["echo"], timeout_s=30)
        ping, pong = bus.keys.robot_state() + "/ping", bus.keys.robot_state() + "/pong"
        back = threading.Event()
        bus.subscribe(pong, lambda sample: back.set())
        bus.wait_for_subscribers(ping)
        round_trips = []
        for i in range(n + 20):
            back.clear()
            start = time.perf_counter()
            bus.publish(ping, robot_state(t=float(i)))
            if not back.wait(5):
                raise RuntimeError("the echo service stopped answering")
            if i >= 20:   # warm-up
                round_trips.append(time.perf_counter() - start)
    print(f"  round trip (publish, decode in the echo service, publish back): {_percentiles(round_trips)}")
    print(f"  per hop (half a round trip, one router in between):             "
          f"{_percentiles([t / 2 for t in round_trips])}")


def throughput(endpoint: str, label: str, n: int, publish) -> None:
    """Publish ``n`` samples with ``publish(bus, i) -> bytes sent`` while a recorder writes them;
    the recorder's rate is from the first publication to the last sample written."""
    config = BusConfig(endpoint=endpoint, cell=CELL)
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "bench.mcap")
        with Recorder(config, RecordConfig(out=out, foxglove=False)) as recorder, Bus(config) as bus:
            bus.wait_for_subscribers(bus.keys.robot_state())
            start = time.perf_counter()
            sent_bytes = sum(publish(bus, i) for i in range(n))
            publish_s = time.perf_counter() - start
            deadline = time.monotonic() + 30
            while recorder.writer.message_count < n and time.monotonic() < deadline:
                time.sleep(0.001)
            record_s = time.perf_counter() - start
        recorded = sum(1 for _ in read_samples(out))
    print(f"  {label}: published {n} ({sent_bytes / 1e6:.1f} MB) in {publish_s:.2f} s; in the file "
          f"{recorded}, lost {n - recorded}; recorder {recorded / record_s:.0f} msg/s, "
          f"{sent_bytes * recorded / n / 1e6 / record_s:.1f} MB/s")


E2E_SERVICES = ("recorder", "robot", "vision", "learner", "planner")
E2E_TASK = "pick_place"


def _spread(values_s: list[float]) -> str:
    ms = np.asarray(values_s) * 1e3
    return (f"median {np.median(ms):.0f} ms  p99 {np.percentile(ms, 99):.0f}  min {ms.min():.0f}  "
            f"max {ms.max():.0f}  (n={len(ms)})")


class _Arrivals:
    """time.perf_counter() at which each sample on ``key`` arrived, by ``name_of(sample)``."""

    def __init__(self, bus: Bus, key: str, name_of) -> None:
        self.times: dict[str, float] = {}
        self._changed = threading.Condition()
        self._name_of = name_of
        self._subscriber = bus.subscribe(key, self._on_sample)

    def _on_sample(self, sample) -> None:
        now = time.perf_counter()
        with self._changed:
            self.times.setdefault(self._name_of(sample), now)
            self._changed.notify_all()

    def wait(self, name: str, timeout_s: float = 120.0) -> float:
        with self._changed:
            if not self._changed.wait_for(lambda: name in self.times, timeout_s):
                raise RuntimeError(f"nothing for {name!r} arrived within {timeout_s} s")
            return self.times[name]


# the hops the end-to-end run times, each from the image published (after PNG encoding)
HOPS = (("planner/plan/request", "the planner starts on the plan"),
        ("vision/localise/request", "vision starts on the localisation"),
        ("vision/localise/reply", "vision has localised"),
        ("planner/trajectory", "the trajectory arrives"))


def image_to_trajectory(runs: int, teach_config: dict) -> None:
    """The end-to-end figure (see the module doc); ``teach_config`` for the one training."""
    from tplfd.bus.images import encode_image
    from tplfd.tools.simulated_cell import teach_over_bus
    from tplfd.launch import default_cell_file, with_options
    from tplfd.launch import Launcher, load_cell_config
    from tplfd.tools.sample_recording import teach_cell
    from tplfd.sim import simulate_scene

    with tempfile.TemporaryDirectory() as folder:
        folder = pathlib.Path(folder)
        cell = load_cell_config(default_cell_file())
        cell = dataclasses.replace(cell, bus=BusConfig(endpoint=_free_endpoint(), cell=CELL))
        cell = with_options(teach_cell(cell, folder / "bench.mcap", folder / "models", hands=False),
                            {"planner": {"no-execute": True}})
        output = io.StringIO()
        with Launcher(cell, services=E2E_SERVICES, output=output) as launcher:
            if set(launcher.wait_until_up(timeout_s=60.0)) != set(E2E_SERVICES):
                raise RuntimeError(f"the cell did not come up:\n{output.getvalue()[-3000:]}")
            with Bus(cell.bus) as bus:
                start = time.perf_counter()
                _, camera = teach_over_bus(bus, E2E_TASK, 5, 0, teach_config, timeout_s=600.0)
                print(f"  taught {E2E_TASK} over the bus in {time.perf_counter() - start:.1f} s "
                      f"(config {teach_config})")
                features = _Arrivals(bus, bus.keys.vision_features(),
                                     lambda s: messages.decode(s.payload, messages.ImageFeatures).image_id)
                hops = {key: _Arrivals(bus, f"tplfd/{CELL}/{key}", lambda s: "last") for key, _ in HOPS}
                to_features, encoding, hop_s, stages = [], [], {key: [] for key, _ in HOPS}, []
                for run in range(runs):
                    scene, _, _ = simulate_scene(E2E_TASK, 0, index=run)
                    image_id = f"bench-scene-{run}"
                    for arrivals in hops.values():
                        arrivals.times.pop("last", None)
                    clock = time.perf_counter()
                    data = encode_image(scene, "image/png")
                    published = time.perf_counter()
                    encoding.append(published - clock)
                    bus.publish_image(data, messages.CameraImage(
                        image_id=image_id, width=scene.shape[1], height=scene.shape[0], encoding="image/png",
                        stamp=time.time(), camera=camera.to_dict(), keep=True))
                    reply = bus.query(bus.keys.plan(), messages.PlanRequest(task=E2E_TASK, image_id=image_id),
                                      messages.PlanReply, timeout_s=120.0)
                    for key, arrivals in hops.items():
                        hop_s[key].append(arrivals.wait("last") - published)
                    stages.append(reply.stages)
                    to_features.append(features.wait(image_id) - published)
    print(f"  PNG encoding of the new image (before it is published, not counted): {_spread(encoding)}")
    for key, what in HOPS:
        print(f"  image published -> {what} ({key}): {_spread(hop_s[key])}")
    print(f"  image published -> its whole-image features from vision (meanwhile): {_spread(to_features)}")
    starts = np.asarray(hop_s["planner/plan/request"])
    print(f"  the planner starts -> vision starts (the LocaliseRequest's way): "
          f"{_spread(list(np.asarray(hop_s['vision/localise/request']) - starts))}")
    planner_s = [sum(wall for name, (wall, _) in run.items() if not name.startswith("vision.")) for run in stages]
    print(f"  the planner's last stage -> the trajectory arrives (publishing it): "
          f"{_spread(list(np.asarray(hop_s['planner/trajectory']) - starts - planner_s))}")
    print("  inside the services (PlanReply.stages; wall and the handling thread's CPU, median ms):")
    for name in stages[0]:
        wall, cpu = (np.median([run[name][i] for run in stages if name in run]) * 1e3 for i in (0, 1))
        print(f"    {name:22s} wall {wall:7.0f}  cpu {cpu:6.0f}")
    print(f"  load average during the runs: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


def main(quick: bool = False) -> None:
    endpoint = _free_endpoint()
    with _process("tplfd.cli", "router", "--listen", endpoint):
        _wait_for_router(endpoint)
        print("per-hop latency, RobotState (~250 B JSON), two processes through the router:")
        latency(endpoint, 200 if quick else 2000)
        print("recorder throughput, a burst published as fast as the bus takes it:")
        state = messages.encode(robot_state())
        image = np.random.default_rng(0).bytes(300_000)
        meta = messages.CameraImage(image_id="bench", width=640, height=480, encoding="image/png", stamp=0.0)

        def publish_state(bus: Bus, i: int) -> int:
            bus.publish_bytes(bus.keys.robot_state(), state, messages.encoding_of(messages.RobotState))
            return len(state)

        def publish_image(bus: Bus, i: int) -> int:
            bus.publish_image(image, meta)
            return len(image)

        throughput(endpoint, "RobotState", 2000 if quick else 20000, publish_state)
        throughput(endpoint, "300 kB images", 50 if quick else 300, publish_image)
    print("end to end, a new scene's image (PNG encoding included) to the planner's trajectory, 5 services:")
    # quick: a fixed small K instead of the K search of the paper's settings, kept unchecked
    image_to_trajectory(3 if quick else 10,
                        {"teach": {"hands": "off", **({"max_held_out_mm": 0} if quick else {})},
                         **({"gmm": {"n_components": 12}} if quick else {})})


if __name__ == "__main__":
    serve_echo(sys.argv[1])
