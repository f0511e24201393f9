"""A vision service killed with SIGKILL and started again still localises in the kept images it had
seen (its store, restored at start), and not in the stream's images (real processes)."""

import os
import signal
import subprocess
import sys
import time

from tplfd.bus import messages as m
from tplfd.bus.client import publish_image
from tplfd.bus.session import Bus, BusConfig, open_session, wait_for_services
from tplfd.errors import TplfdError
from tplfd.model import TaskModel
from tplfd.sim import simulate_scene
from tplfd.sim.scene import CellConfig

from service_cells import CELL, TASK, free_endpoint


def start_vision(bus_config: BusConfig, store) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "tplfd_services.vision", "--endpoint", bus_config.endpoint,
                             "--cell", CELL, "--no-hands", "--store", str(store)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def localise(bus: Bus, image_id: str, model: TaskModel) -> m.LocaliseReply | str:
    try:
        return bus.query(bus.keys.localise(), m.LocaliseRequest(image_id=image_id, models=model.to_dict()),
                         m.LocaliseReply, timeout_s=60.0)
    except TplfdError as error:
        return str(error)


def test_a_killed_vision_localises_in_the_kept_images_it_had_seen(taught_session, tmp_path):
    model = TaskModel.load(taught_session.models / f"{TASK}.model.json")
    endpoint = free_endpoint()
    bus_config = BusConfig(endpoint=endpoint, cell=CELL)
    store = tmp_path / "vision"
    with open_session(BusConfig(endpoint=endpoint, mode="router")), Bus(bus_config) as bus:
        vision = start_vision(bus_config, store)
        try:
            wait_for_services(bus, ["vision"], timeout_s=60)
            seen = []
            bus.subscribe(bus.keys.vision_features(), lambda s: seen.append(m.decode(s.payload, m.ImageFeatures).image_id))
            bus.wait_for_subscribers(bus.keys.camera_image())
            camera = CellConfig().camera.to_dict()           # the simulator's, as in taught_session
            for image_id, keep, index in (("kept-scene", True, 1), ("stream-scene", False, 2)):
                publish_image(bus, image_id, simulate_scene(TASK, 0, index)[0], camera, keep=keep)
                deadline = time.monotonic() + 60
                while image_id not in seen:
                    assert time.monotonic() < deadline, f"no features of {image_id}"
                    time.sleep(0.05)
            before = localise(bus, "kept-scene", model)
            assert isinstance(before, m.LocaliseReply), before
            assert isinstance(localise(bus, "stream-scene", model), m.LocaliseReply)
            os.kill(vision.pid, signal.SIGKILL)
            assert vision.wait(10) == -signal.SIGKILL
            vision = start_vision(bus_config, store)
            wait_for_services(bus, ["vision"], timeout_s=60)
            assert localise(bus, "kept-scene", model).frames == before.frames   # (its stages are timings)
            assert "is not among the last" in localise(bus, "stream-scene", model)
        finally:
            vision.kill()
            vision.wait(10)
