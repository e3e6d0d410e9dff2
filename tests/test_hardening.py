"""Hostile input: each test replays an attack on one of the program's input surfaces
(scenario files, waypoint CSVs, the cache's folders, run folders, signals, a Dask peer)
and asserts the documented outcome: one line and exit code 2, or a run that works."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from fwmr_drake.app.cache import MAX_ENTRY_BYTES
from fwmr_drake.app import cli, files
from fwmr_drake.app.cli import build_parser, main
from fwmr_drake.app.files import MANIFEST, STAGING_PREFIX, RunFolder
from fwmr_drake.app.run_options import RunOption, command_options, run_config
from fwmr_drake.app.scenario import MAX_DEPTH, MAX_NODES, dump_scenario, parse_scenario
from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import MAX_VELOCITY_NOISE, MIN_MULTIBODY_STEP, PLANTS
from fwmr_drake.core.trajectories import MAX_WAYPOINTS, WaypointReference
from fwmr_drake.core.validation import (MAX_INPUT_BYTES, MESSAGE_CHARACTERS,
                                        QUOTED_CHARACTERS)

ROOT = Path(__file__).resolve().parents[1]

# ------------------------------------------------------------ scenario round trip

_NUMBERS = ("0.001", "0.02", "0.5", "0.8", "2", "3", "8")


def _words(option: RunOption) -> list[list[str]]:
    """Candidate command-line values of ``option`` other than its default."""
    if option.choices is not None:
        return [[str(choice)] for choice in option.choices if choice != option.default]
    if option.flag == "--plant":
        return [[name] for name in PLANTS]
    numbers = [n for n in _NUMBERS if option.type is not int or float(n).is_integer()]
    return [[number] * (option.nargs or 1) for number in numbers]


def _contexts(option: RunOption, options) -> list[list[str]]:
    """The other options an option may need: the one its ``needs`` names, and none or
    any one value of a picking option (``--discretization implicit``, ``--plant X``)."""
    needed = list(option.needs or ())
    pickers = [other for other in options if other is not option
               and other.flag not in needed and (other.choices or other.flag == "--plant")]
    return [needed] + [[*needed, other.flag, *words] for other in pickers
                       for words in _words(other)]


def _configs_of(command: str, option: RunOption):
    """The configs that ``command`` builds with ``option`` given non-default values, in
    the first context where any builds."""
    plant = CASES[command].plant
    options = command_options(plant)
    parser = build_parser()
    for context in _contexts(option, options):
        built = []
        for words in _words(option):
            argv = [command, *context, option.flag, *words]
            try:
                args = parser.parse_args(argv)
                built.append((argv, run_config(args, partial(case_config, command),
                                               plant, command)))
            except (ValueError, SystemExit):
                continue
        if built:
            return built
    return []


@pytest.mark.slow
@pytest.mark.parametrize("command", CASES)
def test_every_run_option_survives_the_scenario_file_it_writes(command, capsys):
    """A run folder's scenario.yaml rebuilds the run whatever option made it: every
    option of the RunOption table, given values that the run accepts, round-trips (an
    optional float with a value once crashed the loader)."""
    for option in command_options(CASES[command].plant):
        built = list(_configs_of(command, option))
        assert built, f"{command} {option.flag}: no value of the table's samples builds a run"
        for argv, config in built:
            assert parse_scenario(dump_scenario(config)) == config, " ".join(argv)
    capsys.readouterr()


# ------------------------------------------------------------ bad input, one line


def _refused(argv, capsys) -> str:
    """The one error line of the command ``argv``, which must exit 2 without a
    traceback."""
    with pytest.raises(SystemExit) as raised:
        main(argv)
    err = capsys.readouterr().err
    assert raised.value.code == 2, err
    assert err.count("\n") == 1 and err.startswith("run.py: error: "), err[:2000]
    assert len(err) < MESSAGE_CHARACTERS + 100, len(err)
    return err


def _scenario(tmp_path, text: str) -> str:
    path = tmp_path / "attack.yaml"
    path.write_text(text)
    return str(path)


def _waypoints_csv(path, count: int, header: str = "t,x,y\n"):
    t = np.arange(count) * 0.01
    rows = "".join(f"{a:.2f},{0.05 * a:.4f},{0.01 * np.sin(a):.4f}\n" for a in t)
    path.write_text(header + rows)
    return str(path)


def test_ten_thousand_waypoints_build_in_bounded_memory(tmp_path):
    """A dense 2N x 3N solve took more than 9 GB at N = 10 000; the banded spline takes
    megabytes."""
    csv_file = _waypoints_csv(tmp_path / "long.csv", 10_000)
    tracemalloc.start()
    try:
        reference = WaypointReference.from_csv(csv_file)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(reference.times) == 10_000
    assert peak < 200e6, peak   # the dense system alone: 2N * 3N * 8 B = 4.8 GB


def test_more_waypoints_than_the_limit_are_one_line(tmp_path, capsys):
    csv_file = _waypoints_csv(tmp_path / "longer.csv", MAX_WAYPOINTS + 1)
    err = _refused(["track", "--path", csv_file], capsys)
    assert f"at most {MAX_WAYPOINTS} waypoints" in err


ALIAS_BOMB = ('a: &a ["x","x","x","x","x","x","x","x","x"]\n'
              + "".join(f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)},*{chr(97 + i)},"
                        f"*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)}]\n"
                        for i in range(8))
              + "case: *i\n")


@pytest.mark.parametrize("text, fragment", [
    (ALIAS_BOMB, "YAML aliases (*name) are not accepted"),
    ("", "got an empty file"),
    ("# only a comment\n", "got an empty file"),
    ("case: case1\nduration: " + "1" * 401 + "\n", "duration: expected a number, got 1111"),
    ("case: " + "[" * 20_000 + "]" * 20_000 + "\n", "nested deeper than 32 levels"),
    ("case: case1\nduration: 3\nduration: 4\n", "the key 'duration' is given twice"),
    ("case: [" + "0, " * (MAX_NODES + 1) + "]\n", f"more than {MAX_NODES} YAML nodes"),
    ("case: [" + "123456789, " * 5000 + "]\n", "case: expected a string, got [123456789"),
], ids=["alias-bomb", "empty", "comment-only", "401-digits", "deep", "duplicate-key",
        "nodes", "long-value"])
@pytest.mark.slow
def test_a_hostile_scenario_is_one_line_with_exit_code_2(text, fragment, tmp_path, capsys):
    assert fragment in _refused(["run", _scenario(tmp_path, text)], capsys)


def test_a_scenario_larger_than_the_limit_is_refused_before_parsing(tmp_path, capsys):
    text = "case: case1\ntrajectory: !WaypointReference\n  times: [" \
        + ", ".join(f"{i}.0" for i in range(200_000)) + "]\n"
    err = _refused(["run", _scenario(tmp_path, text)], capsys)
    assert f"larger than {MAX_INPUT_BYTES} bytes" in err


@pytest.mark.slow
@pytest.mark.parametrize("option", ["run", "track"])
def test_a_fifo_or_a_device_is_refused_without_reading_it(option, tmp_path):
    """A FIFO blocked the reader forever, /dev/zero read until memory ran out."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for source in (fifo, Path("/dev/zero")):
        argv = ["run", str(source)] if option == "run" else ["track", "--path", str(source)]
        done = subprocess.run([sys.executable, "run.py", *argv], capture_output=True,
                              text=True, timeout=60, cwd=ROOT)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
        assert f"cannot read {source}: not a regular file" in done.stderr


