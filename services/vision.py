"""The vision service: features of every camera image, localisation of a model's frames.

    python -m tplfd_services.vision --endpoint tcp/127.0.0.1:7447 --detector sift

Subscribes ``camera/image`` (PNG/JPEG bytes with a CameraImage attachment): detects the features
and hands of the image (section 3.3) and publishes them on ``vision/features`` (ImageFeatures);
keeps the last images in a cache. Latest image wins: when images come faster than they are
detected (30 Hz), the older waiting ones are shed and the shedding reported on ``vision/error``,
but never an image whose CameraImage says ``keep`` (a demonstration's scene, a capture). Answers
``vision/localise`` (LocaliseRequest: an image id or an inline image, and the model, or the digest
of a model it was sent before: the last ``MODEL_CAPACITY`` are kept) with the frames' poses in that
image (section 3.7).

What it keeps of an image is its camera model and features (not the pixels): of the stream's
images the last 64, of the kept ones the last 256, also stored in ``--store DIR``
(:mod:`tplfd_services.vision_store`) and restored at start, so that a vision killed or restarted
still localises in a demonstration's or a capture's image.

The whole image's features are computed on a lane of their own (``features``), so that they do
not hold up a localisation: every image is also remembered as it arrives, undecoded, until its
features are ready, and a localisation of an image whose whole-image features are not ready
detects features only where the model's objects are
(:func:`tplfd.reproduce_flow.scene_observation`: a coarse pass, then windows at full resolution).
A localisation goes first: the features lane starts decoding an image, and then detecting in
it, only when no localisation is under way (or after ``YIELD_S``), and a detection (not a
decoding, which a localisation may wait for) it is in the midst of runs at the SCHED_IDLE policy
while one is (if the process may raise it again:
:func:`can_yield`; a priority, not a pause); an arriving image is decoded
once for both lanes (:meth:`VisionState.pixels`: whichever lane comes first decodes it, the other
takes its pixels, waiting for them if the decoding is under way).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import logging
import os
import pathlib
import threading
import time
from collections.abc import Iterator

import cv2
import numpy as np

from tplfd.bus import messages
from tplfd.bus.service import Answer, Publication, QueuePolicy, Service, run_service, stop_on_signals
from tplfd.bus.session import BusConfig, RawSample, image_sample, image_to_keep
from tplfd.bus.stages import Stages
from tplfd.errors import InputError, UnknownModelError
from tplfd.model import TaskModel
from tplfd.observation import Observation, image_observation
from tplfd.reproduce_flow import localise, scene_observation
from tplfd.vision import VisionConfig
from tplfd.vision.camera import Camera
from tplfd.vision.image import decode_image
from tplfd_services import vision_store
from tplfd_services.convert import features_message, frame_poses, observation_of
from tplfd_services.vision_store import VisionStore

log = logging.getLogger(__name__)
YIELD_S = 2.0      # how long the features lane waits at most for localisations under way
MODEL_CAPACITY = 8   # the models vision keeps, by digest (pick_place's ~150 kB of JSON each)


@dataclasses.dataclass
class VisionState:
    """The service's memory: the camera and observation of the last ``capacity`` images of the
    stream and of the last ``kept_capacity`` kept ones (stored in ``store`` too), and the encoded
    bytes (the pixels once the features lane has decoded them) and camera of the last ``capacity``
    images whose features are not ready yet (``arriving``). Both lanes use it, so the caches are
    read and written under ``lock``. The last ``model_capacity`` models localise requests sent
    are kept by digest (``models``), so that a request may name its model by its digest alone."""

    config: VisionConfig
    hands: bool = True
    capacity: int = 64
    kept_capacity: int = vision_store.CAPACITY
    images: collections.OrderedDict = dataclasses.field(default_factory=collections.OrderedDict)
    kept: collections.OrderedDict = dataclasses.field(default_factory=collections.OrderedDict)
    store: VisionStore | None = None
    started: str = dataclasses.field(default_factory=lambda: time.strftime("%H:%M:%S"))
    arriving: collections.OrderedDict = dataclasses.field(default_factory=collections.OrderedDict)
    lock: threading.Lock = dataclasses.field(default_factory=threading.Lock)
    models: collections.OrderedDict = dataclasses.field(default_factory=collections.OrderedDict)
    model_capacity: int = MODEL_CAPACITY
    localising: int = 0              # localisations under way, which the features lane lets go first
    turn: threading.Condition = dataclasses.field(default_factory=threading.Condition)
    features_thread: int | None = None     # the features lane's native thread id, once it ran
    yielding: bool = False                 # whether that thread can be set to SCHED_IDLE and back
    detecting: bool = False                # the features lane is detecting (not decoding)
    lowered: bool = False                  # ... and is at SCHED_IDLE for a localisation under way

    @contextlib.contextmanager
    def localisation(self) -> Iterator[None]:
        """A localisation under way: the features lane waits for it before its next decoding or
        detection, and a detection it is in the midst of runs at SCHED_IDLE meanwhile (the kernel
        then runs it only when the localisation's thread, and any other of vision's, is not
        runnable; not its decoding, whose pixels the localisation may be waiting for)."""
        with self.turn:
            self.localising += 1
            self._features_priority()
        try:
            yield
        finally:
            with self.turn:
                self.localising -= 1
                self._features_priority()
                self.turn.notify_all()

    @contextlib.contextmanager
    def detection(self) -> Iterator[None]:
        """The features lane detecting in a whole image (on its own thread)."""
        with self.turn:
            self.features_thread = threading.get_native_id()
            self.detecting = True
            self._features_priority()
        try:
            yield
        finally:
            with self.turn:
                self.detecting = False
                self._features_priority()

    def _features_priority(self) -> None:
        """The features lane's thread at SCHED_IDLE while it detects during a localisation, at
        SCHED_OTHER otherwise (under ``turn``), if the process can set it back."""
        lower = self.yielding and self.detecting and self.localising > 0
        if lower != self.lowered:
            os.sched_setscheduler(self.features_thread, os.SCHED_IDLE if lower else os.SCHED_OTHER,
                                  os.sched_param(0))
            self.lowered = lower

    def after_localisations(self, timeout_s: float = YIELD_S) -> None:
        """Wait until no localisation is under way, at most ``timeout_s`` (localisations without
        pause do not starve the images' features)."""
        with self.turn:
            self.turn.wait_for(lambda: self.localising == 0, timeout_s)

    def model(self, request: messages.LocaliseRequest) -> TaskModel:
        """The model a request sends (kept under its digest) or names by its digest.

        Raises InputError if the model does not decode or its digest is not the one given,
        UnknownModelError if a digest alone names a model vision does not hold."""
        if request.models is None:
            with self.lock:
                model = self.models.get(request.model_digest)
                if model is not None:
                    self.models.move_to_end(request.model_digest)
            if model is None:
                raise UnknownModelError(
                    f"no model with digest {request.model_digest} here (vision holds the last "
                    f"{self.model_capacity} models it was sent since it started at {self.started}, "
                    f"{len(self.models)} now): send the model in full (LocaliseRequest.models)")
            return model
        digest = messages.model_digest(request.models)
        if request.model_digest is not None and request.model_digest != digest:
            raise InputError(f"LocaliseRequest.model_digest {request.model_digest} is not the digest of "
                             f"its models ({digest}, tplfd.bus.messages.model_digest)")
        model = TaskModel.from_dict(request.models, "LocaliseRequest.models")
        with self.lock:
            _put(self.models, digest, model, self.model_capacity)
        return model

    def remember(self, image_id: str, camera: Camera | None, observation: Observation, keep: bool = False) -> None:
        cache, capacity = (self.kept, self.kept_capacity) if keep else (self.images, self.capacity)
        with self.lock:
            self.arriving.pop(image_id, None)
            _put(cache, image_id, (camera, observation), capacity)

    def arrived(self, image_id: str, data: bytes, camera: Camera | None) -> None:
        """An image just received (its encoded bytes), until its features are remembered."""
        with self.lock:
            if self.kept.get(image_id) is not None or self.images.get(image_id) is not None:
                return
            known = self.arriving.get(image_id)   # the features lane may have begun decoding it
            pixels = data if known is None or isinstance(known[0], bytes) else known[0]
            _put(self.arriving, image_id, (pixels, camera), self.capacity)

    def pixels(self, image_id: str, data: bytes) -> np.ndarray:
        """The pixels (H, W, 3) of image ``image_id`` (encoded ``data``), decoded once for both
        lanes while it is arriving: the lane that comes first decodes it, the other waits for
        those pixels (:class:`_Decoding`); an image no longer arriving is decoded here."""
        with self.lock:
            known = self.arriving.get(image_id)
            entry = known[0] if known is not None else None
            if isinstance(entry, np.ndarray):
                return entry
            if isinstance(entry, _Decoding):
                decoding, mine = entry, False
            else:
                decoding, mine = _Decoding(), True
                _put(self.arriving, image_id, (decoding, None if known is None else known[1]), self.capacity)
        if not mine:
            return decoding.result()
        try:
            image = decode_image(data, f"image {image_id}")
        except InputError as error:
            decoding.fail(error)
            raise
        with self.lock:
            known = self.arriving.get(image_id)
            if known is not None and known[0] is decoding:
                self.arriving[image_id] = (image, known[1])
        decoding.done(image)
        return image

    def recall(self, image_id: str) -> tuple[Camera | None, Observation] | None:
        with self.lock:
            return self.kept.get(image_id) or self.images.get(image_id)

    def arriving_image(self, image_id: str) -> tuple[Camera | None, np.ndarray] | None:
        """The camera and decoded pixels (H, W, 3) of an image whose features are not ready (decoded
        once: :meth:`pixels`), or None."""
        with self.lock:
            known = self.arriving.get(image_id)
        if known is None:
            return None
        entry, camera = known
        if isinstance(entry, np.ndarray):
            return camera, entry
        return camera, entry.result() if isinstance(entry, _Decoding) else self.pixels(image_id, entry)

    def restore(self) -> str:
        """The kept images of the store, back in memory; what was restored, in words."""
        if self.store is None:
            return "no store: kept images are not kept across a restart"
        restored = 0
        for meta, features in self.store.load():
            try:
                camera = camera_of(meta, "stored image")
            except InputError as error:
                log.error("vision store: image %s skipped: %s", meta.image_id, error)
                continue
            self.remember(meta.image_id, camera, observation_of(features), keep=True)
            restored += 1
        return f"restored {restored} kept images from {self.store.folder}"


class _Decoding:
    """An arriving image being decoded by one lane: the other lane waits for its pixels rather
    than decode it again (two decodings of one PNG at once took a localisation's decoding from 56
    to 111 ms wall at load 9-11, issue 13)."""

    def __init__(self) -> None:
        self._ready = threading.Event()
        self._image: np.ndarray | None = None
        self._error: InputError | None = None

    def done(self, image: np.ndarray) -> None:
        self._image = image
        self._ready.set()

    def fail(self, error: InputError) -> None:
        self._error = error
        self._ready.set()

    def result(self) -> np.ndarray:
        """The pixels (H, W, 3) once decoded; the decoding's InputError if it failed."""
        self._ready.wait()
        if self._error is not None:
            raise self._error
        return self._image


def camera_of(meta, what: str = "image") -> Camera | None:
    """The camera model a CameraImage (or a stored image's metadata) carries, or None."""
    return Camera.from_dict(meta.camera, f"{what} {meta.image_id}: camera") if meta.camera else None


def _put(cache: collections.OrderedDict, key: str, value, capacity: int) -> None:
    """``cache[key] = value`` as its newest entry, the oldest dropped beyond ``capacity``."""
    cache.pop(key, None)
    cache[key] = value
    while len(cache) > capacity:
        cache.popitem(last=False)


def on_image(sample: RawSample, state: VisionState, keys) -> list[Publication]:
    """A camera image: features + hands, remembered, published on vision/features."""
    meta, data = image_sample(sample)
    # a localisation under way goes first, before the decoding and before the detection: the
    # whole image's detection beside it took a localisation from ~370 to ~600 ms wall (vision's
    # share of the loaded machine split between the two; issue 13)
    state.after_localisations()
    image = state.pixels(meta.image_id, data)
    camera = camera_of(meta)
    state.after_localisations()
    with state.detection():
        observation = image_observation(image, state.config, f"image {meta.image_id}", with_hands=state.hands)
    state.remember(meta.image_id, camera, observation, keep=meta.keep)
    features = features_message(meta.image_id, observation)
    published = [Publication(keys.vision_features(), features)]
    if meta.keep and state.store is not None:
        try:
            state.store.save(meta, features)
        except InputError as error:     # the features still go out; the loss on restart is said
            published.append(Publication(keys.error("vision"), messages.Error(
                service="vision", key=sample.key, reason=str(error), stamp=time.time())))
    return published


def on_image_arrival(sample: RawSample, state: VisionState) -> None:
    """A camera image, on the main lane: remembered undecoded, so that a localisation asked after
    it finds it while the features lane is busy. A bad image is left to :func:`on_image` to report."""
    try:
        meta, data = image_sample(sample)
        camera = camera_of(meta)
    except InputError:
        return
    state.arrived(meta.image_id, data, camera)


def on_localise(request: messages.LocaliseRequest, state: VisionState) -> Answer:
    """Find the frames of the request's model (a TaskModel dict, or the one vision holds under
    ``request.model_digest``: :meth:`VisionState.model`) in the requested image: in the
    whole image's features if they are ready, otherwise in features detected where the model's
    objects are (issue 13: the same poses, without waiting for the whole image's). The reply says
    where the time went (``stages``: model, decode, features, locate). The features lane starts
    no detection while it runs."""
    with state.localisation():
        return _localise(request, state)


def _localise(request: messages.LocaliseRequest, state: VisionState) -> Answer:
    stages = Stages()
    with stages("model"):
        model = state.model(request)
    if request.image is not None:
        with stages("decode"):
            image = decode_image(request.image, f"image {request.image_id}")
        with stages("features"):
            observation = image_observation(image, dataclasses.replace(state.config, detector=model.detector),
                                            f"image {request.image_id}")
        camera = Camera.from_dict(request.camera, "LocaliseRequest.camera") if request.camera else None
        state.remember(request.image_id, camera, observation)
    elif (known := state.recall(request.image_id)) is not None:
        camera, observation = known
    else:
        with stages("decode"):
            arriving = state.arriving_image(request.image_id)
        if arriving is None:
            raise InputError(f"image {request.image_id!r} is not among the last {state.capacity} images "
                             f"seen on camera/image since vision started at {state.started}, nor the last "
                             f"{state.kept_capacity} kept ones (stored: {state.store is not None}); send it "
                             "again or inline in the request")
        (camera, image), observation = arriving, None
    if request.camera:
        camera = Camera.from_dict(request.camera, "LocaliseRequest.camera")
    if observation is None:          # the whole image's features are not ready: where the objects are
        with stages("features"):
            observation = scene_observation(model, image, camera, f"image {request.image_id}")
    with stages("locate"):
        located = localise(model, observation, camera)
    return Answer(messages.LocaliseReply(image_id=request.image_id, frames=frame_poses(model, located),
                                         stages=stages.as_dict()))


def can_yield() -> bool:
    """Whether a thread of this process can be set to SCHED_IDLE and back to SCHED_OTHER (back
    needs CAP_SYS_NICE or an RLIMIT_NICE of 20: ``LimitNICE=20`` in a systemd unit); tried on a
    thread of its own, which ends either way."""
    result: list[bool] = []

    def probe() -> None:
        tid = threading.get_native_id()
        try:
            os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            result.append(True)
        except (OSError, AttributeError):
            result.append(False)
    thread = threading.Thread(target=probe, name="vision-probe")
    thread.start()
    thread.join()
    return result[0]


def warm_up(vision: VisionConfig, hands: bool) -> None:
    """Load the hand detector (a missing model fails here, not per image) and detect once, so that
    the first camera image pays for neither."""
    image = np.random.default_rng(0).integers(0, 256, (96, 128, 3), dtype=np.uint8)
    image_observation(image, vision, "warm-up image", with_hands=hands)


def main(bus_config: BusConfig, vision: VisionConfig, hands: bool = True, store: str | None = None) -> None:
    """Serve vision (images in, features out; ``vision/localise``) until SIGINT / SIGTERM.

    Parameters
    ----------
    bus_config : BusConfig
        Where the bus is (endpoint, mode, cell).
    vision : VisionConfig
        The detector and its settings.
    hands : bool
        Also detect hands in every image.
    store : str or None
        The folder where the camera model and features of kept images are stored (and restored
        at start), so a restarted vision still localises in them; None: in memory only.
    """
    stop = threading.Event()
    stop_on_signals(stop)
    # one OpenCV thread per lane: the two lanes are the parallelism of this 2-core machine's vision
    # (OpenCV's pool, shared by both, runs one lane's work serially while the other holds it), and
    # the localisation's stages then count all of its CPU (tplfd.bus.stages: the calling thread's)
    cv2.setNumThreads(1)
    warm_up(vision, hands)
    state = VisionState(vision, hands, store=None if store is None else VisionStore(pathlib.Path(store)),
                        yielding=can_yield())
    log.info("vision: %s", state.restore())
    if not state.yielding:
        log.warning("vision: the features lane cannot be lowered to SCHED_IDLE and raised again (no "
                    "CAP_SYS_NICE, RLIMIT_NICE below 20): a localisation shares vision's CPU with a "
                    "detection already under way")
    with Service("vision", bus_config, state) as service:
        keys = service.keys
        # latest image wins: under a camera faster than detection, older waiting images are shed
        service.on_message(keys.camera_image(), RawSample, on_image_arrival)
        # the whole image's features on a lane of their own: a localisation does not wait for them
        service.on_message(keys.camera_image(), RawSample, lambda s, st: on_image(s, st, keys),
                           policy=QueuePolicy(latest=1, keep=image_to_keep), lane="features")
        service.on_query(keys.localise(), messages.LocaliseRequest, on_localise)
        service.run_forever(stop)


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--detector", default="sift", help="sift (default), orb or akaze")
    parser.add_argument("--no-hands", action="store_true", help="do not run the hand detector")
    parser.add_argument("--store", default=None, metavar="DIR",
                        help="keep the kept images' features and camera here, restored at start "
                             "(default: in memory only)")


def _serve(config: BusConfig, args: argparse.Namespace) -> None:
    main(config, VisionConfig(detector=args.detector), hands=not args.no_hands, store=args.store)


if __name__ == "__main__":
    run_service("vision", __doc__, _serve, _arguments)
