"""The learner service: collects demonstrations, trains a task on request, publishes the model.

    python -m tplfd_services.learner --models models/

Subscribes ``demo/<task>/<n>`` (Demonstration: image id + path), ``vision/features`` (what the
vision service saw in each image) and ``camera/image`` (the images whose CameraImage says ``keep``,
a demonstration's scene among them: the outline frames of parts without texture are segmented
from all of a task's demonstration images together, against the table's look learnt from them,
so here and not image by image in vision). Answers ``learner/train`` (TrainRequest) by running the
teach flow (outline frames, grouping, TP-GMM, relevance;
``tplfd.teach_flow.teach_from_observations``, as ``tplfd teach`` does in one process), saves the model as
``<models>/<task>.model.json``, publishes it on ``learner/model/<task>`` (Model) and progress on
``learner/progress``. Models already in ``--models`` are published at start.

Every demonstration, and the features and the image of its scene, is also stored in ``<models>/demonstrations``
(:mod:`tplfd_services.learner_store`): a learner killed and restarted reloads them and trains as
before; it says at start what it restored.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import threading
import pathlib
import time

import numpy as np

from tplfd.bus import messages
from tplfd.bus.service import Answer, Publication, QueuePolicy, Service, run_service, stop_on_signals
from tplfd.bus.session import BusConfig, RawSample, image_sample, image_to_keep
from tplfd.errors import InputError
from tplfd.model import saved_models
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import teach_from_observations
from tplfd.vision.camera import Camera
from tplfd.vision.image import decode_image
from tplfd_services import learner_store
from tplfd_services.convert import observation_of
from tplfd_services.learner_store import LearnerStore

log = logging.getLogger(__name__)


@dataclasses.dataclass
class LearnerState:
    """Demonstrations by task and index, features and encoded images (encoding, bytes) by image
    id, where models are saved."""

    models_dir: pathlib.Path
    demos: dict[str, dict[int, messages.Demonstration]] = dataclasses.field(default_factory=dict)
    features: dict[str, messages.ImageFeatures] = dataclasses.field(default_factory=dict)
    images: dict[str, tuple[str, bytes]] = dataclasses.field(default_factory=dict)
    features_capacity: int = 32      # features kept of images no demonstration refers to (~1.5 MB each)
    images_capacity: int = 8         # kept images no demonstration refers to yet (~1 MB each)
    progress: object = None          # callable(task) -> progress callback, set by main
    store: LearnerStore | None = None

    def restore(self) -> str:
        """Load the store's demonstrations and features; returns what was restored, in words."""
        if self.store is None:
            return "no store"
        demos, features = self.store.load()
        for demo in demos:
            self.demos.setdefault(demo.task, {})[demo.index] = demo
        self.features.update((f.image_id, f) for f in features)
        self.images.update(self.store.load_images(self.needed()))
        held = ", ".join(f"{task} {sorted(held)}" for task, held in sorted(self.demos.items())) or "none"
        return (f"restored from {self.store.folder}: {len(demos)} demonstrations ({held}), features of "
                f"{len(features)} of their images, {len(self.images)} of the images themselves")

    def needed(self) -> set[str]:
        """The image ids the demonstrations held refer to."""
        return {demo.image_id for held in self.demos.values() for demo in held.values()}


def keep_latest(cache: dict, image_id: str, value, needed: set[str], capacity: int) -> None:
    """Put ``value`` last in ``cache``; of the entries no demonstration ``needed``, only the
    latest ``capacity`` stay (an image stream must not fill the memory)."""
    cache.pop(image_id, None)
    cache[image_id] = value
    spare = [key for key in cache if key not in needed]
    for key in spare[:max(0, len(spare) - capacity)]:
        del cache[key]


def on_demonstration(demo: messages.Demonstration, state: LearnerState) -> None:
    """Keep a demonstration (a later one with the same task and index replaces it)."""
    path = demo.array()
    if len(path) < 2 or not np.all(np.isfinite(path)):
        raise InputError(f"demonstration {demo.task}/{demo.index}: path must be a finite (T>=2, 5) array "
                         f"of t, x, y, z, g, got shape {path.shape}")
    if demo.camera is None:
        raise InputError(f"demonstration {demo.task}/{demo.index} has no camera (image_to_table, table_z)")
    state.demos.setdefault(demo.task, {})[demo.index] = demo
    if state.store is not None:
        state.store.save_demonstration(demo)
        if demo.image_id in state.features:
            state.store.save_features(state.features[demo.image_id])
        if demo.image_id in state.images:
            state.store.save_image(demo.image_id, *state.images[demo.image_id])


def on_features(features: messages.ImageFeatures, state: LearnerState) -> None:
    """Keep the features of an image: those of the demonstrations' images always, of the others
    the latest ``state.features_capacity``."""
    needed = state.needed()
    keep_latest(state.features, features.image_id, features, needed, state.features_capacity)
    if state.store is not None and features.image_id in needed:
        state.store.save_features(features)


