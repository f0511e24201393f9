"""The files of one recording: ``NAME.mcap``, then ``NAME_1.mcap``, ``NAME_2.mcap``, ...

A recorder never overwrites a file. Each file it opens is the next free one of the series of its
``--out`` name: a restarted recorder (killed, out of memory, relaunched), a second ``tplfd record
--out NAME.mcap``, a rotation by size or time and a recording that starts again after a write
failure all go on in a new file of the same series. Files are created exclusively (``O_EXCL``), so
not even two recorders racing for a name overwrite each other. The file being written holds an
exclusive advisory lock (``flock``) until it is closed or its process dies, so that no one
recovers a file a live recorder still writes (:func:`in_use`).
"""

from __future__ import annotations

import fcntl
import pathlib
import re
from typing import BinaryIO


def _index(path: pathlib.Path, stem: str) -> int | None:
    """0 for ``stem.mcap``, n for ``stem_n.mcap``, None for a file of another series."""
    match = re.fullmatch(rf"{re.escape(stem)}(?:_(\d+))?\.mcap", path.name)
    if match is None:
        return None
    return int(match.group(1)) if match.group(1) else 0


def series_files(out: str | pathlib.Path) -> list[pathlib.Path]:
    """The existing files of the series of ``out`` in series order."""
    out = pathlib.Path(out)
    if not out.parent.is_dir():
        return []
    indexed = [(_index(p, out.stem), p) for p in out.parent.iterdir()]
    return [p for i, p in sorted((i, p) for i, p in indexed if i is not None)]


def file_name(out: str | pathlib.Path, index: int) -> pathlib.Path:
    """File ``index`` of the series of ``out`` (0: ``out`` itself)."""
    out = pathlib.Path(out)
    return out if index == 0 else out.with_name(f"{out.stem}_{index}.mcap")


def create_next(out: str | pathlib.Path) -> tuple[pathlib.Path, BinaryIO]:
    """Create the next file of the series of ``out`` (after the last existing one) and open it for
    writing; (path, stream). Raises OSError if the folder cannot be written."""
    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    existing = series_files(out)
    index = 0 if not existing else _index(existing[-1], out.stem) + 1
    while True:
        path = file_name(out, index)
        try:
            stream = open(path, "xb")
        except FileExistsError:   # created meanwhile by someone else: the next one
            index += 1
            continue
        fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)   # a new file: nobody else holds it
        return path, stream


def in_use(path: str | pathlib.Path) -> bool:
    """Whether a live recorder writes ``path`` (it holds the file's lock)."""
    try:
        with open(path, "rb") as stream:
            fcntl.flock(stream.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    return False
