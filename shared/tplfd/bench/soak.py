"""Soak benchmark: 1 kHz robot state and 30 Hz camera images through the whole cell for N minutes.

    tplfd bench soak --minutes 3

The cell of deploy/cell.toml on a router of its own: recorder, camera, vision, learner and planner,
each its own process (vision without the hand detector). This process is the robot and the camera
stream: it publishes ``robot/state`` at 1 kHz (the robot service stops at its 500 Hz control
rate) and a 640x480 PNG of a simulated scene at 30 Hz on ``camera/image`` (a stream's images:
vision keeps the latest), while a tap of its own receives both. At the end the cell is stopped
(the recorder last) and the recording is counted against what was published. Figures: samples
published / received by the tap / in the file (lost), gaps the recorder reported, latency
percentiles (publish -> tap, publish -> recorder's log time, image -> vision's features), the
resident memory (RSS) of every process after start-up and at the end, and the file's size.
"""

from __future__ import annotations

import dataclasses
import io
import pathlib
import tempfile
import threading
import time

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from tplfd.bench.bus import _free_endpoint
from tplfd.bus import messages
from tplfd.bus.client import encode_image
from tplfd.bus.examples import robot_state
from tplfd.bus.session import Bus, BusConfig, RawSample
from tplfd.launch import Launcher, default_cell_file, load_cell_config, with_options
from tplfd.record.gaps import GAP_METADATA
from tplfd.record.reader import read_samples
from tplfd.sim import simulate_scene
from tplfd.tools.sample_recording import teach_cell

STATE_HZ = 1000.0
IMAGE_HZ = 30.0
SERVICES = ("recorder", "camera", "vision", "learner", "planner")
CELL = "soak"


def rss_mb(pid: int | None) -> float:
    """Resident memory of process ``pid`` in MB (nan if it is gone)."""
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (OSError, TypeError):
        pass
    return float("nan")


class Tap:
    """(publish ns, receive ns) of every sample on a key, and image ids of features."""

    def __init__(self, bus: Bus, key: str, name_of=None) -> None:
        self.times: list[tuple[int, int]] = []
        self.names: dict[str, int] = {}
        self._name_of = name_of
        self._subscriber = bus.subscribe(key, self._on_sample)

    def _on_sample(self, sample: RawSample) -> None:
        self.times.append((sample.publish_time_ns or 0, sample.received_ns))
        if self._name_of is not None:
            self.names.setdefault(self._name_of(sample), sample.received_ns)

    def close(self) -> None:
        self._subscriber.undeclare()


def _periodic(stop: threading.Event, rate_hz: float, publish) -> int:
    """Call ``publish(i)`` at ``rate_hz`` until ``stop``; how many calls (late ones catch up, so
    the count is the rate's if the publisher keeps up)."""
    count = 0
    start = time.monotonic()
    while not stop.is_set():
        delay = start + count / rate_hz - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        publish(count)
        count += 1
    return count


def _percentiles(values_ns) -> str:
    ms = np.asarray(values_ns, dtype=float) * 1e-6
    if ms.size == 0:
        return "none"
    return (f"p50 {np.percentile(ms, 50):.2f} ms  p99 {np.percentile(ms, 99):.2f} ms  "
            f"max {ms.max():.1f} ms  (n={ms.size})")


