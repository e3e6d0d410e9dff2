"""Scenario files: one closed-loop run as YAML, read and written with Drake's typed YAML.

The schema of a scenario file is :class:`fwmr_drake.core.config.SimulationConfig` itself, with
everything it holds (gains, robot, plant spec, reference, ...), so a field added to a
config dataclass appears in scenario files with no second copy. Drake's
``yaml_load_typed`` fills mutable dataclasses field by field, while the config
dataclasses are frozen, validate themselves in ``__post_init__`` and hold tuples.
This module therefore derives from each config dataclass a mutable *schema twin* of the
same name (tuples become lists or, for matrices, numpy arrays; an abstract field type
such as ``Trajectory`` becomes the union of its concrete dataclasses, chosen in YAML by
a tag such as ``!CircleReference``; the controller's are the registry's,
``controller: !Pid {...}``), loads into the twins and builds the frozen configs
from them, so every check of the configs runs on every file.

A file names its run with ``case``. If that is one of the paper's cases
(:data:`fwmr_drake.core.cases.CASES`), every top-level key it leaves out takes that case's
value (a key it gives is read whole: what it leaves out inside takes the class's
default), and a case that starts at rest does so for the file's gains and errors, as
with :func:`fwmr_drake.core.cases.case_config`; otherwise the keys without a default (``trajectory``, ``initial_error``,
``initial_z2``, ``duration``) must be given. A ``WaypointReference`` may name a CSV file
(``csv: path.csv``, relative to the scenario file) instead of listing its waypoints.

Bad files raise :class:`ScenarioError`, a ``ValueError`` whose message is one line
naming the file, the key and the problem.

A run's ``scenario.yaml`` (:func:`dump_scenario`) spells out every field, the waypoints
included, so it reproduces the run bit for bit with no other file.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import inspect
import types
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load, yaml_load_typed

from fwmr_drake.app.files import write_text_atomic
from fwmr_drake.core.cases import CASES, at_rest_z2, case_config
from fwmr_drake.core.config import ControllerSpec, SimulationConfig
from fwmr_drake.core.trajectories import WaypointReference
from fwmr_drake.drake.controllers import CONTROLLERS

SCENARIO_FILE = "scenario.yaml"
_PRIMITIVES = (bool, int, float, str)


class ScenarioError(ValueError):
    """A scenario file that cannot be run; the message is one line."""


# --------------------------------------------------------------------------- the schema


@functools.cache
def schema_of(cls: type) -> type:
    """The mutable schema twin of the frozen config dataclass ``cls`` (same name, same
    fields, every field with a default so that Drake's loader can construct it; the
    fields without one default to ``None`` and are checked when the config is built)."""
    fields = []
    for item in dataclasses.fields(cls):
        hint = _field_hints(cls)[item.name]
        if item.default is not dataclasses.MISSING:
            default = to_schema(item.default, hint)
        elif item.default_factory is not dataclasses.MISSING:
            default = to_schema(item.default_factory(), hint)
        else:
            default = None
        fields.append((item.name, _schema_type(hint),
                       dataclasses.field(default_factory=functools.partial(copy.deepcopy,
                                                                           default))))
    twin = dataclasses.make_dataclass(cls.__name__, fields, namespace={
        "__doc__": f"The schema twin of :class:`{cls.__module__}.{cls.__qualname__}`.",
        "config_type": cls})
    twin.__module__ = __name__
    return twin


@functools.cache
def _field_hints(cls: type) -> dict:
    return typing.get_type_hints(cls)


def _variants(cls: type) -> list[type]:
    """``cls`` and its subclasses that are concrete dataclasses, in definition order; for
    the controller, the registry's named controllers (a user's own function or system is
    code, which a file cannot hold)."""
    if cls is ControllerSpec:
        return list(CONTROLLERS.values())
    found, pending = [], [cls]
    while pending:
        candidate = pending.pop(0)
        if dataclasses.is_dataclass(candidate) and not inspect.isabstract(candidate) \
                and candidate not in found:
            found.append(candidate)
        pending.extend(candidate.__subclasses__())
    if not found:
        raise TypeError(f"{cls.__name__} has no concrete dataclass to load")
    return found


def _schema_type(hint):
    """The schema type of a config field's type hint."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint in _PRIMITIVES or hint is Path:
        return hint
    if hint is tuple or (origin is tuple and any(_is_tuple(arg) for arg in args)):
        return np.ndarray   # a matrix, or a vector or matrix (the gains)
    if origin is tuple:
        return list[_schema_type(_element(hint))]
    if origin in (typing.Union, types.UnionType):
        members = tuple(_schema_type(arg) for arg in args if arg is not type(None))
        union = members[0] if len(members) == 1 else typing.Union[members]
        return typing.Optional[union] if type(None) in args else union
    variants = _variants(hint)
    if len(variants) == 1:
        return schema_of(variants[0])
    return typing.Union[tuple(schema_of(variant) for variant in variants)]


