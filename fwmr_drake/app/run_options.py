"""The command line's run options, each declared once: its flag, the field of the run it
sets, its type, its unit and range (in its help) and its documented default.

The tables:

- :data:`LAW_OPTIONS`, :data:`START_OPTIONS` and :data:`MOTOR_OPTIONS` set fields of
  :class:`~fwmr_drake.core.config.SimulationConfig`, where a dotted field reaches into
  the config's gains (``gains.alpha``);
- :data:`PLANT` (``--plant``) picks a spec of :data:`~fwmr_drake.core.config.PLANTS`, and
  :data:`PLANT_OPTIONS` holds each spec type's own options, the fields of that spec they
  set. Every run command offers them all, each applying to the specs of its type, so a new
  spec adds its options with one entry there;
- :data:`CONTROLLER` (``--controller``) picks a controller of the registry
  (:data:`fwmr_drake.drake.controllers.CONTROLLERS`), and :data:`CONTROLLER_OPTIONS`
  holds each one's options: the finite-time law's by hand (:data:`FINITE_TIME_OPTIONS`,
  dotted fields reaching into its observer options), every other controller's derived
  from its spec's fields (``--pid-kp`` sets ``kp`` of the PID spec, its help the field's
  entry in the spec's ``Attributes``), so a controller appears by registration only;
- :data:`HUMP_OPTIONS` move the hump of a case that crosses one;
- :data:`PATH_OPTIONS`, one entry per built-in path type of ``track --path``.

Every time is in seconds, and every help gives its unit in brackets. :func:`run_config`
builds a command's run from the options given, and an error that names the field an
option sets (``time_step must divide ...``) names the option instead
(``--plant-step must divide ...``).
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import MISSING, dataclass, fields, replace

import typing

from fwmr_drake.core.config import (CONTACT_APPROXIMATIONS, DEFAULT_PERIOD, MAX_ROLLERS,
                                    MIN_ROLLERS, MOTOR_MODES, PLANTS, WHEEL_MODELS,
                                    ControllerSpec, FiniteTimeBackstepping,
                                    MultibodyRobotPlant, PlantSpec, SimulationConfig,
                                    plant_spec)
from fwmr_drake.core.control_law import DISCRETIZATIONS, PREDICTIONS, ControlGains
from fwmr_drake.core.model import DcMotorParameters
from fwmr_drake.core.observer import (DEFAULT_TIME_CONSTANT_SAMPLES, OBSERVERS,
                                      ObserverOptions)
from fwmr_drake.core.sensors import (ENCODER_DECODINGS, ESTIMATORS, MAX_DELAY_SAMPLES,
                                     MAX_ENCODER_CPR, POSE_SOURCES, SENSOR_PRESETS,
                                     sensor_preset)
from fwmr_drake.core.trajectories import (HEADINGS, CircleReference, FigureEightReference,
                                          LissajousReference, PlanarPath, WaypointReference)
from fwmr_drake.drake.controllers import CONTROLLERS, controller_spec
from fwmr_drake.drake.multibody.contact import (available_contact_approximations, drake_version,
                                               require_contact_approximation)


@dataclass(frozen=True)
class RunOption:
    """One command-line option and the field of the run that it sets.

    Attributes:
        flag: the option, ``--observer-time``; argparse keeps its value as :attr:`dest`.
        field: the field it sets: of the run's SimulationConfig, dotted into the config's
            dataclasses (``observer_options.time_constant``), or of the spec whose table
            holds the option (``time_step`` of a MultibodyRobotPlant).
        help: what it sets, with its unit in brackets and its allowed range.
        type: reads one command-line word (float, int or str).
        nargs: how many values it takes; ``None`` for one.
        metavar: the name of the value, or of each value, in the help.
        choices: the words it accepts, when they are a fixed set.
        default: the value the run has without the option, for the help; ``None`` when
            the command gives it (:func:`add_run_options`) or it is no one value.
        default_text: the default in words, where it is no one value (``2 periods``).
        convert: turns the value read into the field's value (the spec of a plant
            name), or checks it against what this installation offers; raises
            ValueError naming the field.
        needs: ``(flag, value)``: the option means something only with that other option
            given that value, so without it the option is an error.
    """

    flag: str
    field: str
    help: str
    type: Callable[[str], object] = float
    nargs: int | None = None
    metavar: str | tuple[str, ...] | None = None
    choices: tuple[str, ...] | None = None
    default: object = None
    default_text: str | None = None
    convert: Callable[[object], object] | None = None
    needs: tuple[str, str] | None = None

    @property
    def dest(self) -> str:
        """The name of the option's value in the parsed arguments, ``observer_time``."""
        return dest_of(self.flag)

    @property
    def names(self) -> tuple[str, ...]:
        """The names an error may give the value: the option's own and its field's."""
        return tuple(dict.fromkeys((self.dest, self.field.rsplit(".", 1)[-1])))

    def add_to(self, parser, default: str | None = None) -> None:
        """Add the option to ``parser`` (a parser or an argument group); ``default``
        shows the default where the command gives it."""
        text = self.help
        if self.needs is not None:
            text += f"; needs {' '.join(self.needs)}"
        if default is None:
            default = self.default_text or (None if self.default is None
                                            else shown(self.default))
        if default is not None:
            text += f" (default: {default})"
        parser.add_argument(self.flag, type=self.type, nargs=self.nargs,
                            metavar=self.metavar, choices=self.choices,
                            help=text.replace("%", "%%"))

    def given(self, args: argparse.Namespace) -> bool:
        return getattr(args, self.dest) is not None

    def value(self, args: argparse.Namespace):
        """The field's value that the option gives in ``args``."""
        value = getattr(args, self.dest)
        if self.nargs is not None:
            value = tuple(value)
        return value if self.convert is None else self.convert(value)


