"""Command-line front end: ``python run.py [case1|case2|case3|track|run|paper|study] ...``.

With no command it runs the main job: every case with the finite-time (alpha = 0.75)
and the asymptotic (alpha = 1) controller, written to ``results/``. ``track --path``
tracks a built-in path or a CSV of waypoints; ``run SCENARIO.yaml`` runs a scenario file;
``paper`` runs everything and writes ``results/report.md``; ``study NAME`` runs one study.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import replace
from pathlib import Path

from pydrake.geometry import Meshcat

from fwmr_drake.app.animation import (exposure_warning, live_meshcat, offline_meshcat,
                                      simulate_with_meshcat, write_html)
from fwmr_drake.app.files import RunFolder, prepare_file
from fwmr_drake.app.outputs import write_json, write_run, write_summary
from fwmr_drake.app.progress import run_progress
from fwmr_drake.app.scenario import ScenarioError, load_scenario
from fwmr_drake.app.study_cli import add_study_commands
from fwmr_drake.core.cases import (ASYMPTOTIC_ALPHA, CASES, FINITE_TIME_ALPHA, at_rest_z2,
                                   case_config)
from fwmr_drake.core.config import (CONTACT_APPROXIMATIONS, DEFAULT_CONTACT_APPROXIMATION,
                                    DEFAULT_PERIOD, DEFAULT_PLANT_STEP, DEFAULT_ROLLERS,
                                    MAX_ROLLERS, MIN_ROLLERS, MOTOR_MODES, PLANTS,
                                    WHEEL_MODELS, MultibodyRobotPlant, PlanarPlant,
                                    PlantSpec, SimulationConfig, plant_spec)
from fwmr_drake.core.control_law import DISCRETIZATIONS, PREDICTIONS, ControlGains
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.core.feasibility import reference_demand
from fwmr_drake.core.observer import (DEFAULT_GATE_SPEED, DEFAULT_LIMIT,
                                      DEFAULT_TIME_CONSTANT_SAMPLES, OBSERVERS,
                                      ObserverOptions)
from fwmr_drake.core.results import RunRecord
from fwmr_drake.core.trajectories import (HEADINGS, CircleReference, FigureEightReference,
                                          LissajousReference, WaypointReference)
from fwmr_drake.core.validation import require_positive
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.drake.multibody.contact import require_contact_approximation
from fwmr_drake.viz.tables import format_seconds

RESULTS = Path("results")


# A negative number in any spelling float() takes (-1, -.5, -1e6, -inf, -nan) is a value,
# not an option; argparse's own pattern knows only -1 and -.5.
NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*(e[-+]?\d+)?|\.\d+(e[-+]?\d+)?|inf(inity)?|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that takes no abbreviated options, reads negative numbers as
    values, and whose errors are one line on stderr and exit code 2."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, allow_abbrev=False, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _path(text: str) -> Path:
    """A path option's value; an empty one (which would mean the current folder) is an
    error."""
    if not text:
        raise argparse.ArgumentTypeError("must not be empty")
    return Path(text)


def _add_run_options(parser: argparse.ArgumentParser, plant: PlantSpec, motor: str,
                     defaults: str = "the case's") -> None:
    """The options of one run: the law, the initial errors, the duration, the motors
    (``motor`` by default), the observer, the plant (``plant`` by default, with its hump),
    and the outputs; ``defaults`` says where the initial errors and the duration default
    from."""
    parser.add_argument("--alpha", type=float, default=FINITE_TIME_ALPHA,
                        help="finite-time exponent in (0.5, 1]; 1 is the asymptotic "
                             "controller (default %(default)s)")
    parser.add_argument("--k-eta", type=float, nargs=3, metavar=("A", "B", "C"),
                        help="diagonal of K_eta (default 2 2 1)")
    parser.add_argument("--k-z", type=float, nargs=3, metavar=("A", "B", "C"),
                        help="diagonal of K_z (default 2 2 1)")
    parser.add_argument("--initial-error", type=float, nargs=3,
                        metavar=("EX", "EY", "ETH"), help="e(0) = eta(0) - eta_d(0) "
                        f"(default: {defaults})")
    parser.add_argument("--initial-z2", type=float, nargs=3, metavar=("ZX", "ZY", "ZTH"),
                        help=f"z2(0) = nu(0) - Psi(0) (default: {defaults})")
    parser.add_argument("--duration", type=float, help="simulated time [s], > 0 "
                        f"(default: {defaults})")
    parser.add_argument("--period", type=float, default=DEFAULT_PERIOD,
                        help="controller sampling period [s], >= 0; 0 is continuous "
                             "control (default %(default)s)")
    parser.add_argument("--discretization", choices=DISCRETIZATIONS, default="explicit",
                        help="how the sampled law evaluates K sig: explicit (the paper's "
                             "law) or implicit (its resolvent form, which converges to "
                             "machine precision under the hold); needs --period > 0 "
                             "(default %(default)s)")
    parser.add_argument("--implicit-step", type=float, metavar="LAMBDA",
                        help="the implicit step lambda [s], > 0; implicit only "
                             "(default 2 x period)")
    parser.add_argument("--prediction", choices=PREDICTIONS, default="none",
                        help="none, or half-step: evaluate the law at the state and "
                             "reference half a period ahead; needs --period > 0 "
                             "(default %(default)s)")
    parser.add_argument("--motor", choices=MOTOR_MODES,
                        help="DC-motor stage: ideal (torque = command) or limited "
                             f"(12 V saturation and back-EMF) (default {motor})")
    parser.add_argument("--observer", choices=OBSERVERS, default="none",
                        help="none (the paper's law) or dob, the speed-gated disturbance "
                             "observer whose estimate the law cancels (default "
                             "%(default)s)")
    parser.add_argument("--observer-time", type=float, metavar="T_F",
                        help="the observer's filter time constant [s], >= the period "
                             f"(default {DEFAULT_TIME_CONSTANT_SAMPLES:g} periods)")
    parser.add_argument("--observer-gate", type=float, metavar="S_C",
                        help="the rim speed [m/s] > 0 at which the observer's gate halves "
                             f"its gain (default {DEFAULT_GATE_SPEED:g})")
    parser.add_argument("--observer-limit", type=float, nargs=3,
                        metavar=("DX", "DY", "DTH"),
                        help="bound of the estimate per component, > 0 [m/s^2, m/s^2, "
                             f"rad/s^2] (default {' '.join(f'{x:g}' for x in DEFAULT_LIMIT)})")
    parser.add_argument("--velocity-noise", type=float, default=0.0, metavar="STD",
                        help="standard deviation of the noise on the measured body "
                             "velocity [m/s, rad/s], >= 0 (default %(default)s)")
    parser.add_argument("--noise-seed", type=int, default=0,
                        help="seed of the velocity noise, >= 0 (default %(default)s)")
    parser.add_argument("--plant", default=plant.name,
                        help=f"plant model, one of {', '.join(PLANTS)} (default %(default)s)")
    parser.add_argument("--wheels", choices=WHEEL_MODELS,
                        help="multibody plant's wheels: carrier (roller-carrier joints) or "
                             "rollers (explicit rollers) (default carrier)")
    parser.add_argument("--rollers", type=int, metavar="N",
                        help=f"with --wheels rollers, rollers per wheel, in [{MIN_ROLLERS}, "
                             f"{MAX_ROLLERS}] (default {DEFAULT_ROLLERS})")
    parser.add_argument("--contact", choices=CONTACT_APPROXIMATIONS,
                        help="multibody plant's discrete contact approximation: lagged, sap "
                             "or similar (Drake's SAP solver), or tamsi on Drake before 1.57 "
                             f"(default {DEFAULT_CONTACT_APPROXIMATION})")
    parser.add_argument("--plant-step", type=float, metavar="SECONDS",
                        help="multibody plant's discrete step [s], > 0, a whole number of "
                             f"them in the controller period (default {DEFAULT_PLANT_STEP:g})")
    parser.set_defaults(default_plant=plant)
    hump = getattr(plant, "hump", None)
    if hump is not None:
        parser.add_argument("--hump-height", type=float, default=hump.height,
                            help="height of the hump [m], in (0, wheel radius); "
                                 "multibody plant (default %(default)s)")
        parser.add_argument("--hump-x", type=float, default=hump.x,
                            help="position of the hump's top along x [m]; multibody "
                                 "plant (default %(default)s)")
    _add_output_options(parser)


def _add_output_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", type=_path, metavar="PATH",
                        help="also write metrics.json to PATH")
    parser.add_argument("--out", type=_path, metavar="DIR",
                        help="output folder (default results/<case>)")
    parser.add_argument("--meshcat", action="store_true",
                        help="open a live Meshcat, print its URL and play the run in it")
    parser.add_argument("--meshcat-host", metavar="HOST",
                        help="with --meshcat, listen on HOST instead of localhost "
                             "(Meshcat has no authentication: anyone who can reach HOST "
                             "sees the scene)")
    parser.add_argument("--realtime", action="store_true",
                        help="with --meshcat, play the run at real-time rate")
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
        _add_run_options(case_parser, definition.plant, definition.motor)
        case_parser.set_defaults(handler=_run_case)
    _add_track_command(commands)
    _add_scenario_command(commands)
    add_study_commands(commands)
    _add_no_animation(parser)
    parser.add_argument("--duration", type=float, dest="main_duration", metavar="DURATION",
                        help="simulated time of every run [s], > 0 (default: each case's)")
    parser.set_defaults(handler=_run_all)
    return parser


# The built-in paths of ``track --path`` and the options that set their fields:
# option dest -> (the paths it applies to, the field it sets).
PATHS = {"circle": CircleReference, "figure8": FigureEightReference,
         "lissajous": LissajousReference}
PATH_OPTIONS = {
    "radius": (("circle",), "radius"),
    "speed": (("circle",), "speed"),
    "size": (("figure8",), "size"),
    "lap_time": (("figure8", "lissajous"), "period"),
    "amplitude": (("lissajous",), "amplitude"),
    "frequencies": (("lissajous",), "frequencies"),
    "phase": (("lissajous",), "phase"),
}


def _add_track_command(commands) -> None:
    track = commands.add_parser(
        "track", help="track your own path: a circle, a figure-eight, a Lissajous curve "
        "or the waypoints of a CSV file", description="Track a built-in path or the "
        "waypoints of a CSV file of t, x, y[, theta] (a C^4 quintic spline through them). "
        "By default the robot starts on the path, at rest, and the run lasts one lap "
        "(or until the last waypoint).")
    track.add_argument("--path", required=True, metavar="{circle,figure8,lissajous,FILE.csv}",
                       help="the path: a built-in one or a CSV file of waypoints")
    circle, eight, lissajous = (PATHS[name]() for name in ("circle", "figure8", "lissajous"))
    track.add_argument("--radius", type=float,
                       help=f"circle: radius [m] (default {circle.radius:g})")
    track.add_argument("--speed", type=float,
                       help=f"circle: speed along it [m/s] (default {circle.speed:g})")
    track.add_argument("--size", type=float,
                       help=f"figure8: length along x [m] (default {eight.size:g})")
    track.add_argument("--lap-time", type=float,
                       help=f"figure8, lissajous: time of one lap [s] (default "
                            f"{eight.period:g}, {lissajous.period:g})")
    track.add_argument("--amplitude", type=float, nargs=2, metavar=("AX", "AY"),
                       help=f"lissajous: amplitudes [m] (default {_listed(lissajous.amplitude)})")
    track.add_argument("--frequencies", type=int, nargs=2, metavar=("A", "B"),
                       help="lissajous: whole frequencies of x and y "
                            f"(default {_listed(lissajous.frequencies)})")
    track.add_argument("--phase", type=float,
                       help=f"lissajous: phase of x [rad] (default {lissajous.phase:g})")
    track.add_argument("--heading", choices=HEADINGS,
                       help="tangent: along the path; fixed: constant; file: the CSV's "
                            "theta column (default: file if the CSV has one, else tangent)")
    track.add_argument("--heading-angle", type=float, default=0.0,
                       help="the fixed heading, or an offset to the tangent's or the file's "
                            "[rad] (default %(default)s)")
    _add_run_options(track, PlanarPlant(), "ideal",
                     defaults="on the path, at rest, for one lap")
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


def _plant_from_args(args):
    """The spec of ``--plant``, with the case's hump (moved by ``--hump-*``) on the
    multibody plant; a case over a hump runs on no other plant."""
    spec = plant_spec(args.plant)
    if args.rollers is not None and args.wheels != "rollers":
        raise ValueError("--rollers needs --wheels rollers")
    if args.wheels is not None:
        if not isinstance(spec, MultibodyRobotPlant):
            raise ValueError(f"--wheels needs plant 'multibody', got plant {args.plant!r}")
        spec = replace(spec, wheels=args.wheels,
                       rollers=DEFAULT_ROLLERS if args.rollers is None else args.rollers)
    options = {}
    if args.contact is not None:
        options["contact_approximation"] = require_contact_approximation(args.contact,
                                                                         "contact")
    if args.plant_step is not None:
        options["time_step"] = require_positive("plant_step", args.plant_step)
    if options:
        if not isinstance(spec, MultibodyRobotPlant):
            raise ValueError(f"--contact and --plant-step need plant 'multibody', got plant "
                             f"{args.plant!r}")
        spec = replace(spec, **options)
    hump = getattr(args.default_plant, "hump", None)
    if hump is None:
        return spec
    if not isinstance(spec, MultibodyRobotPlant):
        raise ValueError(f"{args.command} crosses a hump, which needs plant 'multibody', "
                         f"got plant {args.plant!r}")
    return replace(spec, hump=replace(hump, height=args.hump_height, x=args.hump_x))


def _gains_from_args(args) -> ControlGains:
    return ControlGains(alpha=args.alpha, k_eta=args.k_eta or ControlGains().k_eta,
                        k_z=args.k_z or ControlGains().k_z)


def _loop_overrides(args) -> dict:
    """The fields of the closed loop that the run options set, for a case or a path."""
    return {"gains": _gains_from_args(args), "period": args.period,
            "plant": _plant_from_args(args), "observer": args.observer,
            "observer_options": ObserverOptions(
                args.observer_time,
                DEFAULT_GATE_SPEED if args.observer_gate is None else args.observer_gate,
                tuple(args.observer_limit or DEFAULT_LIMIT)),
            "velocity_noise": args.velocity_noise, "noise_seed": args.noise_seed,
            "discretization": args.discretization, "implicit_step": args.implicit_step,
            "prediction": args.prediction}


def _config_from_args(args):
    overrides = _loop_overrides(args)
    for field in ("initial_error", "initial_z2", "duration", "motor"):
        if getattr(args, field) is not None:
            overrides[field] = getattr(args, field)
    return case_config(args.command, **overrides)


def _trajectory_from_args(args):
    """The reference of ``track --path`` with its options; an option of another path
    than the one chosen is an error."""
    given = [dest for dest in PATH_OPTIONS if getattr(args, dest) is not None]
    heading = {"heading_angle": args.heading_angle}
    if args.path in PATHS:
        for dest in given:
            paths = PATH_OPTIONS[dest][0]
            if args.path not in paths:
                raise ValueError(f"--{dest.replace('_', '-')} applies to --path "
                                 f"{' or '.join(paths)}, not {args.path}")
        fields = {PATH_OPTIONS[dest][1]: getattr(args, dest) for dest in given}
        return PATHS[args.path](**fields, heading=args.heading or "tangent", **heading)
    if given:
        raise ValueError(f"--{given[0].replace('_', '-')} applies to a built-in path, not "
                         f"to the waypoints of {args.path}")
    return WaypointReference.from_csv(args.path, heading=args.heading, **heading)


def _track_config_from_args(args) -> SimulationConfig:
    """The run of ``track``: by default on the path, at rest, for one lap."""
    trajectory = _trajectory_from_args(args)
    overrides = _loop_overrides(args)
    initial_error = tuple(args.initial_error or (0.0, 0.0, 0.0))
    name = args.path if args.path in PATHS else Path(args.path).stem
    return SimulationConfig(
        case=f"track_{name}", trajectory=trajectory, initial_error=initial_error,
        initial_z2=tuple(args.initial_z2 or at_rest_z2(trajectory, initial_error,
                                                       overrides["gains"])),
        duration=args.duration or trajectory.nominal_duration, motor=args.motor or "ideal",
        **overrides)


def _simulate(config, html: Path | None, meshcat: Meshcat | None = None,
              realtime_rate: float = 0.0):
    """Simulate ``config``, drawing it on ``meshcat`` (live) if given, and recording it
    to the standalone HTML file ``html`` if given; a long run says up front how long it
    will take, and shows a progress bar on a terminal."""
    progress = run_progress(config.duration, label=config.case)
    try:
        if meshcat is None and html is None:
            return simulate(config, progress)
        live = meshcat is not None
        meshcat = meshcat or offline_meshcat()
        result = simulate_with_meshcat(config, meshcat, realtime_rate, live=live,
                                       progress=progress)
    finally:
        progress.close()
    if html is not None:
        size = write_html(meshcat, html)
        print(f"animation: {html} ({size / 1e6:.1f} MB)")
    return result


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


def _check_case_flags(args) -> None:
    """Flags that would be silently ignored are errors."""
    if args.observer == "none":
        for flag in ("observer_time", "observer_gate", "observer_limit"):
            if getattr(args, flag) is not None:
                raise ValueError(f"--{flag.replace('_', '-')} needs --observer dob")
    _check_output_flags(args)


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
    _check_case_flags(args)
    _run_config(_config_from_args(args), args)


def _run_track(args) -> None:
    _check_case_flags(args)
    _run_config(_track_config_from_args(args), args)


def _run_scenario(args) -> None:
    _check_output_flags(args)
    _run_config(load_scenario(args.scenario), args)


def _run_config(config: SimulationConfig, args) -> None:
    """Run ``config`` with the output options of ``args`` and write its folder."""
    _warn_if_unfollowable(config)
    # Every output path is checked (and its folder made) before the run.
    folder = RunFolder(args.out or RESULTS / config.case, "--out")
    for option, path in (("--json", args.json), ("--html", args.html)):
        if path is not None:
            prepare_file(path, option)
    html = None if args.no_animation else args.html or folder.path("animation.html")
    meshcat = _live_meshcat(args.meshcat_host or "localhost") if args.meshcat else None
    try:
        result = _simulate(config, html, meshcat, 1.0 if args.realtime else 0.0)
    except DivergenceError:
        folder.discard()
        raise
    record = write_run(result, folder)
    if args.json:
        write_json(record.metrics_json(), args.json)
    _print_run(record, folder.directory)
    if meshcat is not None and sys.stdin.isatty():
        input("The recording replays in the browser. Press Enter to quit. ")


def _run_all(args) -> None:
    records = []
    for case, definition in CASES.items():
        runs = [({"alpha": FINITE_TIME_ALPHA}, case),
                ({"alpha": ASYMPTOTIC_ALPHA}, f"{case}_asymptotic")]
        if definition.paper is not None:   # Cases 1 and 2: also the implicit law
            runs.append(({"alpha": FINITE_TIME_ALPHA, "discretization": "implicit"},
                         f"{case}_implicit"))
        for overrides, name in runs:
            config = case_config(case, **overrides)
            if args.main_duration is not None:
                config = config.with_changes(duration=args.main_duration)
            folder = RunFolder(RESULTS / name, "results/")
            html = None if args.no_animation else folder.path("animation.html")
            record = write_run(_simulate(config, html), folder)
            records.append(record)
            _print_run(record, folder.directory)
    write_summary(records, RESULTS / "summary.md")
    print(f"summary: {RESULTS / 'summary.md'}")


def _print_run(record: RunRecord, out: Path) -> None:
    config, metrics = record.config, record.metrics
    law = "".join(f" {value}" for value, default in ((config.discretization, "explicit"),
                                                     (config.prediction, "none"))
                  if value != default)
    print(f"{config.case} alpha={config.gains.alpha:g}{law}: settling e "
          f"{format_seconds(metrics.settling_time_eta)}, "
          f"z2 {format_seconds(metrics.settling_time_z2)}, bound T "
          f"{format_seconds(metrics.bound_T, 4)}, TV "
          f"{', '.join(f'{v:.2f}' for v in metrics.tv_tau_bar)}, "
          f"real-time factor {record.real_time_factor:.0f} -> {out}")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.handler(args)
    except ScenarioError as error:   # names its file and key already
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    except ValueError as error:
        parser.exit(2, f"{parser.prog}: error: {_name_option(str(error), parser)}\n")
    except DivergenceError as error:
        parser.exit(1, f"{parser.prog}: error: {error}\n")
    except OSError as error:   # a write that failed after the checks: a full disk, say
        parser.exit(1, f"{parser.prog}: error: cannot write "
                       f"{error.filename or 'the outputs'}: {error.strerror or error}\n")
    return 0


def _option_strings(parser: argparse.ArgumentParser) -> set[str]:
    """Every option string of ``parser`` and of its subcommands."""
    options = set()
    for action in parser._actions:
        options.update(action.option_strings)
        if isinstance(action, argparse._SubParsersAction):
            for subparser in action.choices.values():
                options |= _option_strings(subparser)
    return options


def _name_option(message: str, parser: argparse.ArgumentParser) -> str:
    """A message that starts with a parameter's name (``k_eta must be ...``) names its
    option instead (``--k-eta must be ...``), where the CLI has one."""
    match = re.match(r"([a-z][a-z0-9_]*)\b", message)
    if match:
        option = "--" + match.group(1).replace("_", "-")
        if option in _option_strings(parser):
            return option + message[match.end():]
    return message


if __name__ == "__main__":
    sys.exit(main())
