"""The results cache: data not code, private, keyed on everything, robust to bad entries."""

import io
import json
import os
import pickle
import shutil
import stat
import subprocess
import sys
import tracemalloc
import zipfile
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from fwmr_drake.app import cache
from fwmr_drake.app.cache import ResultCache, cache_key, default_cache_dir
from fwmr_drake.app.execution import Execution
from fwmr_drake.app.outputs import json_ready
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import MultibodyRobotPlant
from fwmr_drake.drake.multibody import models
from fwmr_drake.studies.cases import CaseRun
from fwmr_drake.studies.runs import run_study
from fwmr_drake.studies.sampling import SamplingStudy

ROOT = Path(__file__).parent.parent


@dataclass(frozen=True)
class _Counted:
    """A task that records each time it really runs; its result is a float."""

    log: str
    value: float

    def run(self):
        with open(self.log, "a") as handle:
            handle.write(f"{self.value}\n")
        return self.value * 2

    def encode_result(self, result):
        return {"doubled": result}

    def decode_result(self, data):
        if not isinstance(data, dict) or not isinstance(data.get("doubled"), float):
            raise ValueError("not a doubled value")
        return data["doubled"]


def _runs(log) -> list[str]:
    return Path(log).read_text().split() if Path(log).exists() else []


def _cached(directory) -> Execution:
    return Execution(workers=1, cache_dir=directory, progress=False)