def soak(minutes: float) -> None:
    """Run the soak for ``minutes`` and print its figures."""
    scene, _, _ = simulate_scene("pick_place", 0, index=0)
    png = encode_image(scene, "image/png")
    with tempfile.TemporaryDirectory() as folder:
        folder = pathlib.Path(folder)
        out = folder / "soak.mcap"
        cell = load_cell_config(default_cell_file())
        cell = dataclasses.replace(cell, bus=BusConfig(endpoint=_free_endpoint(), cell=CELL))
        cell = with_options(teach_cell(cell, out, folder / "models", hands=False),
                            {"planner": {"no-execute": True}})
        output = io.StringIO()
        with Launcher(cell, services=SERVICES, output=output) as launcher:
            if set(launcher.wait_until_up(timeout_s=60.0)) != set(SERVICES):
                raise RuntimeError(f"the cell did not come up:\n{output.getvalue()[-3000:]}")
            names = ("router",) + SERVICES
            with Bus(cell.bus) as bus:
                keys = bus.keys
                states = Tap(bus, keys.robot_state())
                images = Tap(bus, keys.camera_image())
                features = Tap(bus, keys.vision_features(),
                               lambda s: messages.decode(s.payload, messages.ImageFeatures).image_id)
                bus.wait_for_subscribers(keys.robot_state())
                time.sleep(1.0)
                rss_start = {name: rss_mb(launcher.pid(name)) for name in names}

                def publish_state(i: int) -> None:
                    bus.publish(keys.robot_state(), robot_state(t=i / STATE_HZ))

                image_ids: dict[str, int] = {}

                def publish_image(i: int) -> None:
                    image_id = f"soak-{i}"
                    meta = messages.CameraImage(image_id=image_id, width=scene.shape[1], height=scene.shape[0],
                                                encoding="image/png", stamp=time.time())
                    image_ids[image_id] = time.time_ns()
                    bus.publish_image(png, meta)

                stop = threading.Event()
                results: dict[str, int] = {}
                threads = [threading.Thread(target=lambda k=k, r=r, f=f: results.__setitem__(k, _periodic(stop, r, f)))
                           for k, r, f in (("state", STATE_HZ, publish_state), ("image", IMAGE_HZ, publish_image))]
                started = time.monotonic()
                for thread in threads:
                    thread.start()
                stop.wait(minutes * 60.0)
                stop.set()
                for thread in threads:
                    thread.join()
                elapsed = time.monotonic() - started
                time.sleep(2.0)
                rss_end = {name: rss_mb(launcher.pid(name)) for name in names}
                for tap in (states, images, features):
                    tap.close()
            stopping = time.monotonic()
        stop_s = time.monotonic() - stopping
        recorded = {"state": [], "image": []}
        log_latency = {"state": [], "image": []}
        for sample in read_samples(out):
            kind = {keys.robot_state(): "state", keys.camera_image(): "image"}.get(sample.key)
            if kind is not None:
                recorded[kind].append(sample.publish_time_ns)
                log_latency[kind].append(sample.log_time_ns - sample.publish_time_ns)
        stop_lines = [line for line in output.getvalue().splitlines() if "[launch]" in line]
        try:
            with open(out, "rb") as stream:
                reader = make_reader(stream)
                in_summary = reader.get_summary().statistics.message_count
                gaps = [r for r in reader.iter_metadata() if r.name == GAP_METADATA]
        except McapError as error:
            raise RuntimeError(f"the recording is unfinished ({error}); the launcher said: {stop_lines}") from None
        size_mb = out.stat().st_size / 1e6
    _report(minutes, elapsed, len(png), results, states, images, features, image_ids, recorded,
            log_latency, gaps, in_summary, size_mb, rss_start, rss_end)
    print(f"  the cell stopped in {stop_s:.1f} s (the recorder last, its backlog written)")


def _report(minutes, elapsed, png, published, states, images, features, image_ids, recorded,
            log_latency, gaps, in_summary, size_mb, rss_start, rss_end) -> None:
    print(f"  {minutes:g} min ({elapsed:.0f} s): robot/state at {published['state'] / elapsed:.0f} Hz, "
          f"camera/image (PNG {png / 1e3:.0f} kB, {IMAGE_HZ:g} Hz target) at {published['image'] / elapsed:.1f} Hz")
    for kind, tap in (("state", states), ("image", images)):
        sent = published[kind]
        print(f"  {kind:5s}: published {sent}, tap received {len(tap.times)}, in the file "
              f"{len(recorded[kind])}: lost {sent - len(set(recorded[kind]))}")
    print(f"  gaps reported by the recorder: {len(gaps)}; file {size_mb:.1f} MB, {in_summary} MCAP "
          f"messages (official reader's statistics)")
    for gap in gaps:
        print(f"    gap of {gap.metadata['duration_s']} s: {gap.metadata['cause']}")
    print(f"  latency publish -> tap, robot/state:        {_percentiles([r - p for p, r in states.times])}")
    print(f"  latency publish -> recorder log, robot/state: {_percentiles(log_latency['state'])}")
    print(f"  latency publish -> recorder log, images:      {_percentiles(log_latency['image'])}")
    to_features = [features.names[i] - sent for i, sent in image_ids.items() if i in features.names]
    print(f"  image -> vision's features: {len(to_features)} of {len(image_ids)} images got features "
          f"(vision keeps the latest); {_percentiles(to_features)}")
    print("  RSS (MB) after start-up -> at the end:")
    for name in rss_start:
        print(f"    {name:9s} {rss_start[name]:7.1f} -> {rss_end[name]:7.1f}")


def main(quick: bool = False, minutes: float = 1.0) -> None:
    soak(0.2 if quick else minutes)