def _is_tuple(hint) -> bool:
    return hint is tuple or typing.get_origin(hint) is tuple


def to_schema(value, hint):
    """A config value (frozen dataclasses, tuples) as its schema twin's value."""
    if dataclasses.is_dataclass(value):
        hints = _field_hints(type(value))
        return schema_of(type(value))(**{
            item.name: to_schema(getattr(value, item.name), hints[item.name])
            for item in dataclasses.fields(value)})
    hint = _strip_optional(hint)
    schema = _schema_type(hint)
    if value is None or schema in _PRIMITIVES or schema is Path:
        return value
    if schema is np.ndarray:
        return np.asarray(value, dtype=float)
    return [to_schema(item, _element(hint)) for item in value]


def _strip_optional(hint):
    """``X`` for ``X | None``, else ``hint``."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        members = [arg for arg in typing.get_args(hint) if arg is not type(None)]
        if len(members) == 1:
            return members[0]
    return hint


def _element(hint):
    """The element type of a homogeneous ``tuple[X, ...]`` or ``tuple[X, X]``."""
    (element,) = {arg for arg in typing.get_args(hint) if arg is not Ellipsis}
    return element


def from_schema(value, hint, key: str):
    """A schema twin's value as the config value, built and checked. ``key`` is the
    dotted path of ``value`` in the file, for the error messages."""
    schema = _schema_type(hint)
    if value is None:
        if typing.get_origin(schema) in (typing.Union, types.UnionType) \
                and type(None) in typing.get_args(schema):
            return None
        raise _KeyProblem(key, "missing, and it has no default")
    if schema in _PRIMITIVES or schema is Path:
        return value
    if schema is np.ndarray:
        return _nested_tuple(value.tolist())
    if typing.get_origin(schema) is list:
        element = _element(_strip_optional(hint))
        return tuple(from_schema(item, element, f"{key}[{index}]")
                     for index, item in enumerate(value))
    cls = type(value).config_type
    hints = _field_hints(cls)
    names = [item.name for item in dataclasses.fields(cls)]
    fields = {name: from_schema(getattr(value, name), hints[name], _join(key, name))
              for name in names}
    try:
        return cls(**fields)
    except ValueError as error:
        message = str(error)
        named = next((name for name in names if message.startswith(f"{name} ")), None)
        raise _KeyProblem(_join(key, named) if named else key or cls.__name__,
                          message) from None


def _nested_tuple(value):
    return tuple(_nested_tuple(item) for item in value) if isinstance(value, list) else value


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


class _KeyProblem(Exception):
    """A problem at one key of the file (becomes a ScenarioError with the file name)."""

    def __init__(self, key: str, problem: str):
        super().__init__(f"{key}: {problem}")


# --------------------------------------------------------------------------- checks


def _check(node, schema, key: str) -> None:
    """Raise _KeyProblem at the first place where the raw YAML ``node`` does not fit
    ``schema``: an unknown key, a wrong type or an unknown tag. (Drake's loader finds
    the same problems, but does not say where they are.)"""
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if schema in (float, int):
        _check_number(node, schema, key)
    elif schema in (str, Path):
        if not isinstance(node, str):
            raise _KeyProblem(key, f"expected a string, got {node!r}")
    elif schema is bool:
        if not isinstance(node, bool):
            raise _KeyProblem(key, f"expected true or false, got {node!r}")
    elif schema is np.ndarray:
        if not isinstance(node, list):
            raise _KeyProblem(key, f"expected a list of numbers, got {node!r}")
        for index, item in enumerate(node):
            if isinstance(item, list):
                _check(item, np.ndarray, f"{key}[{index}]")
            else:
                _check_number(item, float, f"{key}[{index}]")
    elif origin is list:
        if not isinstance(node, list):
            raise _KeyProblem(key, f"expected a list, got {node!r}")
        for index, item in enumerate(node):
            _check(item, args[0], f"{key}[{index}]")
    elif origin in (typing.Union, types.UnionType):
        members = [arg for arg in args if arg is not type(None)]
        if node is None:
            if type(None) not in args:
                raise _KeyProblem(key, "expected a value, got null")
        elif len(members) == 1:
            _check(node, members[0], key)
        else:
            tags = [f"!{member.__name__}" for member in members]
            if not isinstance(node, dict):
                raise _KeyProblem(key, f"expected a mapping tagged one of {', '.join(tags)}, "
                                       f"got {node!r}")
            tag = node.get("_tag", tags[0])
            if tag not in tags:
                raise _KeyProblem(key, f"unknown type {tag}, expected one of {', '.join(tags)}")
            names = [item.name for item in dataclasses.fields(members[0])]
            strangers = [name for name in node if name not in names and name != "_tag"]
            if "_tag" not in node and strangers:
                raise _KeyProblem(key, f"has no type tag, so it reads as {tags[0]}, which "
                                       f"takes no {strangers[0]!r}; tag it with one of "
                                       f"{', '.join(tags)}")
            _check({k: v for k, v in node.items() if k != "_tag"},
                   members[tags.index(tag)], key)
    else:
        names = [item.name for item in dataclasses.fields(schema)]
        if not isinstance(node, dict):
            raise _KeyProblem(key or schema.__name__,
                              f"expected a mapping of {', '.join(names)}, got {node!r}")
        hints = _field_hints(schema)
        for name, item in node.items():
            if name == "_tag":
                raise _KeyProblem(key, f"takes no type tag, got {item}")
            if name not in names:
                raise _KeyProblem(_join(key, str(name)),
                                  f"unknown key; {schema.__name__} takes {', '.join(names)}")
            _check(item, hints[name], _join(key, name))


def _check_number(node, kind: type, key: str) -> None:
    expected = "a whole number" if kind is int else "a number"
    if isinstance(node, bool) or not isinstance(node, (int, float, str)):
        raise _KeyProblem(key, f"expected {expected}, got {node!r}")
    try:
        number = float(node)
    except ValueError:
        raise _KeyProblem(key, f"expected {expected}, got {node!r}") from None
    if kind is int and not number.is_integer():
        raise _KeyProblem(key, f"expected {expected}, got {node!r}")


# --------------------------------------------------------------------------- files


def load_scenario(path) -> SimulationConfig:
    """Read the scenario file ``path`` into a checked :class:`SimulationConfig`.

    Raises:
        ScenarioError: one line naming the file, the key and the problem.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read: {error.strerror}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a text file") from None
    return parse_scenario(text, path)


