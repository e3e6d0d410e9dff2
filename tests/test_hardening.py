"""Hostile input: each test replays an attack on one of the program's input surfaces
(scenario files, waypoint CSVs, the cache's folders, run folders, signals, a Dask peer)
and asserts the documented outcome: one line and exit code 2, or a run that works."""

from __future__ import annotations

import argparse
from functools import partial

import pytest

from fwmr_drake.app.cli import build_parser
from fwmr_drake.app.run_options import CONFIG_OPTIONS, RunOption, command_options, run_config
from fwmr_drake.app.scenario import dump_scenario, parse_scenario
from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import PLANTS

# ------------------------------------------------------------ scenario round trip

_NUMBERS = ("0.001", "0.02", "0.5", "0.8", "2", "3", "8")


def _words(option: RunOption) -> list[list[str]]:
    """Candidate command-line values of ``option`` other than its default."""
    if option.choices is not None:
        return [[choice] for choice in option.choices if choice != option.default]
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
