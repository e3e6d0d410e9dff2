"""The results cache: data, not code.

An entry is one ``.npz`` file, read with ``allow_pickle=False``, so loading it can never
run code. It holds a JSON document, the member ``entry``, and the result's numeric
arrays, each a member of its own. The document records the entry's full key (:func:`
cache_key`: the task's type and parameters, the hash of the code that computes results,
the hash of the model files, and the Python, Drake and numpy versions) and the result
as plain data, arrays referred to by member name.

A load checks the key it finds against the one it wants, so an entry copied over
another key's file is never served, and hands the data to the task's own schema check
(``decode_result``). An entry that fails to parse, has the wrong key or fails its
schema is recomputed and rewritten, with a one-line warning that names the file.

The cache folder is created with mode 0700 and must belong to the current user and be
writable by nobody else, as must every folder above it (or be sticky), and its entries
must belong to the current user (:func:`fwmr_drake.app.files.private_directory`):
whoever can write there could plant entries. By default it is ``$XDG_CACHE_HOME/fwmr-drake``, or
``~/.cache/fwmr-drake``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import sys
import weakref
import zipfile
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np
from tqdm import tqdm

import fwmr_drake
from fwmr_drake.app.files import open_private, private_directory
from fwmr_drake.core.validation import message_line
from fwmr_drake.drake.multibody import models

FORMAT = 1                    # the entry layout; bump it when the layout changes
MAX_ENTRY_BYTES = 1 << 28     # the largest entry read: one task's result, a few runs' logs
MAX_DOCUMENT_BYTES = 1 << 24  # its JSON document: the key and the result's plain data
ARRAY = "__array__"           # the JSON object {"__array__": member} stands for an array
# Modules that only present results; editing them keeps the cache valid.
PRESENTATION_ONLY = ("app", "viz")


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/fwmr-drake`` if that variable holds an absolute path (as the XDG
    specification requires), else ``~/.cache/fwmr-drake``."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if os.path.isabs(base) else Path.home() / ".cache"
    return root / "fwmr-drake"


def _tree_digest(root: Path, files) -> str:
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


@lru_cache(maxsize=1)
def code_version() -> str:
    """A hash of the package sources that compute results."""
    root = Path(fwmr_drake.__file__).parent
    return _tree_digest(root, (
        path for path in root.rglob("*.py")
        if not any(path.relative_to(root).as_posix() == skip
                   or path.relative_to(root).as_posix().startswith(skip + "/")
                   for skip in PRESENTATION_ONLY)))


def models_version(directory: Path | None = None) -> str:
    """A hash of every file of the model package (the SDF files and ``package.xml``),
    ``directory`` defaulting to the one the multibody parser loads."""
    root = Path(directory) if directory is not None else models.MODELS_PACKAGE_XML.parent
    return _tree_digest(root, (path for path in root.rglob("*")
                               if path.is_file() and "__pycache__" not in path.parts))


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "not installed"


@lru_cache(maxsize=1)
def versions() -> dict:
    """The versions of what the results depend on besides the package's own files."""
    return {"python": platform.python_version(), "drake": _version("drake"),
            "numpy": np.__version__}


def cache_key(task, models: str | None = None) -> dict:
    """The full key of ``task``'s entry: everything its result depends on.

    The parameters are the task's ``repr``: for frozen dataclasses of numbers, strings
    and tuples it spells out every field, floats with round-trip precision.
    """
    return {"format": FORMAT,
            "task": f"{type(task).__module__}.{type(task).__qualname__}",
            "parameters": repr(task),
            "code": code_version(),
            "models": models if models is not None else models_version(),
            "versions": versions()}


def key_digest(key: dict) -> str:
    """The SHA-256 of a key, which names its entry's file."""
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


# --------------------------------------------------------------------------- codec


