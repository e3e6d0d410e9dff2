"""Command-line front end: ``python run.py [case1|case2|case3|track|run|paper|study] ...``.

With no command it runs the main job: every case with the finite-time (alpha = 0.75)
and the asymptotic (alpha = 1) controller, written to ``results/``. ``track --path``
tracks a built-in path or a CSV of waypoints; ``run SCENARIO.yaml`` runs a scenario file;
``paper`` runs everything and writes ``results/report.md``; ``study NAME`` runs one study.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from pydrake.geometry import Meshcat

from fwmr_drake.app.animation import (exposure_warning, live_meshcat, offline_meshcat,
                                      simulate_with_meshcat, write_html)
from fwmr_drake.app.execution import Execution
from fwmr_drake.app.files import RunFolder, prepare_file
from fwmr_drake.app.outputs import (comparison_file, law_kind, save_figure, write_json,
                                    write_run, write_summary)
from fwmr_drake.app.progress import run_progress
from fwmr_drake.app.run_options import (PATHS, add_path_options, add_run_options,
                                        command_options, dest_of, name_option,
                                        naming_options, path_reference, run_config)
from fwmr_drake.app.scenario import ScenarioError, load_scenario
from fwmr_drake.app.study_cli import add_study_commands
from fwmr_drake.core.cases import (ASYMPTOTIC_ALPHA, CASES, FINITE_TIME_ALPHA, at_rest_z2,
                                   case_config)
from fwmr_drake.core.config import FiniteTimeBackstepping, PlanarPlant, SimulationConfig
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.core.feasibility import reference_demand
from fwmr_drake.core.results import Result, RunRecord
from fwmr_drake.core.validation import message_line
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.viz.hump_plots import comparison_figure
from fwmr_drake.viz.tables import format_seconds, settling_cell

RESULTS = Path("results")


# A negative number in any spelling float() takes (-1, -.5, -1e6, -inf, -nan) is a value,
# not an option; argparse's own pattern knows only -1 and -.5.
NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*(e[-+]?\d+)?|\.\d+(e[-+]?\d+)?|inf(inity)?|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that takes no abbreviated options, reads negative numbers as
    values, and whose errors are one line on stderr and exit code 2.

    It keeps the flag of each option added to it directly by the option's name
    (``option_names["seed"] == "--seed"``), and the parsed arguments carry the names of
    the command that parsed them, so that :func:`main` can name the option in an error
    that names the parameter (``seed must be ...``). The run options, in the help's
    sections, name their own errors (:func:`fwmr_drake.app.run_options.run_config`).
    """

    def __init__(self, *args, **kwargs):
        self.option_names: dict[str, str] = {}
        super().__init__(*args, allow_abbrev=False, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER
        # A subcommand's defaults override its parent's, so the innermost command's
        # names reach the parsed arguments.
        self.set_defaults(option_names=self.option_names)

    def add_argument(self, *args, **kwargs):
        action = super().add_argument(*args, **kwargs)
        self.option_names.update((dest_of(flag), flag) for flag in action.option_strings
                                 if flag.startswith("--"))
        return action

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _path(text: str) -> Path:
    """A path option's value; an empty one (which would mean the current folder) is an
    error."""
    if not text:
        raise argparse.ArgumentTypeError("must not be empty")
    return Path(text)


def _add_output_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", type=_path, metavar="PATH",
                        help="also write metrics.json to PATH")
    parser.add_argument("--out", type=_path, metavar="DIR",
                        help="output folder (default results/<case>)")
    parser.add_argument("--meshcat", action="store_true",
                        help="open a live Meshcat, print its URL and play the run in it; "
                             "on a terminal it waits for Enter before the run (open the "
                             "URL first) and again before it quits (the browser replays "
                             "the recording meanwhile)")
    parser.add_argument("--meshcat-host", metavar="HOST",
                        help="with --meshcat, listen on HOST instead of localhost "
                             "(Meshcat has no authentication: anyone who can reach HOST "
                             "sees the scene)")
    parser.add_argument("--realtime", action="store_true",
                        help="with --meshcat, play the run at real-time rate (the "
                             "printed line then gives no real-time factor)")
    parser.add_argument("--html", type=_path, metavar="PATH",
                        help="where to write the standalone animation "
                             "(default <out>/animation.html)")
    _add_no_animation(parser, default=argparse.SUPPRESS)


