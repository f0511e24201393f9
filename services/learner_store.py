"""The learner's store on disk: its demonstrations and the features of their images, so that a
crashed or restarted learner goes on with what it had received.

    <models>/demonstrations/<task>/<index>.json      the Demonstration message, as received
    <models>/demonstrations/features/<digest>.json    the ImageFeatures of a demonstration's image

Each file is the message's JSON (docs/messages.md), written to a temporary file and renamed, so a
kill leaves the previous file or the new one, never half of one. What is not stored: features of
images no demonstration refers to (the vision service sends them again for a new image), models
in training (a train request cut by a crash is answered by nobody; ask again).
"""

from __future__ import annotations

import hashlib
import logging
import os
import pathlib

from tplfd.bus import messages
from tplfd.errors import InputError

log = logging.getLogger(__name__)
FOLDER = "demonstrations"


class LearnerStore:
    """Demonstrations and features in ``folder`` (created when first written)."""

    def __init__(self, folder: pathlib.Path) -> None:
        self.folder = pathlib.Path(folder)

    def save_demonstration(self, demo: messages.Demonstration) -> None:
        self._write(self.folder / demo.task / f"{demo.index}.json", demo)

    def save_features(self, features: messages.ImageFeatures) -> None:
        digest = hashlib.sha1(features.image_id.encode()).hexdigest()[:20]
        self._write(self.folder / "features" / f"{digest}.json", features)

    def load(self) -> tuple[list[messages.Demonstration], list[messages.ImageFeatures]]:
        """Everything stored; a file that does not decode is logged and skipped (and kept)."""
        demos = [m for m in self._read("*/*.json", messages.Demonstration) if m is not None]
        features = [m for m in self._read("features/*.json", messages.ImageFeatures) if m is not None]
        return demos, features

    def _read(self, pattern: str, cls: type[messages.Message]) -> list:
        found = []
        for file in sorted(self.folder.glob(pattern)) if self.folder.is_dir() else []:
            if file.parent.name == "features" and cls is messages.Demonstration:
                continue
            try:
                found.append(messages.decode(file.read_bytes(), cls))
            except (OSError, InputError) as error:
                log.error("learner store: %s skipped: %s", file, error)
        return found

    @staticmethod
    def _write(path: pathlib.Path, message: messages.Message) -> None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            partial = path.with_suffix(".partial")
            partial.write_bytes(messages.encode(message))
            os.replace(partial, path)
        except OSError as error:
            raise InputError(f"learner store: cannot write {path}: {error.strerror} (the message is "
                             "kept in memory, but a restart would lose it)") from None
