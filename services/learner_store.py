"""The learner's store on disk: its demonstrations and the features of their images, so that a
crashed or restarted learner goes on with what it had received.

    <models>/demonstrations/<task>/<index>.json      the Demonstration message, as received
    <models>/demonstrations/features/<digest>.json    the ImageFeatures of a demonstration's image

Each file is the message's JSON (:mod:`tplfd_services.message_folder`: written whole or not at
all). What is not stored: features of images no demonstration refers to (the vision service sends
them again for a new image), models in training (a train request cut by a crash is answered by
nobody; ask again).
"""

from __future__ import annotations

import pathlib

from tplfd.bus import messages
from tplfd_services.message_folder import MessageFolder, digest

FOLDER = "demonstrations"


class LearnerStore:
    """Demonstrations and features in ``folder`` (created when first written)."""

    def __init__(self, folder: pathlib.Path) -> None:
        self.folder = pathlib.Path(folder)
        self._files = MessageFolder(self.folder, "learner store")

    def save_demonstration(self, demo: messages.Demonstration) -> None:
        self._files.write(f"{demo.task}/{demo.index}.json", demo)

    def save_features(self, features: messages.ImageFeatures) -> None:
        self._files.write(f"features/{digest(features.image_id)}.json", features)

    def load(self) -> tuple[list[messages.Demonstration], list[messages.ImageFeatures]]:
        """Everything stored; a file that does not decode is logged and skipped (and kept)."""
        demos = [m for _, m in self._files.read("*/*.json", messages.Demonstration, besides="features")]
        features = [m for _, m in self._files.read("features/*.json", messages.ImageFeatures)]
        return demos, features
