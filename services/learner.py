"""The learner service: collects demonstrations, trains a task on request, publishes the model.

    python -m tplfd_services.learner --models models/

Subscribes ``demo/<task>/<n>`` (Demonstration: image id + path) and ``vision/features`` (what the
vision service saw in each image). Answers ``learner/train`` (TrainRequest) by running the teach
flow (grouping, TP-GMM, relevance; ``tplfd.teach_flow.teach_from_observations``), saves the model as
``<models>/<task>.model.json``, publishes it on ``learner/model/<task>`` (Model) and progress on
``learner/progress``. Models already in ``--models`` are published at start.

Every demonstration, and the features of its image, is also stored in ``<models>/demonstrations``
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
from tplfd.bus.service import Answer, Publication, Service, run_service, stop_on_signals
from tplfd.bus.session import BusConfig
from tplfd.errors import InputError
from tplfd.model import saved_models
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import teach_from_observations
from tplfd.vision.camera import Camera
from tplfd_services import learner_store
from tplfd_services.convert import observation_of
from tplfd_services.learner_store import LearnerStore

log = logging.getLogger(__name__)


@dataclasses.dataclass
class LearnerState:
    """Demonstrations by task and index, features by image id, where models are saved."""

    models_dir: pathlib.Path
    demos: dict[str, dict[int, messages.Demonstration]] = dataclasses.field(default_factory=dict)
    features: dict[str, messages.ImageFeatures] = dataclasses.field(default_factory=dict)
    features_capacity: int = 32      # features kept of images no demonstration refers to (~1.5 MB each)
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
        held = ", ".join(f"{task} {sorted(held)}" for task, held in sorted(self.demos.items())) or "none"
        return (f"restored from {self.store.folder}: {len(demos)} demonstrations ({held}), features of "
                f"{len(features)} of their images")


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


def on_features(features: messages.ImageFeatures, state: LearnerState) -> None:
    """Keep the features of an image: those of the demonstrations' images always, of the others
    the latest ``state.features_capacity`` (an image stream must not fill the memory)."""
    state.features.pop(features.image_id, None)
    state.features[features.image_id] = features
    needed = {demo.image_id for held in state.demos.values() for demo in held.values()}
    if state.store is not None and features.image_id in needed:
        state.store.save_features(features)
    spare = [image_id for image_id in state.features if image_id not in needed]
    for image_id in spare[:max(0, len(spare) - state.features_capacity)]:
        del state.features[image_id]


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
    observations = [observation_of(state.features[d.image_id]) for d in demos]
    progress = state.progress(request.task) if state.progress else None
    model, report = teach_from_observations(observations, [d.array() for d in demos], camera,
                                            config, task=request.task, progress=progress)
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
    """Serve until SIGINT / SIGTERM."""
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