def _add_no_animation(parser: argparse.ArgumentParser, default=False) -> None:
    """``--no-animation``; a subcommand's takes ``default`` SUPPRESS, so that the flag
    given before the subcommand (``run.py --no-animation case1``) stands."""
    parser.add_argument("--no-animation", action="store_true", default=default,
                        help="do not record the Meshcat animation.html")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="run.py",
        description="Finite-time trajectory tracking of a four-wheeled mecanum robot. "
                    "Without a command, runs every case with the finite-time and the "
                    "asymptotic controller and writes results/ and results/summary.md.")
    commands = parser.add_subparsers(
        dest="command", parser_class=_Parser,
        metavar="{" + ",".join([*CASES, "track", "run", "paper", "study"]) + "}")
    for name, definition in CASES.items():
        case_parser = commands.add_parser(name, help=definition.title,
                                          description=definition.title)
        add_run_options(case_parser, definition.plant, definition.motor,
                        start="the case's")
        _add_output_options(case_parser)
        case_parser.set_defaults(handler=_run_case)
    _add_track_command(commands)
    _add_scenario_command(commands)
    add_study_commands(commands)
    _add_no_animation(parser)
    parser.add_argument("--duration", type=float, dest="main_duration", metavar="SECONDS",
                        help="simulated time of every run [s], > 0 (default: each case's)")
    parser.set_defaults(handler=_run_all)
    return parser


def _add_track_command(commands) -> None:
    track = commands.add_parser(
        "track", help="track your own path: a circle, a figure-eight, a Lissajous curve "
        "or the waypoints of a CSV file", description="Track a built-in path or the "
        "waypoints of a CSV file of t, x, y[, theta] (a C^4 quintic spline through them). "
        "By default the robot starts on the path, at rest, and the run lasts one lap "
        "(or until the last waypoint).")
    track.add_argument("--path", required=True,
                       metavar=f"{{{','.join(PATHS)},FILE.csv}}",
                       help="the path: a built-in one or a CSV file of waypoints")
    add_path_options(track.add_argument_group("the path"))
    add_run_options(track, PlanarPlant(), "ideal",
                    start="on the path, at rest, for one lap")
    _add_output_options(track)
    track.set_defaults(handler=_run_track)


def _add_scenario_command(commands) -> None:
    run = commands.add_parser(
        "run", help="run a scenario file (see examples/)",
        description="Run the scenario file SCENARIO.yaml: a SimulationConfig in Drake's "
                    "typed YAML. Every run folder holds the scenario.yaml that reproduces it.")
    run.add_argument("scenario", type=Path, metavar="SCENARIO.yaml", help="the scenario file")
    _add_output_options(run)
    run.set_defaults(handler=_run_scenario)


def _listed(values) -> str:
    return " ".join(f"{value:g}" for value in values)



def _simulate(config, html: Path | None, meshcat: Meshcat | None = None,
              realtime_rate: float = 0.0, progress: bool = True):
    """Simulate ``config``, drawing it on ``meshcat`` (live) if given, and recording it
    to the standalone HTML file ``html`` if given; return the result and the size of
    the HTML file [bytes] (``None`` without one). With ``progress``, a long run says up
    front how long it will take, and shows a progress bar on a terminal."""
    bar = run_progress(config.duration, label=config.case) if progress else None
    try:
        if meshcat is None and html is None:
            return simulate(config, bar), None
        live = meshcat is not None
        meshcat = meshcat or offline_meshcat()
        result = simulate_with_meshcat(config, meshcat, realtime_rate, live=live,
                                       progress=bar)
    finally:
        if bar is not None:
            bar.close()
    return result, None if html is None else write_html(meshcat, html)


def _print_animation(path: Path, size: int | None) -> None:
    if size is not None:
        print(f"animation: {path} ({size / 1e6:.1f} MB)")


def _warn_if_unfollowable(config: SimulationConfig) -> None:
    """Warn on stderr if following the reference asks more than the motors give."""
    warning = reference_demand(config.trajectory, config.duration, config.robot).warning()
    if warning is not None:
        print(f"warning: {warning}", file=sys.stderr, flush=True)