def parse_scenario(text: str, path: Path = Path("<scenario>")) -> SimulationConfig:
    """The :class:`SimulationConfig` of the scenario ``text``; ``path`` names it in the
    errors and anchors the CSV files it names."""
    try:
        document = yaml_load(data=text)
    except yaml.YAMLError as error:
        raise ScenarioError(f"{path}: {_syntax_error(error)}") from None
    schema = schema_of(SimulationConfig)
    try:
        if not isinstance(document, dict):
            raise _KeyProblem("(top level)", "a scenario is a mapping of keys, got "
                                             f"{document!r}")
        _read_waypoint_file(document, path.parent)
        _check(document, schema, "")
        given, case = set(document), document.get("case")
        if case in CASES:   # the keys left out take the case's values
            document = {**yaml_load(data=dump_scenario(case_config(case))), **document}
        for item in dataclasses.fields(SimulationConfig):
            if item.name not in document and item.default is dataclasses.MISSING \
                    and item.default_factory is dataclasses.MISSING:
                raise _KeyProblem(item.name, f"required, since case {case!r} is not "
                                             f"one of {', '.join(CASES)}")
        loaded = yaml_load_typed(schema=schema, data=yaml_dump(document))
        config = from_schema(loaded, SimulationConfig, "")
        if case in CASES and CASES[case].initial_z2 is None and "initial_z2" not in given:
            # A case that starts at rest does so for this file's gains, reference and e(0).
            config = config.with_changes(initial_z2=at_rest_z2(
                config.trajectory, config.initial_error, config.gains))
        return config
    except _KeyProblem as problem:
        raise ScenarioError(f"{path}: {problem}") from None
    except (RuntimeError, ValueError) as error:   # anything Drake's loader finds beyond _check
        raise ScenarioError(f"{path}: {str(error).splitlines()[0]}") from None


