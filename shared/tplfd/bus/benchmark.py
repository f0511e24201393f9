"""Bus figures: per-hop latency between two processes, recorder throughput with no loss.

    tplfd bench bus [--quick]

Three processes on loopback: a ``tplfd router``, a second process (an echo service built on the
service base, or the recorder service), and this one. Latency: a RobotState goes to the echo
service, which decodes it and publishes it back; one hop is half the round trip. Throughput: a burst
of robot states and of 300 kB images is published as fast as the bus takes it while a recorder
(in this process, its own session) writes them; the file is read back and counted against what
was published.
"""

from __future__ import annotations

import contextlib
import os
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
    """The second process of the latency benchmark (``python -m tplfd.bus.benchmark ENDPOINT``)."""
    config = BusConfig(endpoint=endpoint, cell=CELL)
    service = Service("echo", config, state=config.keys)
    service.on_message(config.keys.robot_state() + "/ping", messages.RobotState, echo)
    service.run_forever()


def _percentiles(values_s: list[float]) -> str:
    ms = np.asarray(values_s) * 1e3
    return f"median {np.median(ms):.3f} ms  p99 {np.percentile(ms, 99):.3f} ms  (n={len(ms)})"


def latency(endpoint: str, n: int) -> None:
    config = BusConfig(endpoint=endpoint, cell=CELL)
    with _process("tplfd.bus.benchmark", endpoint), Bus(config) as bus:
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


if __name__ == "__main__":
    serve_echo(sys.argv[1])
