"""Writing files safely: atomically (a temporary name in the same folder, then a rename)
and into folders that only the current user can write."""

from __future__ import annotations

import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

PRIVATE_MODE = 0o700


@contextmanager
def atomic_file(path: Path, mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on a clean exit it replaces
    ``path`` in one rename, on an error it is removed and ``path`` is left as it was.

    A reader therefore sees either the old file or the complete new one, never a file
    cut short (by a full disk, say). The new file gets the mode a plain ``open`` would
    give it (0666 less the umask), not ``mkstemp``'s 0600.
    """
    path = Path(path)
    handle = tempfile.NamedTemporaryFile(mode, dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".tmp", delete=False)
    try:
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(handle.name, 0o666 & ~umask)
        os.replace(handle.name, path)
    except BaseException:
        Path(handle.name).unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through :func:`atomic_file`."""
    with atomic_file(path, "wb") as handle:
        handle.write(data)


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through :func:`atomic_file`."""
    write_bytes_atomic(path, text.encode("utf-8"))


def private_directory(path: Path, option: str) -> Path:
    """Create ``path`` (and its parents) with mode 0700 if it is missing, and check that
    it is a folder of the current user that nobody else can write.

    Raises:
        ValueError: naming ``option`` if ``path`` is not a folder, belongs to another
            user, or is writable by its group or by others (anyone who can write there
            could plant files that the program then reads as its own).
    """
    path = Path(path).expanduser()
    try:
        path.mkdir(mode=PRIVATE_MODE, parents=True, exist_ok=True)
        info = path.stat()
    except OSError as error:
        raise ValueError(f"{option} {str(path)!r}: cannot create the folder "
                         f"({error.strerror or error})") from None
    if not stat.S_ISDIR(info.st_mode):
        raise ValueError(f"{option} {str(path)!r} is not a folder")
    if info.st_uid != os.getuid():
        raise ValueError(f"{option} {str(path)!r} belongs to another user (uid "
                         f"{info.st_uid}); use a folder of your own")
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise ValueError(f"{option} {str(path)!r} is writable by other users (mode "
                         f"{stat.S_IMODE(info.st_mode):04o}); use a private folder "
                         f"(mode 0700)")
    return path
