"""A folder of bus messages, one JSON file each (docs/messages.md): what a service keeps across a
crash or a restart (the learner's demonstrations, vision's kept images).

Each file is written to a temporary file and renamed, so a kill leaves the previous file or the new
one, never half of one. A file that does not decode is logged and skipped (and kept).
"""

from __future__ import annotations

import hashlib
import logging
import os
import pathlib

from tplfd.bus import messages
from tplfd.errors import InputError

log = logging.getLogger(__name__)


def digest(text: str) -> str:
    """A file name for ``text`` (an image id): 20 hex digits of its SHA-1."""
    return hashlib.sha1(text.encode()).hexdigest()[:20]


class MessageFolder:
    """Messages in ``folder`` (created when first written); ``owner`` names it in errors and logs."""

    def __init__(self, folder: pathlib.Path, owner: str) -> None:
        self.folder = pathlib.Path(folder)
        self.owner = owner

    def write(self, relative: str, message: messages.Message) -> pathlib.Path:
        """Write ``message`` to ``folder/relative``; InputError naming the file if it cannot."""
        return self.write_bytes(relative, messages.encode(message))

    def write_bytes(self, relative: str, data: bytes) -> pathlib.Path:
        """Write ``data`` (e.g. an encoded image) to ``folder/relative``, whole or not at all."""
        path = self.folder / relative
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            partial = path.with_suffix(".partial")
            partial.write_bytes(data)
            os.replace(partial, path)
        except OSError as error:
            raise InputError(f"{self.owner}: cannot write {path}: {error.strerror} (the message is "
                             "kept in memory, but a restart would lose it)") from None
        return path

    def read(self, pattern: str, cls: type[messages.Message],
             besides: str | None = None) -> list[tuple[pathlib.Path, messages.Message]]:
        """The files matching ``pattern`` (in name order; none in the subfolder ``besides``) that
        decode as ``cls``, with their paths."""
        found = []
        for file in sorted(self.folder.glob(pattern)) if self.folder.is_dir() else []:
            if besides is not None and file.parent.name == besides:
                continue
            try:
                found.append((file, messages.decode(file.read_bytes(), cls)))
            except (OSError, InputError) as error:
                log.error("%s: %s skipped: %s", self.owner, file, error)
        return found