def _live_meshcat(host: str) -> Meshcat:
    meshcat = live_meshcat(host)
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    warning = exposure_warning(host)
    if warning is not None:
        print(f"warning: {warning}", file=sys.stderr, flush=True)
    if sys.stdin.isatty():
        input("Open it in a browser, then press Enter to start the run. ")
    return meshcat


def _check_output_flags(args) -> None:
    """The output flags that would be silently ignored are errors."""
    if not args.meshcat:
        for flag, given in (("--realtime", args.realtime),
                            ("--meshcat-host", args.meshcat_host is not None)):
            if given:
                raise ValueError(f"{flag} needs --meshcat")
    if args.no_animation and args.html is not None:
        raise ValueError("--html and --no-animation conflict: --html writes the "
                         "animation that --no-animation turns off")


def _run_case(args) -> None:
    _check_output_flags(args)
    _run_with_options(args, partial(case_config, args.command),
                      CASES[args.command].plant)


def _run_track(args) -> None:
    _check_output_flags(args)
    trajectory = path_reference(args)
    # The run's name (and default folder) is the path's, or the file's made plain.
    name = args.path if args.path in PATHS else re.sub(r"[^A-Za-z0-9_.+-]", "_",
                                                       Path(args.path).stem)[:50]

    def build(**fields) -> SimulationConfig:
        """By default on the path, at rest, for one lap."""
        fields.setdefault("initial_error", (0.0, 0.0, 0.0))
        if "initial_z2" not in fields:
            fields["initial_z2"] = at_rest_z2(trajectory, fields["initial_error"],
                                              fields.get("gains", ControlGains()))
        fields.setdefault("duration", trajectory.nominal_duration)
        return SimulationConfig(case=f"track_{name}", trajectory=trajectory, **fields)

    _run_with_options(args, build, PlanarPlant())


def _run_with_options(args, build, plant) -> None:
    """Run the config that the run options make (:func:`run_config`); an error of the
    run itself that names a field (the duration a ground cannot hold, say) names its
    option too."""
    with naming_options(command_options(plant)):
        _run_config(run_config(args, build, plant, args.command), args)


def _run_scenario(args) -> None:
    _check_output_flags(args)
    _run_config(load_scenario(args.scenario), args)


def _run_config(config: SimulationConfig, args) -> None:
    """Run ``config`` with the output options of ``args`` and write its folder."""
    _warn_if_unfollowable(config)
    # Every output path is checked (and its folder made) before the run.
    folder = RunFolder(args.out or RESULTS / config.case, "--out")
    with folder.discarded_on_error():
        for option, path in (("--json", args.json), ("--html", args.html)):
            if path is not None:
                prepare_file(path, option)
        html = None if args.no_animation else args.html or folder.path("animation.html")
        meshcat = _live_meshcat(args.meshcat_host or "localhost") if args.meshcat else None
        result, size = _simulate(config, html, meshcat, 1.0 if args.realtime else 0.0)
    record = write_run(result, folder)
    if args.json:
        write_json(record.metrics_json(), args.json)
    _print_animation(args.html or folder.directory / "animation.html", size)
    _print_run(record, folder.directory, realtime=args.realtime)
    if meshcat is not None and sys.stdin.isatty():
        input("The recording replays in the browser. Press Enter to quit. ")


@dataclass(frozen=True)
class MainJobRun:
    """A task of the main job (:func:`main_job_runs`): one run, written to its folder
    ``directory`` with its animation if ``animation``. Its result is the run's
    :class:`~fwmr_drake.core.results.Result`, its record and the animation's size
    [bytes] (``None`` without one)."""

    config: SimulationConfig
    directory: Path
    animation: bool

    def run(self) -> tuple[Result, RunRecord, int | None]:
        folder = RunFolder(self.directory, "results/")
        with folder.discarded_on_error():
            html = folder.path("animation.html") if self.animation else None
            result, size = _simulate(self.config, html, progress=False)
        return result, write_run(result, folder), size