def _syntax_error(error: yaml.YAMLError) -> str:
    mark = getattr(error, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = getattr(error, "problem", None) or str(error).splitlines()[0]
    return f"YAML syntax error{where}: {problem}"


def _read_waypoint_file(document: dict, folder: Path) -> None:
    """Replace ``trajectory: !WaypointReference {csv: FILE, ...}`` by the file's
    waypoints (FILE relative to ``folder``)."""
    node = document.get("trajectory")
    if not (isinstance(node, dict) and node.get("_tag") == "!WaypointReference"
            and "csv" in node):
        return
    if not isinstance(node["csv"], str):
        raise _KeyProblem("trajectory.csv", f"expected a file name, got {node['csv']!r}")
    given = [key for key in ("times", "x", "y", "theta") if key in node]
    if given:
        raise _KeyProblem("trajectory.csv", f"names a file, so {', '.join(given)} must "
                                            "not be given too")
    try:
        waypoints = WaypointReference.from_csv(folder / node.pop("csv"),
                                               heading=node.get("heading"))
    except ValueError as error:
        raise _KeyProblem("trajectory.csv", str(error)) from None
    node.update(times=list(waypoints.times), x=list(waypoints.x), y=list(waypoints.y),
                theta=list(waypoints.theta), heading=waypoints.heading)


def has_scenario(config: SimulationConfig) -> bool:
    """Whether a scenario file can hold ``config``: its controller is one the registry
    names (a user's function or system is code, which a file cannot hold)."""
    return type(config.controller) in CONTROLLERS.values()


def dump_scenario(config: SimulationConfig) -> str:
    """The scenario file of ``config``: every field spelled out, so that it reproduces
    the run with no other file.

    Raises:
        ValueError: for a run whose controller is a user's own (:func:`has_scenario`).
    """
    if not has_scenario(config):
        raise ValueError(f"controller {config.controller.name!r} is code, which a "
                         "scenario file cannot hold; it takes one of "
                         f"{', '.join(CONTROLLERS)}")
    header = ("# A fwmr-drake scenario: python run.py run THIS_FILE reproduces the run.\n"
              "# Schema: fwmr_drake.core.config.SimulationConfig (see examples/ for comments).\n")
    # Drake's dump leaves a field that is None out; at the top level, where a paper
    # case's value would fill it in again, it is written as null.
    nulls = "".join(f"{item.name}: null\n" for item in dataclasses.fields(config)
                    if getattr(config, item.name) is None)
    return header + yaml_dump_typed(to_schema(config, SimulationConfig)) + nulls


def write_scenario(config: SimulationConfig, path: Path) -> Path:
    """Write :func:`dump_scenario` of ``config`` to ``path`` atomically; return it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, dump_scenario(config))
    return path