class _Planted:
    """Unpickling this creates the file ``marker``: the code a planted pickle runs."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_cache_reuses_finished_tasks_and_no_cache_bypasses_it(tmp_path: Path):
    log = str(tmp_path / "runs.log")
    tasks = [_Counted(log, 1.0), _Counted(log, 2.0)]
    cached = _cached(tmp_path / "cache")
    assert cached.map(tasks) == [2.0, 4.0]
    assert cached.map(tasks + [_Counted(log, 3.0)]) == [2.0, 4.0, 6.0]
    assert _runs(log) == ["1.0", "2.0", "3.0"]
    Execution(workers=1, cache_dir=None, progress=False).map(tasks)
    assert _runs(log) == ["1.0", "2.0", "3.0", "1.0", "2.0"]
    assert not list((tmp_path / "cache").rglob("*.tmp"))


def test_the_task_bar_shows_on_a_terminal_only(tmp_path: Path, capsys, monkeypatch):
    log = str(tmp_path / "runs.log")
    execution = Execution(workers=1, cache_dir=None, progress=True)
    execution.map([_Counted(log, 1.0)], "piped")
    assert "piped" not in capsys.readouterr().err     # pytest's stderr is no terminal
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    execution.map([_Counted(log, 2.0)], "shown")
    assert "shown" in capsys.readouterr().err


def test_default_cache_is_private_in_the_users_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "fwmr-drake"
    execution = Execution(workers=1, progress=False)
    assert execution.cache_dir == tmp_path / "xdg" / "fwmr-drake"
    assert stat.S_IMODE(execution.cache_dir.stat().st_mode) == 0o700
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/path")   # not absolute: ignored
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_cache_dir() == tmp_path / "home" / ".cache" / "fwmr-drake"


def test_a_planted_pickle_is_never_executed(tmp_path: Path, capsys):
    """A pickle that would create ``marker`` when loaded, planted as the task's entry (raw,
    and inside an .npz as an object array), and at the old ``.pkl`` name."""
    log, marker = str(tmp_path / "runs.log"), tmp_path / "pwned"
    task = _Counted(log, 1.0)
    execution = _cached(tmp_path / "cache")
    entry = execution._cache.path(task)
    entry.parent.mkdir(parents=True)
    payload = pickle.dumps(_Planted(str(marker)))
    pickle.loads(payload)                   # the payload does run code when unpickled ...
    assert marker.exists()
    marker.unlink()
    entry.with_suffix(".pkl").write_bytes(payload)
    for planted in (payload, _npz_with_object_array(_Planted(str(marker)))):
        entry.write_bytes(planted)
        assert execution.map([task]) == [2.0]
        assert not marker.exists()          # ... but the cache never unpickles it
        warning = capsys.readouterr().err.strip().splitlines()
        assert len(warning) == 1 and str(entry) in warning[0] and "recomputing" in warning[0]
        entry.unlink()
    assert _runs(log) == ["1.0", "1.0"]


def _npz_with_object_array(value) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, entry=np.array([value], dtype=object))
    return buffer.getvalue()


def test_an_entry_copied_over_another_key_is_rejected(tmp_path: Path, capsys):
    log = str(tmp_path / "runs.log")
    one, two = _Counted(log, 1.0), _Counted(log, 2.0)
    execution = _cached(tmp_path / "cache")
    assert execution.map([one, two]) == [2.0, 4.0]
    shutil.copyfile(execution._cache.path(one), execution._cache.path(two))
    assert execution.map([one, two]) == [2.0, 4.0]    # not 2.0, 2.0
    assert _runs(log) == ["1.0", "2.0", "2.0"]
    warning = capsys.readouterr().err.strip().splitlines()
    assert len(warning) == 1 and str(execution._cache.path(two)) in warning[0]
    assert "stored for another key" in warning[0]


def test_corrupt_and_wrong_schema_entries_are_recomputed_and_rewritten(tmp_path, capsys):
    log = str(tmp_path / "runs.log")
    task = _Counted(log, 1.0)
    execution = _cached(tmp_path / "cache")
    execution.map([task])
    entry = execution._cache.path(task)
    key = cache_key(task)
    wrong_schema = io.BytesIO()
    np.savez(wrong_schema, entry=np.array(json.dumps({"key": key, "data": "text"})))
    wrong_key_layout = io.BytesIO()
    np.savez(wrong_key_layout, entry=np.array(json.dumps([1, 2])))
    for bad in (b"", b"not a zip file", entry.read_bytes()[:100],
                wrong_schema.getvalue(), wrong_key_layout.getvalue()):
        entry.write_bytes(bad)
        assert execution.map([task]) == [2.0]
        warning = capsys.readouterr().err.strip().splitlines()
        assert len(warning) == 1 and str(entry) in warning[0], bad
        assert execution.map([task]) == [2.0]       # rewritten: served, silently
        assert capsys.readouterr().err == ""
    assert _runs(log) == ["1.0"] * 6


def test_the_key_holds_the_drake_and_numpy_versions(tmp_path, monkeypatch):
    log = str(tmp_path / "runs.log")
    task = _Counted(log, 1.0)
    key = cache_key(task)
    assert set(key) == {"format", "task", "parameters", "code", "models", "versions"}
    assert key["versions"]["numpy"] == np.__version__
    assert key["versions"]["drake"] == metadata.version("drake")
    _cached(tmp_path / "cache").map([task])
    monkeypatch.setattr(cache, "versions", lambda: {**key["versions"], "drake": "9.99.0"})
    _cached(tmp_path / "cache").map([task])
    assert _runs(log) == ["1.0", "1.0"]


def test_an_edited_model_file_is_not_served_from_the_cache(tmp_path, monkeypatch):
    """Case 3's multibody run from a copy of models/, cached; lowering the ground's
    friction in the copy makes the next run recompute, and its result differs."""
    copy = tmp_path / "models"
    shutil.copytree(models.MODELS_PACKAGE_XML.parent, copy)
    monkeypatch.setattr(models, "MODELS_PACKAGE_XML", copy / "package.xml")
    task = CaseRun(case_config("case2", plant=MultibodyRobotPlant(), duration=0.6))
    first = _cached(tmp_path / "cache").map([task])[0]
    again = _cached(tmp_path / "cache").map([task])[0]
    assert again.wall_time == first.wall_time          # served from the cache
    np.testing.assert_array_equal(again.eta, first.eta)
    ground = copy / "ground.sdf"
    ground.write_text(ground.read_text().replace("1.5</drake:mu", "0.05</drake:mu"))
    edited = _cached(tmp_path / "cache").map([task])[0]
    assert edited.wall_time != first.wall_time         # recomputed ...
    assert np.abs(edited.eta - first.eta).max() > 1e-3  # ... with the slippery ground


def test_a_case_run_round_trips_through_the_cache_exactly(tmp_path):
    task = CaseRun(case_config("case1", duration=1.0))
    fresh = _cached(tmp_path / "cache").map([task])[0]
    loaded = _cached(tmp_path / "cache").map([task])[0]
    for name in ("t", *fresh.SERIES):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(fresh, name))
    assert loaded.metrics == fresh.metrics and loaded.config == fresh.config


def test_study_results_are_identical_with_and_without_the_cache(tmp_path, capsys):
    study = SamplingStudy(periods=(0.0, 0.01), alphas=(0.75, 1.0), duration=3.0)
    cold = run_study(study, _cached(tmp_path / "cache"))
    warm = run_study(study, _cached(tmp_path / "cache"))
    assert json.dumps(json_ready(warm.record())) == json.dumps(json_ready(cold.record()))
    assert capsys.readouterr().err == ""        # every entry passed its schema check


def test_a_cache_folder_others_can_write_is_refused(tmp_path: Path):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    with pytest.raises(ValueError, match=r"--cache .* writable by other users"):
        ResultCache(shared)
    if os.getuid() == 0:                        # as root we can give a folder away
        foreign = tmp_path / "foreign"
        foreign.mkdir(mode=0o700)
        os.chown(foreign, 65534, 65534)
        with pytest.raises(ValueError, match="belongs to another user"):
            ResultCache(foreign)
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="not a folder|cannot create"):
        ResultCache(tmp_path / "file")


def test_a_failed_cache_write_warns_and_leaves_no_temporary_file(tmp_path, monkeypatch,
                                                                  capsys):
    def disk_full(handle, **arrays):
        handle.write(b"PK partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cache.np, "savez", disk_full)
    log = str(tmp_path / "runs.log")
    assert _cached(tmp_path / "cache").map([_Counted(log, 1.0)]) == [2.0]
    warning = capsys.readouterr().err.strip().splitlines()
    assert len(warning) == 1 and "No space left on device" in warning[0]
    assert [p for p in (tmp_path / "cache").rglob("*") if p.is_file()] == []


@pytest.mark.slow
def test_the_cli_keeps_no_cache_in_a_shared_output_folder(tmp_path: Path):
    """The issue's command: a study with ``--out`` in a shared folder reads and writes
    no cache there, but in the user's own; a shared ``--cache`` exits 2."""
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o777)
    shared.chmod(0o777)
    environment = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "xdg"),
                   "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "run.py", "study", "alpha", "--alphas", "0.75", "--workers",
               "1", "--out", str(shared)]
    completed = subprocess.run(command, cwd=ROOT, env=environment, capture_output=True,
                               text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    assert not (shared / "cache").exists()
    assert list((tmp_path / "xdg" / "fwmr-drake").rglob("*.npz"))
    completed = subprocess.run([*command, "--cache", str(shared)], cwd=ROOT,
                               env=environment, capture_output=True, text=True,
                               timeout=120)
    assert completed.returncode == 2
    error = completed.stderr.strip().splitlines()
    assert len(error) == 1 and "--cache" in error[0] and "other users" in error[0]


# ------------------------------------------------------------ the cache's folders
# As root, an attacker is simulated by os.chown to another uid (root may give files away).

OTHER_UID = 54321


def _forged_entry(tmp_path, task) -> Path:
    """An entry with ``task``'s valid key and a forged result, written elsewhere."""
    attacker = ResultCache(tmp_path / "attacker")
    attacker.store(task, -666.0)
    return attacker.path(task)


@pytest.mark.skipif(os.getuid() != 0, reason="needs root to give folders away")
@pytest.mark.parametrize("mode, owner, refused", [
    (0o777, 0, "writable by other users"), (0o755, OTHER_UID, "belongs to another user"),
    (0o1777, 0, None)], ids=["writable", "foreign", "sticky"])
def test_a_cache_under_a_folder_another_user_controls_is_refused(mode, owner, refused,
                                                                 tmp_path):
    """The check looked at the leaf only: whoever can write a folder above can swap the
    cache for one of their own."""
    above = tmp_path / "above"
    above.mkdir()
    above.chmod(mode)
    os.chown(above, owner, owner)
    if refused is None:
        ResultCache(above / "cache")
    else:
        with pytest.raises(ValueError, match=f"--cache: the folder above .*above.* {refused}"):
            ResultCache(above / "cache")


@pytest.mark.skipif(os.getuid() != 0, reason="needs root to give files away")
def test_an_entry_of_another_user_is_recomputed_not_served(tmp_path, capsys):
    task = _Counted(str(tmp_path / "runs.log"), 1.0)
    execution = _cached(tmp_path / "cache")
    entry = execution._cache.path(task)
    entry.parent.mkdir(mode=0o700)
    shutil.copyfile(_forged_entry(tmp_path, task), entry)
    os.chown(entry, OTHER_UID, OTHER_UID)
    assert execution.map([task]) == [2.0]            # not the forged -666
    assert "belongs to another user" in capsys.readouterr().err


def test_a_link_planted_in_the_cache_is_not_followed(tmp_path, capsys):
    task = _Counted(str(tmp_path / "runs.log"), 1.0)
    execution = _cached(tmp_path / "cache")
    entry = execution._cache.path(task)
    forged = _forged_entry(tmp_path, task)
    entry.parent.symlink_to(forged.parent, target_is_directory=True)   # the subfolder
    assert execution.map([task]) == [2.0]
    entry.parent.unlink()
    entry.parent.mkdir(mode=0o700)
    entry.symlink_to(forged)                                            # the entry
    assert execution.map([task]) == [2.0]
    assert forged.exists() and ResultCache(tmp_path / "attacker").load(task, None) == -666.0
    capsys.readouterr()


# ------------------------------------------------------------ corrupt cache entries


def _entry_zip(entry: Path, document: str, members: dict[str, bytes],
               compression=zipfile.ZIP_STORED) -> None:
    """Write ``entry`` as an npz of the JSON ``document`` and raw ``.npy`` members."""
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, np.array(document))
    with zipfile.ZipFile(entry, "w", compression) as archive:
        archive.writestr("entry.npy", buffer.getvalue())
        for name, data in members.items():
            archive.writestr(name, data)