def main_job_runs(duration: float | None = None, animation: bool = True,
                  out: Path = RESULTS) -> list[MainJobRun]:
    """The runs of ``python run.py``: every case with the finite-time and the asymptotic
    law, Cases 1 and 2 also with the implicit law; each run's folder under ``out`` is
    checked here, before any work."""
    runs = []
    for case, definition in CASES.items():
        variants = [({"alpha": FINITE_TIME_ALPHA}, case),
                    ({"alpha": ASYMPTOTIC_ALPHA}, f"{case}_asymptotic")]
        if definition.paper is not None:   # Cases 1 and 2: also the implicit law
            variants.append(({"alpha": FINITE_TIME_ALPHA, "controller":
                              FiniteTimeBackstepping(discretization="implicit")},
                             f"{case}_implicit"))
        for overrides, name in variants:
            config = case_config(case, **overrides)
            if duration is not None:
                config = config.with_changes(duration=duration)
            runs.append(MainJobRun(config, RunFolder(out / name, "results/").directory,
                                   animation))
    return runs


def _run_all(args) -> None:
    runs = main_job_runs(args.main_duration, not args.no_animation)
    execution = Execution(cache_dir=None, progress=False)
    simulated = sum(run.config.duration for run in runs)
    print(f"{len(runs)} runs, {simulated:g} s simulated in all, on "
          f"{execution.worker_count(len(runs))} processes", flush=True)
    # the costly runs first, so that no process is left with one at the end
    order = sorted(range(len(runs)), key=lambda i: (isinstance(runs[i].config.plant,
                                                               PlanarPlant),
                                                    -runs[i].config.duration))
    finished = dict(zip(order, execution.map([runs[i] for i in order], "runs")))
    records, by_case = [], {}
    for index, run in enumerate(runs):
        result, record, size = finished[index]
        _print_animation(run.directory / "animation.html", size)
        _print_run(record, run.directory)
        records.append(record)
        by_case.setdefault(result.config.case, {}).setdefault(law_kind(result.config),
                                                              result)
    for case, results in by_case.items():
        path = RESULTS / comparison_file(case)
        save_figure(comparison_figure(results["finite"], results["asymptotic"]), path)
        print(f"finite time against asymptotic: {path}")
    write_summary(records, RESULTS / "summary.md")
    print(f"summary: {RESULTS / 'summary.md'}")


def _law_name(controller) -> str:
    """The controller as a run's line names it: the finite-time law by its options that
    differ from the paper's, any other controller by its name."""
    if not isinstance(controller, FiniteTimeBackstepping):
        return f" {controller.name}"
    return "".join(f" {value}" for value, default in ((controller.discretization, "explicit"),
                                                      (controller.prediction, "none"))
                   if value != default)


def _print_run(record: RunRecord, out: Path, realtime: bool = False) -> None:
    config, metrics = record.config, record.metrics
    law = _law_name(config.controller)
    print(f"{config.case} alpha={config.gains.alpha:g}{law}: settling e "
          f"{settling_cell(metrics.settling_time_eta, metrics.steady_band_eta)}, "
          f"z2 {settling_cell(metrics.settling_time_z2, metrics.steady_band_z2)}, bound T "
          f"{format_seconds(metrics.bound_T, 4)}, TV "
          f"{', '.join(f'{v:.2f}' for v in metrics.tv_tau_bar)}, "
          + ("played at real time" if realtime else
             f"real-time factor {record.real_time_factor:.0f}") + f" -> {out}")


class Terminated(BaseException):
    """SIGTERM, raised in the main thread like Ctrl-C's KeyboardInterrupt, so that the
    same clean-up runs: the workers stopped, no partial outputs or cache entries."""


def _terminate(signum, frame):
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv``; errors exit with one line: 2 for bad input, 1 for
    a failed run, 130 for Ctrl-C and 143 for SIGTERM (``interrupted``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        args.handler(args)
    except KeyboardInterrupt:
        parser.exit(130, f"{parser.prog}: interrupted\n")
    except Terminated:
        parser.exit(143, f"{parser.prog}: interrupted\n")
    except ScenarioError as error:   # names its file and key already
        parser.exit(2, f"{parser.prog}: error: {message_line(str(error))}\n")
    except ValueError as error:
        parser.exit(2, f"{parser.prog}: error: "
                       f"{message_line(name_option(str(error), args.option_names))}\n")
    except DivergenceError as error:
        parser.exit(1, f"{parser.prog}: error: {message_line(str(error))}\n")
    except OSError as error:   # a write that failed after the checks: a full disk, say
        parser.exit(1, f"{parser.prog}: error: cannot write "
                       f"{error.filename or 'the outputs'}: {error.strerror or error}\n")
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == "__main__":
    sys.exit(main())
