"""The camera service: the simulated top-view camera of the cell, capturing on request.

    tplfd router &                                         # or: tplfd launch
    python -m tplfd_services.camera                        # Ctrl-C stops it
    tplfd echo tplfd/cell1/camera/image                    # watch what it publishes

Answers ``camera/capture`` (:class:`~tplfd.bus.messages.CaptureRequest`: task, seed, the scene
of demonstration ``index`` of ``n_demos`` or new scene ``index``): renders that simulated scene
(:func:`tplfd.sim.simulate_demos` / :func:`tplfd.sim.simulate_scene`, the same images for the
same seed), publishes it on ``camera/image`` (PNG or JPEG bytes, a
:class:`~tplfd.bus.messages.CameraImage` attachment with the camera homography) and replies with
that CameraImage, so the caller knows the image id. A bad request (unknown task, bad index) is
answered on the query and on ``camera/error``; the service goes on.
"""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np

from tplfd.bus import messages
from tplfd.bus.images import encode_image
from tplfd.bus.keys import Keys
from tplfd.bus.service import Answer, Publication, Service, run_service, stop_on_signals
from tplfd.bus.session import BusConfig
from tplfd.sim import CellConfig, simulate_demos, simulate_scene

@dataclasses.dataclass
class CameraState:
    """The camera's cell and the demonstration scenes it rendered last.

    demo_images : ((task, seed, n_demos), the n_demos images (H, W, 3) uint8) or None
    """

    keys: Keys
    cell: CellConfig = dataclasses.field(default_factory=CellConfig)
    demo_images: tuple[tuple[str, int, int], list[np.ndarray]] | None = None


def image_id_of(request: messages.CaptureRequest) -> str:
    """The request's image id, by default "<task>-demo-<seed>-<index>" or "<task>-scene-<seed>-<index>"."""
    kind = "demo" if request.scene == "demo" else "scene"
    return request.image_id or f"{request.task}-{kind}-{request.seed}-{request.index}"


def demo_image(request: messages.CaptureRequest, state: CameraState) -> np.ndarray:
    """The scene (H, W, 3) of demonstration ``request.index`` of ``request.n_demos``; the
    simulator draws the scenes of a set together, so the whole set is rendered and kept."""
    which = (request.task, request.seed, request.n_demos)
    if state.demo_images is None or state.demo_images[0] != which:
        _, images, _, _ = simulate_demos(request.task, request.n_demos, request.seed, state.cell)
        state.demo_images = (which, images)
    return state.demo_images[1][request.index]


def handle_capture(request: messages.CaptureRequest, state: CameraState) -> Answer:
    """Render the requested scene, publish it on ``camera/image``, reply with its CameraImage.

    Raises InputError for an unknown task (from :func:`tplfd.sim.make_task`).
    """
    image_id = image_id_of(request)
    if request.scene == "demo":
        image = demo_image(request, state)
    else:
        image, _, _ = simulate_scene(request.task, request.seed, request.index, state.cell)
    meta = messages.CameraImage(image_id=image_id, width=image.shape[1], height=image.shape[0],
                                encoding=request.encoding, stamp=time.time(),
                                camera=state.cell.camera.to_dict(), keep=True)   # asked for: never shed
    data = encode_image(image, request.encoding)
    return Answer(meta, publish=[Publication(state.keys.camera_image(), data, request.encoding, meta)])


def main(config: BusConfig, cell: CellConfig | None = None) -> None:
    """Serve the simulated camera until SIGINT / SIGTERM."""
    stop = threading.Event()
    stop_on_signals(stop)  # first, so that SIGTERM during start-up is a clean stop too
    state = CameraState(config.keys, cell or CellConfig())
    with Service("camera", config, state=state) as service:
        service.on_query(config.keys.camera_capture(), messages.CaptureRequest, handle_capture)
        service.run_forever(stop)


def _serve(config: BusConfig, _args) -> None:
    main(config)


if __name__ == "__main__":
    run_service("camera", __doc__, _serve)