def _npy_header(shape) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return buffer.getvalue()


@pytest.mark.parametrize("attack", ["deep-json", "huge-shape", "zip-bomb"])
def test_a_corrupt_entry_is_recomputed_without_loading_it(attack, tmp_path, capsys):
    """A 484-byte entry of deep JSON gave a RecursionError, a header claiming a huge
    array a MemoryError, a zip bomb loaded 1.5 GB: each on every rerun."""
    task = _Counted(str(tmp_path / "runs.log"), 1.0)
    execution = _cached(tmp_path / "cache")
    execution.map([task])
    entry = execution._cache.path(task)
    valid = json.dumps({"key": cache_key(task), "data": {"doubled": 2.0}})
    if attack == "deep-json":
        _entry_zip(entry, "[" * 100_000 + "]" * 100_000, {})
    elif attack == "huge-shape":
        _entry_zip(entry, valid, {"a0.npy": _npy_header((10**12,))})
    else:
        with zipfile.ZipFile(entry, "w", zipfile.ZIP_DEFLATED) as archive:
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.array(valid))
            archive.writestr("entry.npy", buffer.getvalue())
            with archive.open("a0.npy", "w", force_zip64=True) as member:
                count = 1 << 25   # 256 MB of zeros, a few hundred kB compressed
                member.write(_npy_header((count,)))
                zeros = bytes(1 << 24)
                for _ in range(count * 8 // len(zeros)):
                    member.write(zeros)
    tracemalloc.start()
    try:
        assert execution.map([task]) == [2.0]
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    warning = capsys.readouterr().err.strip().splitlines()
    assert len(warning) == 1 and str(entry) in warning[0] and "recomputing" in warning[0]
    assert len(warning[0]) < 600
    assert peak < 50e6, peak
    assert execution.map([task]) == [2.0] and capsys.readouterr().err == ""   # rewritten
