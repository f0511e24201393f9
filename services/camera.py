"""The camera service: the cell's camera on the bus, capturing on request.

    tplfd router &                                         # or: tplfd launch
    python -m tplfd_services.camera                        # the simulated camera; Ctrl-C stops it
    python -m tplfd_services.camera --cell-config deploy/cell.toml   # its [camera]
    python -m tplfd_services.camera --set cell.projection=top_view   # a [camera] value overridden
    tplfd echo tplfd/cell1/camera/image                    # watch what it publishes

The camera is whatever :class:`tplfd.hw.camera.CameraDevice` the cell file's ``[camera]`` names
(type and options, :mod:`tplfd.hw.cameras`: ``sim`` the simulated cell, default; ``opencv`` any
``cv2.VideoCapture`` source; ``folder`` a folder's images); the service knows only the interface.
Its camera model (``camera_json``, the simulator's own) is read at start-up: a device without one
does not start.

Answers ``camera/capture`` (:class:`~tplfd.bus.messages.CaptureRequest`: capture now, with an
optional reason and image id, and the device's own options, e.g. which scene the simulated camera
renders): reads one image from the device, publishes it on ``camera/image`` (PNG or JPEG bytes, a
:class:`~tplfd.bus.messages.CameraImage` attachment carrying the camera model, the content of
camera.json, and the reason) and replies with that CameraImage, so the caller knows the image id.
A capture that fails (an option the device does not take, an unknown simulated task, the end of a
video, no new file in the folder) is answered on the query and on ``camera/error``; the service
goes on. A read blocks the service while it runs (a folder camera's ``timeout_s``).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import threading
import time

from tplfd.bus import messages
from tplfd.bus.images import encode_image
from tplfd.bus.keys import Keys
from tplfd.bus.service import Answer, Publication, Service, run_service, stop_on_signals
from tplfd.bus.session import BusConfig
from tplfd.hw.camera import CameraConfig, CameraDevice
from tplfd.hw.cameras import make_camera
from tplfd.hw.cell import SERVICE_CAMERA, load_camera_config


@dataclasses.dataclass
class CameraState:
    """The connected camera device, its camera model (camera.json's content) and the key space.

    captures : numbers the default image ids of this run
    """

    keys: Keys
    device: CameraDevice
    model: dict
    captures: itertools.count = dataclasses.field(default_factory=itertools.count)


def image_id_of(request: messages.CaptureRequest, state: CameraState) -> str:
    """The request's image id, by default "capture-<UTC time, ms>-<n>"."""
    if request.image_id:
        return request.image_id
    now = time.time()
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime(now)) + f".{int(now % 1 * 1000):03d}"
    return f"capture-{stamp}-{next(state.captures)}"


def handle_capture(request: messages.CaptureRequest, state: CameraState) -> Answer:
    """Read an image from the device, publish it on ``camera/image``, reply with its CameraImage.

    Raises InputError for options the device does not take or an image it cannot read.
    """
    image = state.device.read(request.device)
    meta = messages.CameraImage(image_id=image_id_of(request, state), width=image.shape[1],
                                height=image.shape[0], encoding=request.encoding, stamp=time.time(),
                                camera=state.model, keep=True,   # asked for: never shed
                                reason=request.reason)
    data = encode_image(image, request.encoding)
    return Answer(meta, publish=[Publication(state.keys.camera_image(), data, request.encoding, meta)])


def main(config: BusConfig, camera: CameraConfig) -> None:
    """Serve the camera of ``camera`` on ``camera/capture`` until SIGINT / SIGTERM.

    Parameters
    ----------
    config : BusConfig
        Where the bus is (endpoint, mode, cell).
    camera : CameraConfig
        The camera device (a ``[camera]`` table: ``tplfd.hw.cameras``).

    Raises
    ------
    InputError
        If the device cannot be opened or has no camera model.
    """
    device = make_camera(camera)
    model = device.camera_model().to_dict()   # a device without a model does not start
    stop = threading.Event()
    stop_on_signals(stop)  # before connecting, so that SIGTERM during start-up is a clean stop too
    device.connect()
    try:
        with Service("camera", config, state=CameraState(config.keys, device, model)) as service:
            service.on_query(config.keys.camera_capture(), messages.CaptureRequest, handle_capture)
            service.run_forever(stop)
    finally:
        device.disconnect()


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cell-config", metavar="CELL.toml",
                        help="the cell file whose [camera] (type, options) to use (default: the "
                             "simulated camera with the default cell)")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="override a value of [camera], e.g. cell.projection=top_view, "
                             "task=glue (repeatable)")


def _serve(config: BusConfig, args: argparse.Namespace) -> None:
    main(config, load_camera_config(args.cell_config, SERVICE_CAMERA, args.set))


if __name__ == "__main__":
    run_service("camera", __doc__, _serve, _arguments)