def on_image(sample: RawSample, state: LearnerState) -> None:
    """Keep the encoded bytes of a camera image whose CameraImage says ``keep`` (a demonstration's
    scene; a stream's images are not kept): those of the demonstrations' images always, of the
    others the latest ``state.images_capacity``. Decoded only to train."""
    meta, data = image_sample(sample)
    if not meta.keep:
        return
    needed = state.needed()
    keep_latest(state.images, meta.image_id, (meta.encoding, data), needed, state.images_capacity)
    if state.store is not None and meta.image_id in needed:
        state.store.save_image(meta.image_id, meta.encoding, data)


def on_train(request: messages.TrainRequest, state: LearnerState, keys) -> Answer:
    """Train ``request.task`` from the demonstrations held (or those of ``request.indices``)."""
    held = state.demos.get(request.task, {})
    if not held:
        known = sorted(state.demos) or "none"
        raise InputError(f"no demonstrations of task {request.task!r} received (tasks held: {known})")
    indices = sorted(held) if request.indices is None else list(request.indices)
    missing = [i for i in indices if i not in held]
    if missing:
        raise InputError(f"task {request.task!r}: demonstrations {missing} not received (held: {sorted(held)})")
    demos = [held[i] for i in indices]
    unseen = [d.image_id for d in demos if d.image_id not in state.features]
    if unseen:
        raise InputError(f"task {request.task!r}: no features of images {unseen} from the vision service "
                         "(is it running? did it see the images on camera/image?)")
    config = TeachConfig.from_tables(request.config)
    camera = Camera.from_dict(demos[0].camera, f"demonstration {request.task}/{indices[0]}: camera")
    images = {d.image_id: decode_image(state.images[d.image_id][1], f"image {d.image_id}")
              for d in demos if config.outline_frames and d.image_id in state.images}
    observations = [observation_of(state.features[d.image_id], images.get(d.image_id)) for d in demos]
    progress = state.progress(request.task) if state.progress else None
    model, report = teach_from_observations(observations, [d.array() for d in demos], camera,
                                            config, task=request.task, progress=progress)
    without = [d.image_id for d in demos if d.image_id not in images]
    if config.outline_frames and without:     # taught from keypoints alone: said in the reply
        report.warnings.append(f"no outline frames: the images {without} were not received on camera/image "
                               "(the learner keeps those whose CameraImage says keep)")
        log.warning("%s", report.warnings[-1])
    state.models_dir.mkdir(parents=True, exist_ok=True)
    model.save(state.models_dir / f"{request.task}.model.json")
    model_key = keys.learner_model(request.task)
    published = messages.Model(task=request.task, model=model.to_dict(), stamp=time.time())
    return Answer(messages.TrainReply(task=request.task, model_key=model_key, n_demonstrations=len(demos),
                                      summary=report.to_dict()),
                  publish=[Publication(model_key, published)])


def saved_model_publications(models_dir: pathlib.Path, keys) -> list[Publication]:
    """The models already in ``models_dir``, as publications on their keys."""
    return [Publication(keys.learner_model(model.task),
                        messages.Model(task=model.task, model=model.to_dict(), stamp=file.stat().st_mtime))
            for file, model in saved_models(models_dir)]


def main(bus_config: BusConfig, models_dir: pathlib.Path) -> None:
    """Serve the learner (demonstrations, features and images in; ``learner/train``) until SIGINT / SIGTERM.

    Parameters
    ----------
    bus_config : BusConfig
        Where the bus is (endpoint, mode, cell).
    models_dir : pathlib.Path
        Where models are written (and its store of demonstrations and features, restored at
        start); the saved models are published at start.
    """
    stop = threading.Event()
    stop_on_signals(stop)
    state = LearnerState(models_dir, store=LearnerStore(models_dir / learner_store.FOLDER))
    restored = state.restore()
    log.info("learner: %s", restored)
    with Service("learner", bus_config, state) as service:
        keys = service.keys
        state.progress = service.progress_callback
        if state.demos:    # something to go on with: said on the bus too (and recorded)
            state.progress("all")("restore", 1, 1, restored)
        service.on_message(keys.demos(), messages.Demonstration, on_demonstration)
        service.on_message(keys.vision_features(), messages.ImageFeatures, on_features)
        # a stream's images are shed while a train runs; a demonstration's scene (keep) never
        service.on_message(keys.camera_image(), RawSample, on_image,
                           policy=QueuePolicy(latest=1, keep=image_to_keep))
        service.on_query(keys.train(), messages.TrainRequest, lambda r, s: on_train(r, s, keys))
        service.publish(saved_model_publications(models_dir, keys))
        service.run_forever(stop)


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--models", type=pathlib.Path, default=pathlib.Path("models"),
                        help="folder of the trained models (default ./models)")


def _serve(config: BusConfig, args: argparse.Namespace) -> None:
    main(config, args.models)


if __name__ == "__main__":
    run_service("learner", __doc__, _serve, _arguments)