def dest_of(flag: str) -> str:
    """The name of an option's value in the parsed arguments: ``--k-eta`` keeps
    ``k_eta``."""
    return flag.removeprefix("--").replace("-", "_")


def shown(value) -> str:
    """A default as the help shows it: numbers by ``:g``, a tuple's values spaced."""
    if isinstance(value, tuple):
        return " ".join(shown(item) for item in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


# --------------------------------------------------------------------------- the tables

_GAINS = ControlGains()


def _diagonal(matrix) -> tuple[float, ...]:
    return tuple(float(row[i]) for i, row in enumerate(matrix))


LAW_OPTIONS = (
    RunOption("--alpha", "gains.alpha", "finite-time exponent in (0.5, 1]; 1 is the "
              "asymptotic controller", default=_GAINS.alpha),
    RunOption("--k-eta", "gains.k_eta", "diagonal of K_eta, > 0", nargs=3,
              metavar=("A", "B", "C"), default=_diagonal(_GAINS.k_eta)),
    RunOption("--k-z", "gains.k_z", "diagonal of K_z, > 0", nargs=3,
              metavar=("A", "B", "C"), default=_diagonal(_GAINS.k_z)),
    RunOption("--period", "period", "the controller's sampling period [s], >= 0; 0 is "
              "continuous control", metavar="SECONDS", default=DEFAULT_PERIOD),
)

_OBSERVER = ObserverOptions()
_DOB = ("--observer", "dob")

#: The finite-time law's options, fields of its FiniteTimeBackstepping spec.
FINITE_TIME_OPTIONS = (
    RunOption("--discretization", "discretization", "how the sampled law evaluates "
              "K sig: explicit (the paper's law) or implicit (its resolvent form, which "
              "converges to machine precision under the hold); needs --period > 0",
              type=str, choices=DISCRETIZATIONS, default="explicit"),
    RunOption("--implicit-step", "implicit_step", "the implicit step lambda [s], > 0; "
              "implicit only", metavar="LAMBDA", default_text="2 periods"),
    RunOption("--prediction", "prediction", "none, or half-step: evaluate the law at the "
              "state and reference half a period ahead; needs --period > 0", type=str,
              choices=PREDICTIONS, default="none"),
    RunOption("--observer", "observer", "none (the paper's law) or dob, the speed-gated "
              "disturbance observer whose estimate the law cancels", type=str,
              choices=OBSERVERS, default="none"),
    RunOption("--observer-time", "observer_options.time_constant", "the observer's filter "
              "time constant T_f [s], >= the period", metavar="T_F", needs=_DOB,
              default_text=f"{DEFAULT_TIME_CONSTANT_SAMPLES:g} periods"),
    RunOption("--observer-gate", "observer_options.gate_speed", "the rim speed [m/s], > 0, "
              "at which the observer's gate halves its gain", metavar="S_C", needs=_DOB,
              default=_OBSERVER.gate_speed),
    RunOption("--observer-limit", "observer_options.limit", "bound of the estimate per "
              "component [m/s^2, m/s^2, rad/s^2], > 0", nargs=3,
              metavar=("DX", "DY", "DTH"), needs=_DOB, default=_OBSERVER.limit),
)

START_OPTIONS = (
    RunOption("--initial-error", "initial_error", "e(0) = eta(0) - eta_d(0) [m, m, rad]",
              nargs=3, metavar=("EX", "EY", "ETH")),
    RunOption("--initial-z2", "initial_z2", "z2(0) = nu(0) - Psi(0) [m/s, m/s, rad/s]",
              nargs=3, metavar=("ZX", "ZY", "ZTH")),
    RunOption("--duration", "duration", "simulated time [s], > 0", metavar="SECONDS"),
)

MOTOR_OPTIONS = (
    RunOption("--motor", "motor", "DC-motor stage: ideal (torque = command) or limited "
              f"({DcMotorParameters().supply_voltage:g} V saturation and back-EMF)",
              type=str, choices=MOTOR_MODES),
    RunOption("--torque-limit", "wheel_torque_limit", "the drives' wheel-torque limit "
              "[N m], > 0, which scales the four commands together to keep the direction "
              "of motion", metavar="N_M", default_text="none"),
    RunOption("--battery-resistance", "battery_resistance", "the internal resistance "
              "of the battery that feeds the limited motors [ohm], in [0, "
              f"{DcMotorParameters().armature_resistance:g}]; needs --motor limited",
              metavar="OHM", default=0.0),
    RunOption("--velocity-noise", "velocity_noise", "standard deviation of the noise on "
              "the measured body velocity [m/s, m/s, rad/s], >= 0", metavar="STD",
              default=0.0),
    RunOption("--noise-seed", "noise_seed", "seed of the velocity noise, >= 0", type=int,
              default=0),
)

# A preset picks the whole SensorSpec; an option of a field overrides the preset's.
SENSOR_OPTIONS = (
    RunOption("--sensors", "sensors", "the sensing preset: ideal (the exact state) or "
              "nexus (768-count encoders read 1x, a gyro of 0.05 deg/s rms at 100 Hz with "
              "a 0.2 deg/s bias, a one-sample delay, the pose exact); the options below "
              "override it", type=str, choices=tuple(SENSOR_PRESETS),
              convert=sensor_preset, default="ideal"),
    RunOption("--encoder-cpr", "sensors.encoder_cpr", "encoder counts per wheel "
              f"revolution, in [1, {MAX_ENCODER_CPR}]", type=int, metavar="N",
              default_text="no encoders"),
    RunOption("--encoder-decoding", "sensors.encoder_decoding", "edges counted per count "
              "(1x, 2x or 4x decoding)", type=int, choices=ENCODER_DECODINGS, default=1),
    RunOption("--gyro-noise", "sensors.gyro_noise", "the gyro's white-noise density "
              "[rad/s/sqrt(Hz)], >= 0", metavar="DENSITY", default=0.0),
    RunOption("--gyro-bias", "sensors.gyro_bias", "the gyro's constant bias [rad/s]",
              metavar="RATE", default=0.0),
    RunOption("--gyro-bias-walk", "sensors.gyro_bias_walk", "the density of the gyro "
              "bias's random walk [rad/s/sqrt(s)], >= 0", metavar="DENSITY", default=0.0),
    RunOption("--pose", "sensors.pose", "the measured pose: exact (motion capture) or "
              "odometry (dead-reckoned from the encoders and the gyro)", type=str,
              choices=POSE_SOURCES, default="exact"),
    RunOption("--delay-samples", "sensors.delay_samples", "the measurement's delay in "
              f"control periods, in [0, {MAX_DELAY_SAMPLES}]", type=int, metavar="K",
              default=0),
    RunOption("--estimator", "sensors.estimator", "the velocity from the encoders: "
              "difference (counts over one period), kalman (a Kalman filter per wheel "
              "driven by the command sent) or kalman-disturbance (with the disturbance, "
              "in place of --observer dob); kalman ones predict over the delay", type=str,
              choices=ESTIMATORS, default_text="difference with encoders"),
)

#: The options that set fields of the config, by the help's section.
CONFIG_SECTIONS = {"the law": LAW_OPTIONS, "the start": START_OPTIONS,
                   "the motors and the measurement": MOTOR_OPTIONS,
                   "the sensors": SENSOR_OPTIONS}
CONFIG_OPTIONS = tuple(option for options in CONFIG_SECTIONS.values() for option in options)

PLANT = RunOption("--plant", "plant", f"plant model, one of {', '.join(PLANTS)}",
                  type=str, convert=plant_spec)

PLANT_OPTIONS: dict[type[PlantSpec], tuple[RunOption, ...]] = {
    MultibodyRobotPlant: (
        RunOption("--wheels", "wheels", "wheel model, carrier (roller-carrier joints) or "
                  "rollers (explicit rollers)", type=str, choices=WHEEL_MODELS),
        RunOption("--rollers", "rollers", f"rollers per wheel, in [{MIN_ROLLERS}, "
                  f"{MAX_ROLLERS}]", type=int, metavar="N", needs=("--wheels", "rollers")),
        RunOption("--contact", "contact_approximation", "Drake's discrete contact "
                  f"approximation, of those Drake {drake_version()} offers: lagged, sap or "
                  "similar (Drake's SAP solver)"
                  + (", or tamsi" if "tamsi" in available_contact_approximations() else ""),
                  type=str, choices=CONTACT_APPROXIMATIONS,
                  metavar="{" + ",".join(available_contact_approximations()) + "}",
                  convert=require_contact_approximation),
        RunOption("--plant-step", "time_step", "the MultibodyPlant's discrete step [s], "
                  "> 0, a whole number of them in the controller period",
                  metavar="SECONDS"),
    ),
}

CONTROLLER = RunOption("--controller", "controller", "the controller, one of "
                       f"{', '.join(CONTROLLERS)}", type=str, choices=tuple(CONTROLLERS),
                       default=FiniteTimeBackstepping.name, convert=controller_spec)


def spec_options(spec_type: type) -> tuple[RunOption, ...]:
    """The options of a spec type derived from its fields: ``--<name>-<field>`` for each
    field of a plain type (float, int, str, or a tuple of floats of the default's
    length), with the field's entry in the class docstring's ``Attributes`` as help
    and the words of :attr:`~fwmr_drake.core.config.ControllerSpec.field_choices` as its
    choices; each needs ``--controller <name>``."""
    hints, helps = typing.get_type_hints(spec_type), _attribute_help(spec_type)
    options = []
    for item in fields(spec_type):
        hint, default = hints[item.name], item.default
        nargs = len(default) if isinstance(default, tuple) else None
        kind = float if nargs else hint
        if kind not in (float, int, str):
            raise TypeError(f"{spec_type.__name__}.{item.name}: a command-line option "
                            f"needs a float, int, str or tuple field, got {hint}")
        flag = f"--{spec_type.name}-{item.name.replace('_', '-')}"
        options.append(RunOption(flag, item.name, helps.get(item.name, item.name),
                                 type=kind, nargs=nargs, default=default,
                                 choices=spec_type.field_choices.get(item.name),
                                 metavar=nargs and tuple("ABCDEFGH"[:nargs]),
                                 needs=(CONTROLLER.flag, spec_type.name)))
    return tuple(options)


def _attribute_help(cls: type) -> dict[str, str]:
    """Each field's text in the Google-style ``Attributes:`` section of ``cls``'s
    docstring, joined into one line."""
    helps, current, inside = {}, None, False
    for line in (cls.__doc__ or "").splitlines():
        text = line.strip()
        if text == "Attributes:":
            inside = True
        elif inside and not text:
            if current is not None:
                break
        elif inside:
            match = re.match(r"(\w+): (.*)", text)
            if match and match.group(1) in {f.name for f in fields(cls)}:
                current = match.group(1)
                helps[current] = match.group(2)
            elif current is not None:
                helps[current] += " " + text
    return helps


#: Each controller's options by its spec type: the finite-time law's, every other
#: registered controller's from its spec's fields.
CONTROLLER_OPTIONS: dict[type[ControllerSpec], tuple[RunOption, ...]] = {
    spec_type: FINITE_TIME_OPTIONS if spec_type is FiniteTimeBackstepping
    else spec_options(spec_type) for spec_type in CONTROLLERS.values()}
_CONTROLLER_SPECS = {name: spec_type() for name, spec_type in CONTROLLERS.items()}

HUMP_OPTIONS = (
    RunOption("--hump-height", "height", "height of the hump [m], in (0, wheel radius)"),
    RunOption("--hump-x", "x", "position of the hump's top along x [m]"),
)

_LAP_TIME = RunOption("--lap-time", "period", "time of one lap [s]", metavar="SECONDS")

PATH_OPTIONS: dict[type, tuple[RunOption, ...]] = {
    CircleReference: (RunOption("--radius", "radius", "radius [m]"),
                      RunOption("--speed", "speed", "speed along it [m/s]")),
    FigureEightReference: (RunOption("--size", "size", "length along x [m]"), _LAP_TIME),
    LissajousReference: (
        RunOption("--amplitude", "amplitude", "amplitudes [m]", nargs=2,
                  metavar=("AX", "AY")),
        RunOption("--frequencies", "frequencies", "whole frequencies of x and y",
                  type=int, nargs=2, metavar=("A", "B")),
        RunOption("--phase", "phase", "phase of x [rad]"),
        _LAP_TIME),
}

#: The heading of any path, a built-in one or the waypoints of a CSV file.
HEADING_OPTIONS = (
    RunOption("--heading", "heading", "tangent: along the path; fixed: constant; file: "
              "the CSV's theta column", type=str, choices=HEADINGS,
              default_text="file if the CSV has one, else tangent"),
    RunOption("--heading-angle", "heading_angle", "the fixed heading, or an offset to "
              "the tangent's or the file's [rad]", default=0.0),
)

#: The built-in paths of ``track --path``, with their default fields.
PATHS = {"circle": CircleReference(), "figure8": FigureEightReference(),
         "lissajous": LissajousReference()}


# --------------------------------------------------------------------------- the parser

def add_run_options(parser: argparse.ArgumentParser, plant: PlantSpec, motor: str,
                    start: str) -> None:
    """Add the options of one run to ``parser``, a section of the help for each table.

    Args:
        parser: the command's parser.
        plant: the command's plant; with a hump, the hump's options are added too.
        motor: the command's motor stage.
        start: where the initial errors and the duration come from by default.
    """
    given_by_command = {"--initial-error": start, "--initial-z2": start,
                        "--duration": start, "--motor": motor}
    for title, options in CONFIG_SECTIONS.items():
        section = parser.add_argument_group(title)
        for option in options:
            option.add_to(section, given_by_command.get(option.flag))
    section = parser.add_argument_group("the controller")
    CONTROLLER.add_to(section)
    for option in _unique(CONTROLLER_OPTIONS):
        applies = [name for name, spec in _CONTROLLER_SPECS.items()
                   if option in CONTROLLER_OPTIONS[type(spec)]]
        replace(option, help=f"{', '.join(applies)}: {option.help}").add_to(section)
    section = parser.add_argument_group("the plant")
    PLANT.add_to(section, plant.name)
    add_spec_options(section, PLANT_OPTIONS, PLANTS)
    hump = getattr(plant, "hump", None)
    if hump is not None:
        for option in HUMP_OPTIONS:
            option.add_to(section, shown(getattr(hump, option.field)))


def add_spec_options(parser, table: Mapping[type, Sequence[RunOption]],
                     specs: Mapping[str, object]) -> None:
    """Add the options of every spec type in ``table``, each once: its help names the
    specs of ``specs`` it applies to, and gives each one's default."""
    for option in _unique(table):
        applies = {name: spec for name, spec in specs.items()
                   if option in table.get(type(spec), ())}
        defaults = ", ".join(dict.fromkeys(shown(getattr(spec, option.field))
                                           for spec in applies.values()))
        replace(option, help=f"{', '.join(applies)}: {option.help}").add_to(
            parser, defaults)


def add_path_options(parser) -> None:
    """Add the options of ``track``'s paths to ``parser``."""
    add_spec_options(parser, PATH_OPTIONS, PATHS)
    for option in HEADING_OPTIONS:
        option.add_to(parser)


def command_options(plant: PlantSpec) -> tuple[RunOption, ...]:
    """Every option of a run command whose plant is ``plant``."""
    hump = HUMP_OPTIONS if getattr(plant, "hump", None) is not None else ()
    return (*CONFIG_OPTIONS, CONTROLLER, *_unique(CONTROLLER_OPTIONS), PLANT,
            *_unique(PLANT_OPTIONS), *hump)


def _unique(table: Mapping[type, Sequence[RunOption]]) -> tuple[RunOption, ...]:
    return tuple(dict.fromkeys(option for options in table.values() for option in options))


# --------------------------------------------------------------------------- the run

def run_config(args: argparse.Namespace, build: Callable[..., SimulationConfig],
               plant: PlantSpec, command: str) -> SimulationConfig:
    """The run of a command, from the run options given in ``args``.

    Args:
        args: the parsed command line.
        build: makes the command's run from the SimulationConfig fields given
            (``case_config`` of a case, say); ``gains`` starts from its default, and
            the controller from its spec's.
        plant: the command's plant, whose hump (if any) the run keeps on any plant.
        command: the command's name, for the messages.

    Raises:
        ValueError: for an option without the option it needs, an option of another
            plant than the run's, and any bad value; it names the option.
    """
    options = command_options(plant)
    with naming_options(options):
        for option in options:
            require_needs(args, option)
        return build(plant=_run_plant(args, plant, command),
                     controller=_run_controller(args),
                     **_nested(SimulationConfig, given_fields(args, CONFIG_OPTIONS)))


def path_reference(args: argparse.Namespace) -> PlanarPath:
    """The reference of ``track --path``: a built-in path of :data:`PATHS` with its
    options, or the waypoints of a CSV file.

    Raises:
        ValueError: for an option of another path than the one picked, a file that does
            not read, and any bad value; it names the option.
    """
    path = PATHS.get(args.path)
    with naming_options((*PATH_OPTIONS.get(type(path), ()), *HEADING_OPTIONS)):
        heading = given_fields(args, HEADING_OPTIONS)
        if path is None:
            spec_fields(args, PATH_OPTIONS, PATHS, "--path", WaypointReference,
                        f"the waypoints of {args.path}")
            return WaypointReference.from_csv(args.path, **heading)
        changes = spec_fields(args, PATH_OPTIONS, PATHS, "--path", type(path), args.path)
        return replace(path, **changes, **heading)


def require_needs(args: argparse.Namespace, option: RunOption) -> None:
    """Refuse ``option`` given without the option value it needs."""
    if option.needs is not None and option.given(args):
        flag, value = option.needs
        if getattr(args, dest_of(flag)) != value:
            raise ValueError(f"{option.flag} needs {flag} {value}")


def given_fields(args: argparse.Namespace, options: Sequence[RunOption]) -> dict:
    """The fields that the ``options`` given in ``args`` set, with their values."""
    return {option.field: option.value(args) for option in options if option.given(args)}


def spec_fields(args: argparse.Namespace, table: Mapping[type, Sequence[RunOption]],
                specs: Mapping[str, object], flag: str, kind: type, picked: str) -> dict:
    """The fields that the options of ``table`` given in ``args`` set on a spec of type
    ``kind``; an option of another type's is an error naming the specs it applies to.

    Args:
        flag: the option that picks the spec (``--plant``), and ``picked`` what it
            picked, for the message.
    """
    own = tuple(table.get(kind, ()))
    for option in _unique(table):
        if option.given(args) and option not in own:
            applies = [name for name, spec in specs.items()
                       if option in table.get(type(spec), ())]
            raise ValueError(f"{option.flag} applies to {flag} {' or '.join(applies)}, "
                             f"not {picked}")
    return given_fields(args, own)


def _run_plant(args: argparse.Namespace, plant: PlantSpec, command: str) -> PlantSpec:
    """The spec ``--plant`` picks (``plant`` by default) with its options, carrying
    ``plant``'s hump, moved by the hump's options."""
    spec = PLANT.value(args) if PLANT.given(args) else plant
    changes = spec_fields(args, PLANT_OPTIONS, PLANTS, PLANT.flag, type(spec), spec.name)
    hump = getattr(plant, "hump", None)
    if hump is not None:
        if not _has_field(spec, "hump"):
            over = [name for name, other in PLANTS.items() if _has_field(other, "hump")]
            raise ValueError(f"{command} crosses a hump, which needs plant "
                             f"{' or '.join(map(repr, over))}, got plant {spec.name!r}")
        changes["hump"] = replace(hump, **given_fields(args, HUMP_OPTIONS))
    return replace(spec, **changes) if changes else spec


def _run_controller(args: argparse.Namespace) -> ControllerSpec:
    """The spec ``--controller`` picks (the finite-time law by default) with its
    options; an option of another controller is an error naming the one it applies to."""
    spec = CONTROLLER.value(args) if CONTROLLER.given(args) else FiniteTimeBackstepping()
    changes = spec_fields(args, CONTROLLER_OPTIONS, _CONTROLLER_SPECS, CONTROLLER.flag,
                          type(spec), spec.name)
    return replace(spec, **_nested(spec, changes)) if changes else spec


def _has_field(instance, name: str) -> bool:
    return name in {f.name for f in fields(instance)}


def _nested(owner, changes: Mapping[str, object]) -> dict:
    """Fields of ``owner`` (a dataclass or an instance of one) from ``changes``, whose
    dotted keys set a field of one of its dataclass fields, which starts from the
    value given whole (a preset) or from its default."""
    top, inner = {}, {}
    for path, value in changes.items():
        head, _, rest = path.partition(".")
        if rest:
            inner.setdefault(head, {})[rest] = value
        else:
            top[head] = value
    for head, values in inner.items():
        top[head] = replace(top.get(head, _field_default(owner, head)), **values)
    return top


def _field_default(owner, name: str):
    field = next(f for f in fields(owner) if f.name == name)
    return field.default if field.default_factory is MISSING else field.default_factory()


# --------------------------------------------------------------------------- the errors

def option_names(options: Sequence[RunOption]) -> dict[str, str]:
    """The flag of each name an error may give an option's value (:attr:`RunOption.names`);
    a name two options share stays the first's."""
    names: dict[str, str] = {}
    for option in options:
        for name in option.names:
            names.setdefault(name, option.flag)
    return names


def name_option(message: str, names: Mapping[str, str]) -> str:
    """``message`` with the parameter it starts with (``k_eta must be ...``) turned into
    its option (``--k-eta must be ...``), where ``names`` has it."""
    match = re.match(r"([a-z][a-z0-9_]*)\b", message)
    if match and match.group(1) in names:
        return names[match.group(1)] + message[match.end():]
    return message


@contextmanager
def naming_options(options: Sequence[RunOption]):
    """A block whose ValueErrors name the option of ``options`` instead of the field."""
    try:
        yield
    except ValueError as error:
        raise ValueError(name_option(str(error), option_names(options))) from error
