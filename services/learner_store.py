"""The learner's store on disk: its demonstrations and the features of their images, so that a
crashed or restarted learner goes on with what it had received.

    <models>/demonstrations/<task>/<index>.json      the Demonstration message, as received
    <models>/demonstrations/features/<digest>.json    the ImageFeatures of a demonstration's image
    <models>/demonstrations/images/<digest>.png|.jpg  the image itself, as received (outline frames)

Each file is the message's JSON or the image's bytes (:mod:`tplfd_services.message_folder`: written
whole or not at all). What is not stored: features of images no demonstration refers to (the vision service sends
them again for a new image), models in training (a train request cut by a crash is answered by
nobody; ask again).
"""

from __future__ import annotations

import pathlib

from tplfd.bus import messages
from tplfd_services.message_folder import MessageFolder, digest

FOLDER = "demonstrations"
IMAGE_SUFFIX = {"image/png": ".png", "image/jpeg": ".jpg"}


class LearnerStore:
    """Demonstrations and features in ``folder`` (created when first written)."""

    def __init__(self, folder: pathlib.Path) -> None:
        self.folder = pathlib.Path(folder)
        self._files = MessageFolder(self.folder, "learner store")

    def save_demonstration(self, demo: messages.Demonstration) -> None:
        self._files.write(f"{demo.task}/{demo.index}.json", demo)

    def save_features(self, features: messages.ImageFeatures) -> None:
        self._files.write(f"features/{digest(features.image_id)}.json", features)

    def save_image(self, image_id: str, encoding: str, data: bytes) -> None:
        """An encoded image (``encoding`` image/png or image/jpeg) of a demonstration."""
        self._files.write_bytes(f"images/{digest(image_id)}{IMAGE_SUFFIX[encoding]}", data)

    def load_images(self, image_ids) -> dict[str, tuple[str, bytes]]:
        """The stored images among ``image_ids``: image id -> (encoding, bytes)."""
        found = {}
        for image_id in image_ids:
            for encoding, suffix in IMAGE_SUFFIX.items():
                file = self.folder / "images" / f"{digest(image_id)}{suffix}"
                if file.is_file():
                    found[image_id] = (encoding, file.read_bytes())
        return found

    def load(self) -> tuple[list[messages.Demonstration], list[messages.ImageFeatures]]:
        """Everything stored; a file that does not decode is logged and skipped (and kept)."""
        demos = [m for _, m in self._files.read("*/*.json", messages.Demonstration, besides="features")]
        features = [m for _, m in self._files.read("features/*.json", messages.ImageFeatures)]
        return demos, features