def test_a_csv_field_over_the_reader_limit_names_the_file_and_line(tmp_path, capsys):
    path = tmp_path / "field.csv"
    path.write_text("t,x,y\n0,0,0\n1," + "9" * 500_000 + ",0\n")
    err = _refused(["track", "--path", str(path)], capsys)
    assert f"{path} line 3: field larger than field limit" in err


def test_a_csv_with_a_byte_order_mark_reads_like_one_without(tmp_path):
    plain = _waypoints_csv(tmp_path / "plain.csv", 5)
    marked = tmp_path / "marked.csv"
    marked.write_bytes(b"\xef\xbb\xbf" + Path(plain).read_bytes())
    assert WaypointReference.from_csv(marked) == WaypointReference.from_csv(plain)


def test_a_csv_that_is_not_utf8_names_the_file(tmp_path, capsys):
    path = tmp_path / "latin1.csv"
    path.write_bytes(b"t,x,y\n0,0,0\n1,1,0\n# caf\xe9\n")
    assert f"cannot read {path}: not UTF-8 text" in _refused(
        ["track", "--path", str(path)], capsys)


# ------------------------------------------------------------ run folders
# As root, another user is simulated by os.chown to another uid (root may give files away).

OTHER_UID = 54321



def _earlier_run(directory: Path) -> RunFolder:
    """A folder holding an earlier run's metrics.json and timeseries.csv."""
    with RunFolder(directory) as folder:
        folder.path("metrics.json").write_text("old metrics")
        folder.path("timeseries.csv").write_text("old series")
    return folder


