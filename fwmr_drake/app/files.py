"""Writing files safely: atomically (a temporary name in the same folder, then a rename)
and into folders that only the current user can write."""

from __future__ import annotations

import errno
import json
import os
import shutil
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


def private_directory(path: Path, option: str) -> int:
    """Create ``path`` (and its parents) with mode 0700 if it is missing, check that
    neither it nor any folder above it can be changed by another user, and return a
    descriptor of it, opened without following a link, for opening what it holds
    (:func:`open_private`).

    Every folder above must belong to the current user or to root and be writable by
    nobody else, or be sticky (``/tmp``): whoever can write a folder above could swap
    in one of their own. ``path`` itself must belong to the current user and be
    writable by nobody else.

    Raises:
        ValueError: naming ``option`` and the folder at fault.
    """
    path = Path(path).expanduser()
    try:
        path.mkdir(mode=PRIVATE_MODE, parents=True, exist_ok=True)
        real = Path(os.path.realpath(path))
        for folder in reversed(real.parents):
            _require_safe_folder(os.stat(folder), folder, option, own=False)
        descriptor = os.open(real, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW
                             | os.O_CLOEXEC)
    except OSError as error:
        reason = ("not a folder" if error.errno in (errno.ENOTDIR, errno.EEXIST)
                  else f"cannot create or open the folder ({error.strerror or error})")
        raise ValueError(f"{option} {str(path)!r}: {reason}") from None
    try:
        _require_safe_folder(os.fstat(descriptor), path, option, own=True)
    except ValueError:
        os.close(descriptor)
        raise
    return descriptor


def _require_safe_folder(info: os.stat_result, path: Path, option: str, own: bool) -> None:
    """Raise ValueError unless ``info`` is a folder that only the current user (or, for
    a folder above, root, or anyone under a sticky bit) can change."""
    what = f"{option} {str(path)!r}" if own else f"{option}: the folder above {str(path)!r}"
    if not stat.S_ISDIR(info.st_mode):
        raise ValueError(f"{option} {str(path)!r} is not a folder")
    owners = (os.getuid(),) if own else (os.getuid(), 0)
    if info.st_uid not in owners:
        raise ValueError(f"{what} belongs to another user (uid {info.st_uid}); use a "
                         "folder of your own")
    sticky = not own and info.st_mode & stat.S_ISVTX
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH) and not sticky:
        raise ValueError(f"{what} is writable by other users (mode "
                         f"{stat.S_IMODE(info.st_mode):04o}); use a private folder "
                         "(mode 0700)")


def open_private(name: str, folder: int, directory: bool = False) -> int:
    """A descriptor of the file (or, with ``directory``, the folder) ``name`` in the
    private folder ``folder`` (a descriptor), opened without following a link and
    checked to belong to the current user.

    Raises:
        OSError: it is missing, is a link, or cannot be opened.
        PermissionError: it belongs to another user, or a folder is writable by others.
    """
    flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
    descriptor = os.open(name, flags | (os.O_DIRECTORY if directory else 0), dir_fd=folder)
    info = os.fstat(descriptor)
    kind = stat.S_ISDIR if directory else stat.S_ISREG
    problem = ("belongs to another user" if info.st_uid != os.getuid()
               else "is writable by other users" if directory
               and info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
               else None if kind(info.st_mode) else "is not a regular file")
    if problem is not None:
        os.close(descriptor)
        raise PermissionError(errno.EPERM, f"it {problem}")
    return descriptor


def prepare_directory(path, option: str) -> Path:
    """Create the output folder ``path`` if needed and check that files can be written
    in it, before any work is done.

    Raises:
        ValueError: naming ``option``, if ``path`` is empty, is not a folder, or cannot
            be created or written (a read-only or full file system, say).
    """
    if path is None or str(path) == "":
        raise ValueError(f"{option} must name a folder, got an empty path")
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ValueError(f"{option} {str(path)!r} is not a folder") from None
    except OSError as error:
        raise ValueError(f"{option} {str(path)!r}: cannot create the folder "
                         f"({error.strerror or error})") from None
    if not path.is_dir():
        raise ValueError(f"{option} {str(path)!r} is not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-test."):
            pass
    except OSError as error:
        raise ValueError(f"{option} {str(path)!r}: cannot write there "
                         f"({error.strerror or error})") from None
    return path


def prepare_file(path, option: str) -> Path:
    """Check that the output file ``path`` can be written (atomically, by a rename in its
    folder, which is created if needed), before any work is done.

    Raises:
        ValueError: naming ``option``, if ``path`` is empty, ends in a separator, is an
            existing folder or a special file (``/dev/null``: a rename would replace
            the device), or its folder cannot be created or written.
    """
    if path is None or str(path) == "" or str(path).endswith(os.sep):
        raise ValueError(f"{option} must name a file, got {str(path)!r}")
    path = Path(path)
    if path.exists() or path.is_symlink():
        mode = path.lstat().st_mode
        if stat.S_ISDIR(mode):
            raise ValueError(f"{option} {str(path)!r} is a folder, not a file")
        if not (stat.S_ISREG(mode) or stat.S_ISLNK(mode)):
            raise ValueError(f"{option} {str(path)!r} is not a regular file")
    prepare_directory(path.parent, option)
    return path


MANIFEST = ".fwmr-run.json"   # the files that the run in a folder wrote
STAGING_PREFIX = ".staging-"  # the hidden folder a run's files wait in until it is done
#: The kinds of file a run writes; a run folder holds, and removes, no other.
OUTPUT_SUFFIXES = (".csv", ".html", ".json", ".md", ".png", ".yaml")


