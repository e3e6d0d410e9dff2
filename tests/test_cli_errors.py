"""The issue's hostile and careless commands: one line and the right exit code before
any work, diverging runs, output paths, atomic outputs, bounds on size."""

import json
import os
from pathlib import Path

import pytest

from fwmr_drake.app import animation, files, outputs

from fwmr_drake.app.cli import main
from fwmr_drake.app.execution import Execution
from fwmr_drake.app.files import MANIFEST
from fwmr_drake.drake import diagrams


class _WorkStarted(BaseException):
    """Raised by any simulation or task that a test forbids (no handler catches it)."""


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a simulation or a task starts: the checks come before any work."""
    def refuse(*args, **kwargs):
        raise _WorkStarted("work started before the input was checked")
    for owner in (diagrams, animation):
        monkeypatch.setattr(owner, "run_closed_loop", refuse)
    monkeypatch.setattr(Execution, "map", refuse)


def _run(capsys, *arguments):
    """``main(arguments)``: (exit code, stderr lines)."""
    try:
        code = main(list(arguments))
    except SystemExit as exit_:
        code = exit_.code
    return code, capsys.readouterr().err.strip().splitlines()


def _one_line(code, lines, expected_code, fragment):
    assert code == expected_code, lines
    assert len(lines) == 1 and fragment in lines[0], lines


@pytest.mark.parametrize("arguments, fragment", [
    (["case1", "--period", "1"], "--period must be 0 (continuous control) or lie in "
                                 "[0.0001, 0.5] s"),
    (["case1", "--period", "10"], "--period must be 0"),
    (["case1", "--period", "1e-9"], "--period must be 0"),
    (["case1", "--duration", "1e5"], "samples; at most 1000000 are allowed"),
    (["study", "gains", "--lambdas", "0.5", "5", "inf"],
     "--lambdas N must be a whole number in [1, 100], got inf"),
    (["study", "gains", "--lambdas", "0.5", "5", "100000"], "--lambdas N must be"),
    (["study", "gains", "--lambdas", "0.5", "5", "nan"], "--lambdas N must be"),
    (["study", "gains", "--lambdas", "0.5", "nan", "3"], "--lambdas HIGH must be"),
    (["study", "robustness", "--samples", "100000000"],
     "--samples must be a whole number in [1, 10000]"),
    (["study", "robustness", "--seed", "-1"],
     "--seed must be a whole number in [0, 4294967295], got -1"),
    (["study", "alpha", "--alphas", *["0.75"] * 101], "--alphas must hold 1 to 100 values"),
    (["study", "alpha", "--alphas", "0.7", "nan"], "--alphas"),
    (["study", "alpha", "--no-cache", "--cache", "x"], "not allowed with argument"),
])
def test_out_of_range_input_exits_2_naming_the_option_and_range(arguments, fragment,
                                                                 tmp_path, capsys, no_work):
    code, lines = _run(capsys, *arguments, "--out", str(tmp_path / "out"))
    _one_line(code, lines, 2, fragment)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.parametrize("gains", [["--k-eta", "1e6", "1e6", "1e6"],
                                   ["--k-z", "1e308", "1e308", "1e308"],
                                   ["--initial-z2", "1e300", "0", "0"]])
def test_a_diverging_run_stops_with_one_line_exit_1_and_leaves_nothing(gains, tmp_path,
                                                                       capsys):
    out = tmp_path / "run"
    code, lines = _run(capsys, "case1", *gains, "--out", str(out))
    _one_line(code, lines, 1, "the run diverged at t = ")
    assert "state norm" in lines[0] and "likely cause" in lines[0]
    assert not out.exists()


def test_the_divergence_names_the_sampling_as_the_cause(capsys, tmp_path):
    code, lines = _run(capsys, "case1", "--k-eta", "1e6", "1e6", "1e6", "--out",
                       str(tmp_path))
    assert "lambda_max(K) * period = 1e+04 >= 1" in lines[0]


@pytest.mark.parametrize("option", ["--out", "--json", "--html"])
def test_output_paths_are_checked_before_simulating(option, tmp_path, capsys, no_work):
    """A file in the way, /dev/null, a folder where a file goes, a path under a file,
    and an empty path: exit 2 in one line before the run (paper --out FILE failed
    after 39 s of work)."""
    blocker = tmp_path / "file"
    blocker.write_text("in the way")
    bad = {"--out": [blocker, "/dev/null", blocker / "sub"],
           "--json": ["/dev/null", tmp_path, blocker / "m.json"],
           "--html": ["/dev/null", tmp_path, blocker / "a.html"]}[option]
    for path in bad:
        code, lines = _run(capsys, "case1", option, str(path),
                           *([] if option == "--out" else ["--out", str(tmp_path / "o")]))
        _one_line(code, lines, 2, option)
    code, lines = _run(capsys, "case1", option, "")
    _one_line(code, lines, 2, f"argument {option}: must not be empty")
    assert blocker.read_text() == "in the way" and Path("/dev/null").is_char_device()


@pytest.mark.parametrize("command", [["paper"], ["study", "alpha"]])
def test_study_and_paper_check_out_before_any_work(command, tmp_path, capsys, no_work):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, lines = _run(capsys, *command, "--no-cache", "--out", str(blocker))
    _one_line(code, lines, 2, "--out")


@pytest.mark.slow
def test_a_run_folder_holds_one_run(tmp_path, capsys):
    """Files from an earlier run of another shape are removed; files that no run wrote
    are kept."""
    out = tmp_path / "run"
    assert main(["case3", "--duration", "0.5", "--no-animation", "--out", str(out)]) == 0
    hump_figures = {p.name for p in out.glob("hump*.png")}
    assert hump_figures
    (out / "notes.txt").write_text("mine")
    assert main(["case1", "--duration", "0.2", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert not hump_figures & names
    assert {"metrics.json", "timeseries.csv", "animation.html", "notes.txt",
            MANIFEST} <= names
    assert json.loads((out / MANIFEST).read_text()) == sorted(names - {"notes.txt",
                                                                       MANIFEST})
    assert main(["case1", "--duration", "0.2", "--no-animation", "--out", str(out)]) == 0
    assert not (out / "animation.html").exists() and (out / "notes.txt").exists()


def test_a_doctored_manifest_removes_nothing_outside_the_folder(tmp_path):
    outside = tmp_path / "precious"
    outside.write_text("keep")
    folder = files.RunFolder(tmp_path / "run")
    folder.path("metrics.json").write_text("{}")
    (folder.directory / MANIFEST).write_text(json.dumps(
        ["../precious", str(outside), "sub/x", ".", "", 3]))
    folder.finish()
    assert outside.read_text() == "keep"


def test_a_full_disk_leaves_the_earlier_run_whole_and_no_temporary_file(
        tmp_path, monkeypatch, capsys):
    """The second run's CSV write fails with ENOSPC mid-row: one line, exit 1, the
    first run's files all intact (not a new metrics.json beside an old CSV), nothing
    staged left."""
    out = tmp_path / "run"
    assert main(["case1", "--duration", "0.3", "--no-animation", "--out", str(out)]) == 0
    before = {name: (out / name).read_bytes() for name in ("metrics.json",
                                                           "timeseries.csv")}
    capsys.readouterr()

    def full_disk(handle, rows, **options):
        handle.write("0.0,1.2")
        raise OSError(28, "No space left on device", str(handle.name))

    monkeypatch.setattr(outputs.np, "savetxt", full_disk)
    code, lines = _run(capsys, "case1", "--duration", "0.2", "--no-animation", "--out",
                       str(out))
    _one_line(code, lines, 1, "No space left on device")
    assert {name: (out / name).read_bytes() for name in before} == before
    assert not [p for p in out.iterdir() if p.name.startswith((".staging", "."))
                and p.name != MANIFEST]


def test_atomic_file_replaces_in_one_rename_or_not_at_all(tmp_path):
    target = tmp_path / "data.bin"
    files.write_bytes_atomic(target, b"old")
    with pytest.raises(RuntimeError):
        with files.atomic_file(target) as handle:
            handle.write(b"new, half")
            raise RuntimeError("interrupted")
    assert target.read_bytes() == b"old" and os.listdir(tmp_path) == ["data.bin"]
    files.write_bytes_atomic(target, b"new")
    assert target.read_bytes() == b"new"
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
