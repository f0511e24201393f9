"""Output files of the commands, checked before the work that fills them (a model after 30 s of
training must not be lost to a folder that does not exist)."""

from __future__ import annotations

import os
import pathlib

from tplfd.errors import InputError


def check_output_file(path: str | pathlib.Path | None, what: str,
                      create_folder: bool = False) -> pathlib.Path | None:
    """``path`` as a Path once it is known that a file can be written there (None passes).

    create_folder : create a missing folder now (for commands that write into a new folder)
    Raises InputError naming ``what`` and the path: its folder does not exist (or cannot be
    created) or is not writable, or the path is a folder.
    """
    if path is None:
        return None
    path = pathlib.Path(path)
    folder = path.parent
    if path.is_dir():
        raise InputError(f"{what} {path}: is a folder, not a file")
    if create_folder:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise InputError(f"{what} {path}: cannot create the folder {folder}: {error.strerror}") from None
    if not folder.is_dir():
        raise InputError(f"{what} {path}: the folder {folder} does not exist (create it first)")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise InputError(f"{what} {path}: not writable")
    return path