def encode(value, arrays: dict[str, np.ndarray]):
    """``value`` (None, bools, numbers, strings, lists, tuples, dicts with string keys
    and numeric numpy arrays, nested) as a JSON tree; arrays go into ``arrays``."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise TypeError(f"cannot cache an array of dtype {value.dtype}")
        name = f"a{len(arrays)}"
        arrays[name] = value
        return {ARRAY: name}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value) or ARRAY in value:
            raise TypeError(f"cannot cache a dict with keys {list(value)!r}")
        return {k: encode(v, arrays) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [encode(item, arrays) for item in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"cannot cache a {type(value).__name__}")


def decode(tree, arrays):
    """The inverse of :func:`encode` (tuples come back as lists)."""
    if isinstance(tree, dict):
        if set(tree) == {ARRAY}:
            return arrays[tree[ARRAY]]
        return {k: decode(v, arrays) for k, v in tree.items()}
    if isinstance(tree, list):
        return [decode(item, arrays) for item in tree]
    return tree


class InvalidEntry(ValueError):
    """A cache entry that cannot be served; the message says why."""


class ResultCache:
    """Entries under ``directory/<xx>/<digest>.npz``, one per task.

    A task that is cached provides ``encode_result(result)``, its result as data that
    :func:`encode` takes, and ``decode_result(data)``, which rebuilds the result from
    that data and raises ``ValueError`` if the data does not fit its schema.

    The folder is checked and opened once, on construction
    (:func:`~fwmr_drake.app.files.private_directory`); its subfolders and entries are
    opened relative to it, never through a link, and only if they belong to the
    current user (an entry of another user's is ignored and recomputed).
    """

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory).expanduser()
        self._folder = private_directory(self.directory, "--cache")
        weakref.finalize(self, os.close, self._folder)
        self._models = models_version()

    def path(self, task) -> Path:
        digest = key_digest(cache_key(task, self._models))
        return self.directory / digest[:2] / f"{digest}.npz"

    def load(self, task, missing):
        """``task``'s cached result, or ``missing`` if there is none that fits."""
        path = self.path(task)
        try:
            folder = open_private(path.parent.name, self._folder, directory=True)
            try:
                descriptor = open_private(path.name, folder)
            finally:
                os.close(folder)
            with os.fdopen(descriptor, "rb") as handle:
                return task.decode_result(_read_entry(handle, cache_key(task, self._models)))
        except FileNotFoundError:
            return missing
        except Exception as error:   # whatever the file holds, it is only recomputed
            _warn(f"ignoring the cache entry {path}: {_reason(error)}; recomputing it")
            return missing

    def store(self, task, result) -> None:
        """Write ``task``'s entry atomically (a temporary file beside it, then a rename,
        both relative to the opened folder); a failed write leaves nothing behind and
        only warns (the run's results do not depend on it)."""
        path = self.path(task)
        arrays: dict[str, np.ndarray] = {}
        document = {"key": cache_key(task, self._models),
                    "data": encode(task.encode_result(result), arrays)}
        temporary = f".{path.name}.{os.getpid()}.tmp"
        folder = None
        try:
            try:
                os.mkdir(path.parent.name, mode=0o700, dir_fd=self._folder)
            except FileExistsError:
                pass
            folder = open_private(path.parent.name, self._folder, directory=True)
            descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL
                                 | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600, dir_fd=folder)
            try:
                with os.fdopen(descriptor, "wb") as handle:
                    np.savez(handle, entry=np.array(json.dumps(document)), **arrays)
                    handle.flush()
                    os.fsync(handle.fileno())
                os.replace(temporary, path.name, src_dir_fd=folder, dst_dir_fd=folder)
            except BaseException:
                os.unlink(temporary, dir_fd=folder)
                raise
        except OSError as error:
            _warn(f"could not write the cache entry {path}: {_reason(error)}")
        finally:
            if folder is not None:
                os.close(folder)


def _read_entry(handle, key: dict):
    """The data of the entry in the open file ``handle`` if it was stored for ``key``.

    The sizes are checked before anything is read: the file's, and each member's from
    the archive's directory and its array header (stored uncompressed, as ``np.savez``
    writes them, so that no member expands beyond the file); the key is compared
    before any result array is read."""
    size = os.fstat(handle.fileno()).st_size
    if size > MAX_ENTRY_BYTES:
        raise InvalidEntry(f"it is larger than {MAX_ENTRY_BYTES} bytes")
    with zipfile.ZipFile(handle) as archive:
        members = {info.filename: info for info in archive.infolist()}
        if any(info.compress_type != zipfile.ZIP_STORED for info in members.values()):
            raise InvalidEntry("it holds compressed members")
        if sum(info.file_size for info in members.values()) > size:
            raise InvalidEntry("its members claim more bytes than the file holds")
        entry = members.pop("entry.npy", None)
        if entry is None or entry.file_size > MAX_DOCUMENT_BYTES:
            raise InvalidEntry("it has no entry document of at most "
                               f"{MAX_DOCUMENT_BYTES} bytes")
        text = _read_member(archive, entry, "U")
        if text.shape != ():
            raise InvalidEntry("it has no entry document")
        document = json.loads(str(text[()]))
        if not isinstance(document, dict) or set(document) != {"key", "data"}:
            raise InvalidEntry("its entry document is not {key, data}")
        if document["key"] != key:
            raise InvalidEntry("it was stored for another key")
        arrays = {name.removesuffix(".npy"): _read_member(archive, info, "biuf")
                  for name, info in members.items()}
    return decode(document["data"], arrays)


def _read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, kinds: str) -> np.ndarray:
    """The array of one member, after its header showed a dtype of ``kinds`` and a size
    that the member holds."""
    with archive.open(info) as member:
        version = np.lib.format.read_magic(member)
        shape, _, dtype = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                           else np.lib.format.read_array_header_2_0)(member)
    if dtype.kind not in kinds or dtype.hasobject:
        raise InvalidEntry(f"its member {info.filename} is not of a numeric kind")
    if math.prod(shape) * dtype.itemsize > info.file_size:
        raise InvalidEntry(f"its member {info.filename} claims more data than it holds")
    with archive.open(info) as member:
        return np.lib.format.read_array(member, allow_pickle=False)


def _reason(error: BaseException) -> str:
    text = getattr(error, "strerror", None) or str(error) or type(error).__name__
    return message_line(" ".join(text.split()))


def _warn(message: str) -> None:
    tqdm.write(f"warning: {message}", file=sys.stderr)