class RunFolder:
    """One run's output folder, written as a unit.

    The run writes its files (through :meth:`path`) into a hidden staging folder inside
    the output folder (named after the process, so that a later run removes it if its
    process died); :meth:`finish` renames each into place, removes the files that an
    earlier run wrote there (listed in its :data:`MANIFEST`) and this one did not, and
    records this run's files. A run that fails calls :meth:`discard`, which leaves the
    earlier run's files as they were and nothing of its own, not even the folders it
    created. Files the program did not write are never touched: a manifest counts
    only if it is the current user's and nobody else can write it, and it removes only
    the current user's files of the program's kinds (:data:`OUTPUT_SUFFIXES`). As a
    context manager it finishes on success and discards on any exception.
    """

    def __init__(self, directory, option: str = "--out") -> None:
        self._created = _missing_folders(Path(directory)) if str(directory) else []
        self.directory = prepare_directory(directory, option)
        self.written: list[str] = []
        self._staging: Path | None = None
        _sweep_staging(self.directory)

    def __enter__(self) -> "RunFolder":
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        if exc_type is None:
            self.finish()
        else:
            self.discard()

    @contextmanager
    def discarded_on_error(self) -> Iterator["RunFolder"]:
        """A block (the run before its files are written, say) after whose exception,
        an interrupt included, the folder is discarded."""
        try:
            yield self
        except BaseException:
            self.discard()
            raise

    def path(self, name: str) -> Path:
        """Where to write the file ``name`` of this run (in the staging folder)."""
        if not _is_output_name(name):
            raise ValueError(f"a run's file must be a plain file name ending in one of "
                             f"{', '.join(OUTPUT_SUFFIXES)}, got {name!r}")
        if self._staging is None:
            self._staging = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-",
                                                  dir=self.directory))
        if name not in self.written:
            self.written.append(name)
        return self._staging / name

    def finish(self) -> None:
        """Move this run's files into place, all or none, then remove the earlier run's
        leftovers and record this run's files.

        Raises:
            ValueError: if a file's place holds something other than a regular file
                (nothing is moved then).
            OSError: if a rename fails; the files already moved are moved back.
        """
        staged = [name for name in self.written if (self._staging / name).exists()]
        for name in staged:
            target = self.directory / name
            if target.is_symlink() or (target.exists() and not target.is_file()):
                self.discard()
                raise ValueError(f"{target} is not a regular file; the run's files were "
                                 "not written")
        previous = self._staging / ".previous" if staged else None
        moved: list[tuple[str, bool]] = []   # (name, an earlier file was set aside)
        try:
            if previous is not None:
                previous.mkdir()
            for name in staged:
                target = self.directory / name
                had = target.exists()
                if had:
                    os.replace(target, previous / name)
                moved.append((name, had))
                os.replace(self._staging / name, target)
        except BaseException:
            for name, had in reversed(moved):
                if had:
                    os.replace(previous / name, self.directory / name)
                elif not (self._staging / name).exists():
                    (self.directory / name).unlink(missing_ok=True)
            self.discard()
            raise
        manifest = self.directory / MANIFEST
        for name in _trusted_listing(manifest):
            if name not in self.written:
                _remove_own_file(self.directory / name)
        write_text_atomic(manifest, json.dumps(sorted(self.written)) + "\n")
        self._remove_staging()

    def discard(self) -> None:
        """After a failed run: drop its staged files, and the folders this run created
        if nothing else is in them."""
        self._remove_staging()
        for folder in reversed(self._created):
            try:
                folder.rmdir()
            except OSError:   # not empty, or gone: keep what is there
                break

    def _remove_staging(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None


def _missing_folders(path: Path) -> list[Path]:
    """The folders of ``path`` that do not exist yet, outermost first."""
    missing = []
    while not path.exists() and path != path.parent:
        missing.append(path)
        path = path.parent
    return missing[::-1]


def _is_output_name(name) -> bool:
    return (isinstance(name, str) and name == Path(name).name and name != MANIFEST
            and not name.startswith(".") and name.endswith(OUTPUT_SUFFIXES))


def _is_own(info: os.stat_result) -> bool:
    return info.st_uid == os.getuid() and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def _trusted_listing(manifest: Path) -> list[str]:
    """The output names in ``manifest`` if it is the current user's regular file that
    nobody else can write (another user's could list your files for removal); anything
    else in it is ignored, so that a doctored manifest cannot remove files elsewhere."""
    try:
        descriptor = os.open(manifest, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return []
    with os.fdopen(descriptor, "rb") as handle:
        info = os.fstat(descriptor)
        if not (stat.S_ISREG(info.st_mode) and _is_own(info)) or info.st_size > 1 << 20:
            return []
        try:
            names = json.loads(handle.read())
        except ValueError:
            return []
    return [name for name in names if _is_output_name(name)] if isinstance(names, list) \
        else []


def _remove_own_file(path: Path) -> None:
    """Remove ``path`` if it is a regular file of the current user's (never a link)."""
    try:
        info = path.lstat()
    except OSError:
        return
    if stat.S_ISREG(info.st_mode) and info.st_uid == os.getuid():
        path.unlink(missing_ok=True)


def _sweep_staging(directory: Path) -> None:
    """Remove the staging folders of runs whose process is gone (killed, or stopped by
    a full disk before it could clean up), if they are the current user's."""
    for entry in directory.glob(f"{STAGING_PREFIX}*"):
        pid = entry.name.removeprefix(STAGING_PREFIX).split("-", 1)[0]
        try:
            info = entry.lstat()
        except OSError:
            continue
        if not (stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid()):
            continue
        if pid.isdigit() and (int(pid) == os.getpid() or _alive(int(pid))):
            continue
        shutil.rmtree(entry, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # another user's process
        return True
    return True
