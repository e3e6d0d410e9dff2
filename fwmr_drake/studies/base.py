"""What a study is, its findings, and the one registry of studies.

A study is one module of this package: a frozen dataclass of its parameters (the
:class:`Study`, validated on construction, with its command-line options) registered
under a name with :func:`register`, and a dataclass of its typed outcome (the
:class:`StudyResult`) that computes its own findings, figures, report section and the
record written to JSON. :func:`registered` finds every study module of the package, so
a new study is one new file: ``python run.py study NAME``, ``python run.py paper`` and
the study writer all read the registry.

How a study runs is in :mod:`fwmr_drake.studies.runs`: a study lists either closed-loop
runs (``configs()``), which are simulated in batches and summarised as
:class:`~fwmr_drake.studies.runs.RunSummary`, or tasks of its own (``tasks()``).
"""

from __future__ import annotations

import argparse
import importlib
import math
import pkgutil
from dataclasses import dataclass
from typing import Any, ClassVar, Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.cases import CASES

DEFAULT_ORDER = 100   # where a study without an ``order`` goes in the report: last


@dataclass(frozen=True)
class Finding:
    """A claim, whether the data bear it out, and the numbers that decide it.

    Attributes:
        claim: a sentence that does not depend on the outcome.
        holds: the verdict, computed from the data.
        evidence: the numbers that decide it.
        headline: whether the report lists it among its headline findings (else in its
            study's section).
    """

    claim: str
    holds: bool
    evidence: str
    headline: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.holds, (bool, np.bool_)):
            raise TypeError(f"a finding's verdict must be a bool, got {self.holds!r}")
        object.__setattr__(self, "holds", bool(self.holds))

    @property
    def verdict(self) -> str:
        return "holds" if self.holds else "does not hold"

    def markdown(self) -> str:
        return f"{self.claim}: **{self.verdict}**. {self.evidence}"


def present(*findings: Finding | None) -> list[Finding]:
    """The findings that the data allowed (a finding function returns ``None`` when its
    result lacks the runs it compares)."""
    return [finding for finding in findings if finding is not None]


def finding_lines(findings) -> list[str]:
    """A Markdown list of findings."""
    return [f"- {finding.markdown()}" for finding in findings]


def strictly_increasing(values) -> bool:
    """Whether every value is larger than the one before it."""
    return bool(np.all(np.diff(np.asarray(values, dtype=float)) > 0.0))


def case_label(case: str) -> str:
    """A case's short name in prose: ``Case 1`` for ``case1``."""
    return CASES[case].title.split(":")[0]


def format_number(value, digits: int = 3) -> str:
    """A number for a table, to ``digits`` significant digits; ``"-"`` for a missing or
    non-finite one."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}g}"


class StudyResult:
    """The typed outcome of a study.

    A result is a dataclass whose first field, ``study``, is the :class:`Study` that
    made it. Findings that compare with another study's result take it as a keyword
    argument named after that study (declared in the study's ``uses``); it is ``None``
    when that study did not run.
    """

    study: Study

    def findings(self, **inputs) -> list[Finding]:
        """The study's findings, computed from the result."""
        return []

    def figures(self) -> Iterator[tuple[str, Figure]]:
        """Its figures, as (file stem, figure) pairs drawn one after the other (so that a
        writer that saves each in turn holds one at a time); the stems are unique across
        the report."""
        return iter(())

    def section(self, figure_paths: dict[str, str], **inputs) -> list[str]:
        """The Markdown lines of its report section; ``figure_paths`` gives where each
        figure of :meth:`figures` was written, by stem."""
        raise NotImplementedError

    def record(self) -> dict:
        """What is written to JSON (through ``app.outputs.json_ready``)."""
        raise NotImplementedError


class Study:
    """The parameters of a study (subclasses are frozen dataclasses).

    A subclass lists its closed-loop runs with ``configs()`` (they come back to
    ``assemble`` as one :class:`~fwmr_drake.studies.runs.RunSummary` each, in order) or
    its own tasks with ``tasks()`` (objects with ``run()``, ``encode_result`` and
    ``decode_result``; they come back in order), and turns them into its
    :class:`StudyResult` with ``assemble``.

    Class attributes (set by :func:`register`, or by the subclass):
        name: the registry name; ``study`` takes it with dashes for underscores.
        help: one line for ``study --help``.
        order: the place of its section in the report (smaller first).
        uses: the names of the studies whose results its findings and section compare
            with; the report passes them to ``findings`` and ``section`` by name.
        long_running: minutes of runs: ``paper`` runs it only with ``--rollers``.
        title: its report section's title.
    """

    name: ClassVar[str]
    help: ClassVar[str]
    order: ClassVar[int] = DEFAULT_ORDER
    uses: ClassVar[tuple[str, ...]] = ()
    long_running: ClassVar[bool] = False
    title: ClassVar[str] = ""

    def assemble(self, results: list) -> StudyResult:
        raise NotImplementedError

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """Add the study's options to its ``study NAME`` parser (none by default)."""

    @classmethod
    def from_arguments(cls, args: argparse.Namespace) -> Study:
        """The study that the parsed options of :meth:`add_arguments` ask for."""
        return cls()

    @classmethod
    def not_run_section(cls) -> list[str]:
        """The section of a long-running study that the report did not run."""
        return [f"## {cls.title or cls.name}", "",
                "Not run in this report (minutes of runs): `python run.py paper --rollers` "
                f"adds {cls.help}, as does `python run.py study {command_name(cls.name)}`.",
                ""]


_REGISTRY: dict[str, type[Study]] = {}


def register(name: str, *, help: str, order: int = DEFAULT_ORDER,
             title: str | None = None):
    """Register a study class under ``name`` (a class decorator, put above
    ``@dataclass``).

    Raises:
        ValueError: if another class is registered under ``name``.
    """
    def decorate(cls: type[Study]) -> type[Study]:
        known = _REGISTRY.get(name)
        if known is not None and known.__qualname__ != cls.__qualname__:
            raise ValueError(f"a study named {name!r} is registered already "
                             f"({known.__module__}.{known.__qualname__})")
        cls.name, cls.help, cls.order = name, help, order
        if title is not None:
            cls.title = title
        _REGISTRY[name] = cls
        return cls
    return decorate


def registered() -> dict[str, type[Study]]:
    """Every registered study class by name, in report order (by ``order``, then
    name), after importing every study module of this package."""
    package = importlib.import_module(__package__)
    for module in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{__package__}.{module.name}")
    return dict(sorted(_REGISTRY.items(), key=lambda item: (item[1].order, item[0])))


def command_name(name: str) -> str:
    """The ``study`` subcommand of a registered study: its name with dashes."""
    return name.replace("_", "-")


def inputs_for(study: Study, results: dict[str, Any]) -> dict[str, Any]:
    """The results that ``study``'s findings and section use (its ``uses``), by name;
    ``None`` for one that did not run."""
    return {name: results.get(name) for name in type(study).uses}