@pytest.mark.skipif(os.getuid() != 0, reason="needs root to give files away")
def test_a_planted_manifest_removes_none_of_your_files(tmp_path):
    """In a shared --out another user's manifest listed the victim's file, and the
    victim's own run deleted it."""
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o1777)
    shared.chmod(0o1777)
    mine = shared / "results.csv"
    mine.write_text("mine")
    manifest = shared / MANIFEST
    for owner, mode in ((OTHER_UID, 0o644), (0, 0o666)):   # theirs; mine, but writable
        manifest.write_text(json.dumps(["results.csv"]))
        os.chown(manifest, owner, owner)
        manifest.chmod(mode)
        with RunFolder(shared) as folder:
            folder.path("metrics.json").write_text("{}")
        assert mine.read_text() == "mine"
    # A manifest of your own removes only your files, and only of the program's kinds.
    theirs, notes = shared / "theirs.png", shared / "notes.txt"
    for path in (theirs, notes):
        path.write_text("keep")
    os.chown(theirs, OTHER_UID, OTHER_UID)
    manifest.unlink()
    _write_manifest(shared, ["theirs.png", "notes.txt", "results.csv"])
    with RunFolder(shared) as folder:
        folder.path("metrics.json").write_text("{}")
    assert theirs.exists() and notes.exists() and not mine.exists()


def _write_manifest(directory: Path, names) -> None:
    (directory / MANIFEST).write_text(json.dumps(names))
    (directory / MANIFEST).chmod(0o644)


@pytest.mark.parametrize("case", ["ABSOLUTE", "../x", "", ".hidden", "a/b"])
def test_a_scenario_case_is_a_plain_name_not_a_path(case, tmp_path, capsys, monkeypatch):
    """Without --out the case named the output folder: an absolute path or ../ wrote
    elsewhere, and '' wrote into results/ itself."""
    monkeypatch.chdir(tmp_path)
    case = str(tmp_path / "elsewhere") if case == "ABSOLUTE" else case
    text = f"case: {json.dumps(case)}\n" + "".join(
        f"{line}\n" for line in dump_scenario(case_config("case1")).splitlines()
        if not line.startswith("case:"))
    assert "case: case must be a plain name" in _refused(["run", _scenario(tmp_path, text)],
                                                   capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["attack.yaml"]


def test_a_failed_rename_puts_every_earlier_file_back(tmp_path, monkeypatch):
    """One failed rename left new and old files mixed, and a .staging folder."""
    folder = _earlier_run(tmp_path / "run")
    renames = []

    def second_rename_fails(source, target, **options):
        renames.append(target)
        if len(renames) == 4:   # two set aside, one moved in; the second fails
            raise OSError(28, "No space left on device")
        original_replace(source, target, **options)

    original_replace = os.replace
    monkeypatch.setattr(files.os, "replace", second_rename_fails)
    folder = RunFolder(tmp_path / "run")
    folder.path("metrics.json").write_text("new metrics")
    folder.path("timeseries.csv").write_text("new series")
    with pytest.raises(OSError):
        folder.finish()
    out = tmp_path / "run"
    assert (out / "metrics.json").read_text() == "old metrics"
    assert (out / "timeseries.csv").read_text() == "old series"
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "metrics.json",
                                                     "timeseries.csv"]


def test_a_target_that_is_a_folder_stops_the_finish_before_any_rename(tmp_path):
    _earlier_run(tmp_path / "run")
    folder = RunFolder(tmp_path / "run")
    folder.path("metrics.json").write_text("new metrics")
    folder.path("plot.png").write_text("new plot")
    (tmp_path / "run" / "plot.png").mkdir()
    with pytest.raises(ValueError, match="plot.png is not a regular file"):
        folder.finish()
    assert (tmp_path / "run" / "metrics.json").read_text() == "old metrics"
    assert not list((tmp_path / "run").glob(f"{STAGING_PREFIX}*"))


