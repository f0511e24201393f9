"""Vision's kept images on disk: the camera model and the features of every image whose CameraImage
says ``keep`` (a demonstration's scene, a capture to plan in), so that a vision service killed or
restarted still localises in them (the planner asks by image id).

    <store>/<digest>.image.json       the image's CameraImage (its id and camera model)
    <store>/<digest>.features.json    the ImageFeatures vision published for it

Each file is the message's JSON (:mod:`tplfd_services.message_folder`: written whole or not at
all); the features are written first, so an image file always has its features. Not stored: the
pixels (localisation uses the features and the camera only), the images of a stream (not kept:
latest wins). The newest ``capacity`` images are kept, older ones removed.
"""

from __future__ import annotations

import pathlib

from tplfd.bus import messages
from tplfd_services.message_folder import MessageFolder, digest

CAPACITY = 256        # kept images (~1-2 MB of features each)


class VisionStore:
    """Kept images' CameraImage and ImageFeatures in ``folder`` (created when first written)."""

    def __init__(self, folder: pathlib.Path, capacity: int = CAPACITY) -> None:
        self.folder = pathlib.Path(folder)
        self.capacity = capacity
        self._files = MessageFolder(self.folder, "vision store")

    def save(self, meta: messages.CameraImage, features: messages.ImageFeatures) -> None:
        """Store one kept image; the oldest beyond ``capacity`` are removed."""
        name = digest(meta.image_id)
        self._files.write(f"{name}.features.json", features)
        self._files.write(f"{name}.image.json", meta)
        images = sorted(self.folder.glob("*.image.json"), key=lambda p: p.stat().st_mtime_ns)
        for old in images[:max(0, len(images) - self.capacity)]:
            for part in ("image", "features"):
                old.with_name(old.name.replace(".image.", f".{part}.")).unlink(missing_ok=True)

    def load(self) -> list[tuple[messages.CameraImage, messages.ImageFeatures]]:
        """Every stored image with its features, oldest first; a file that does not decode is
        logged and skipped (and kept)."""
        features = {f.image_id: f for _, f in self._files.read("*.features.json", messages.ImageFeatures)}
        images = sorted(self._files.read("*.image.json", messages.CameraImage), key=lambda pm: pm[0].stat().st_mtime_ns)
        return [(meta, features[meta.image_id]) for _, meta in images if meta.image_id in features]