def test_stale_staging_folders_are_swept_and_live_ones_kept(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    stale, legacy, live = (out / f"{STAGING_PREFIX}{dead}-x", out / f"{STAGING_PREFIX}abc",
                           out / f"{STAGING_PREFIX}{os.getppid()}-y")
    for folder in (stale, legacy, live):
        folder.mkdir()
        (folder / "animation.html").write_text("partial")
    RunFolder(out)
    assert not stale.exists() and not legacy.exists() and live.exists()


def test_a_full_disk_while_writing_the_animation_leaves_nothing(tmp_path, monkeypatch,
                                                                 capsys):
    """The animated run wrote its HTML outside the run folder's context: a full disk
    left a .staging folder behind."""
    def full_disk(meshcat, path):
        Path(path).write_text("partial")
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(cli, "write_html", full_disk)
    out = tmp_path / "new"
    with pytest.raises(SystemExit) as raised:
        main(["case1", "--duration", "0.05", "--out", str(out)])
    assert raised.value.code == 1
    assert "No space left on device" in capsys.readouterr().err
    assert not out.exists()


# ------------------------------------------------------------ bounds and leftovers


@pytest.mark.parametrize("argv, fragment", [
    (["case3", "--plant-step", "1e-9"], "--plant-step must lie in [1e-05, 0.5] s"),
    (["case1", "--velocity-noise", "1e6"], "--velocity-noise must lie in [0, 1]"),
    (["case3", "--initial-error", "400", "0", "0"],
     "--initial-error (400, 0) m starts the robot off the multibody ground"),
])
def test_a_value_beyond_its_bound_is_one_line(argv, fragment, capsys):
    assert fragment in _refused(argv, capsys)


@pytest.mark.parametrize("argv", [
    ["case1", "--json", "/proc/none/metrics.json"],
    ["study", "sampling", "--scheduler", "tcp://127.0.0.1:9"],
], ids=["case-bad-json", "study-bad-scheduler"])
def test_an_error_leaves_no_empty_output_folder(argv, tmp_path, capsys):
    out = tmp_path / "new" / "out"
    with pytest.raises(SystemExit) as raised:
        main([*argv, "--out", str(out)])
    assert raised.value.code == 2, capsys.readouterr().err
    assert not (tmp_path / "new").exists()


# ------------------------------------------------------------ signals


def _children(pid: int) -> set[int]:
    """The live child processes of ``pid`` (from /proc; a zombie counts as gone)."""
    found = set()
    for stat_file in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat_file.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.add(int(stat_file.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)   # not ignored, as in a background job


@pytest.mark.slow
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_study_stops_its_workers_and_leaves_nothing(signum, code, tmp_path):
    """SIGTERM left a study's workers running for minutes; Ctrl-C printed a traceback."""
    out, cache_dir = tmp_path / "out", tmp_path / "cache"
    process = subprocess.Popen(
        [sys.executable, "run.py", "study", "sampling", "--workers", "2", "--cache",
         str(cache_dir), "--out", str(out)], cwd=ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint,
        env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        workers: set[int] = set()
        for _ in range(600):
            workers |= _children(process.pid)
            if len(workers) >= 2:
                break
            time.sleep(0.1)
        assert len(workers) >= 2, "the study started no workers"
        time.sleep(1.0)
        process.send_signal(signum)
        _, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == code, err
    assert err == "run.py: interrupted\n"
    time.sleep(0.5)
    assert not [pid for pid in workers if _alive(pid)]
    assert not out.exists()                       # no staging folder, no empty folders
    assert not [p for p in cache_dir.rglob("*") if p.is_file() and p.suffix != ".npz"]


@pytest.mark.slow
def test_an_interrupted_animated_run_leaves_no_staging_folder(tmp_path):
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "run.py", "case1", "--out", str(out)],
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, preexec_fn=_default_sigint,
                               env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        for _ in range(600):
            if list(out.glob(f"{STAGING_PREFIX}*")):
                break
            time.sleep(0.1)
        assert list(out.glob(f"{STAGING_PREFIX}*")), "the run staged nothing"
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert (process.returncode, err) == (130, "run.py: interrupted\n")
    assert not out.exists()


def test_the_bad_input_page_quotes_every_limit_of_the_code():
    page = (ROOT / "docs" / "bad-input.md").read_text()
    for fragment in (f"| {MAX_INPUT_BYTES} bytes", f"| {MAX_NODES} |", f"| {MAX_DEPTH} levels",
                     f"| {MAX_WAYPOINTS} |", f"at least {MIN_MULTIBODY_STEP:g} s",
                     f"at most {MAX_VELOCITY_NOISE:g} m/s", f"| {MAX_ENTRY_BYTES} bytes",
                     f"at most {QUOTED_CHARACTERS} characters",
                     f"at most\n{MESSAGE_CHARACTERS} characters"):
        assert fragment in page, fragment
