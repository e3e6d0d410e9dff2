"""``python run.py paper``: every registered study, and ``results/report.md`` with its
PNGs, the paper's numbers beside ours; ``python run.py study NAME``: one study.

The runner, :func:`reproduce`, runs the studies of the registry
(:func:`fwmr_drake.studies.base.registered`) through an
:class:`~fwmr_drake.app.execution.Execution` (in parallel, on a Dask cluster if asked,
reusing cached runs), timing each; the renderer, :func:`render_report`, writes the
headline findings gathered from the results, then each result's own section in the
registry's order.
"""

from __future__ import annotations

import dataclasses
import re
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from fwmr_drake.app.execution import Execution
from fwmr_drake.app.files import RunFolder, write_text_atomic
from fwmr_drake.app.outputs import save_figure, write_json
from fwmr_drake.studies.base import (Study, StudyResult, finding_lines, inputs_for,
                                     registered)
from fwmr_drake.studies.runs import run_study
from fwmr_drake.viz.tables import never_rule

REPORT_DPI = 100


def report_studies(rollers: bool = False) -> dict[str, Study]:
    """The studies of the report at their default sizes, in the registry's order: every
    registered study, the long-running ones only with ``rollers``."""
    return {name: study() for name, study in registered().items()
            if rollers or not study.long_running}


@dataclass
class Reproduction:
    """Everything ``run.py paper`` computes, typed: each study's result and how long it
    took.

    Attributes:
        results: each study's result by name, in the report's order.
        seconds: the wall time of each study [s].
        total_seconds: the whole reproduction's wall time [s].
        not_run: the registered studies that did not run (the long-running ones without
            ``--rollers``), by name.
    """

    results: dict[str, StudyResult]
    seconds: dict[str, float]
    total_seconds: float
    not_run: dict[str, type[Study]]

    def inputs(self, result: StudyResult) -> dict:
        """The other results that ``result``'s findings and section use, by name."""
        return inputs_for(result.study, self.results)

    @cached_property
    def findings(self) -> dict[str, list]:
        """Every result's findings, by study name (computed once: the report, the
        findings file and the closing line all read them)."""
        return {name: result.findings(**self.inputs(result))
                for name, result in self.results.items()}


def reproduce(execution: Execution | None = None, rollers: bool = False,
              studies: dict[str, Study] | None = None) -> Reproduction:
    """The runner: every study of ``studies`` (by default :func:`report_studies`) through
    ``execution``, saying each study's size before it runs and its wall time after."""
    execution = execution or Execution()
    studies = report_studies(rollers) if studies is None else studies
    start = time.perf_counter()
    results, seconds = {}, {}
    for name, study in studies.items():
        print(f"{name}: {study_size(study)}", flush=True)
        began = time.perf_counter()
        results[name] = run_study(study, execution)
        seconds[name] = time.perf_counter() - began
        print(f"{name}: done in {seconds[name]:.0f} s", flush=True)
    not_run = {name: study for name, study in registered().items()
               if name not in studies and study.long_running}
    return Reproduction(results, seconds, time.perf_counter() - start, not_run)


def write_report(out: Path = Path("results"), execution: Execution | None = None,
                 rollers: bool = False, studies: dict[str, Study] | None = None) -> Path:
    """Run everything (:func:`reproduce`) and write ``out/report.md``,
    ``out/report/*.png``, ``out/report/studies.json`` and ``out/findings.md``; say at the
    end how many of the findings hold."""
    reproduction = reproduce(execution, rollers, studies)
    figures_dir = out / "report"
    figures = write_figures(reproduction, figures_dir)
    write_json({name: result.record() for name, result in reproduction.results.items()},
               figures_dir / "studies.json")
    write_text_atomic(out / "findings.md", "\n".join(render_findings(reproduction)) + "\n")
    path = out / "report.md"
    write_text_atomic(path, "\n".join(render_report(reproduction, figures)) + "\n")
    found = [f for findings in reproduction.findings.values() for f in findings]
    print(f"findings: {sum(f.holds for f in found)} of {len(found)} hold "
          f"({out / 'findings.md'})", flush=True)
    return path


def write_study(name: str, study: Study, out: Path, execution: Execution) -> Path:
    """Run one study and write its JSON, its figures and its section (``NAME.md``)
    under ``out/studies/<folder>`` (:func:`study_folder`), saying its size before and
    how many of its findings hold after."""
    folder = RunFolder(out / "studies" / study_folder(name, study))   # checked first
    print(f"{name}: {study_size(study)}", flush=True)
    with folder:
        result = run_study(study, execution)
        write_json(result.record(), folder.path(f"{name}.json"))
        figures = {}
        for stem, figure in result.figures():
            save_figure(figure, folder.path(f"{stem}.png"))
            figures[stem] = f"{stem}.png"
        inputs = inputs_for(study, {})
        lines = result.section(figures, **inputs)
        found = result.findings(**inputs)
        headline = [f for f in found if f.headline]
        if headline:
            lines += ["## Headline findings", "", *finding_lines(headline), ""]
        write_text_atomic(folder.path(f"{name}.md"), "\n".join(lines) + "\n")
    print(f"{name}: {sum(f.holds for f in found)} of {len(found)} findings hold",
          flush=True)
    return folder.directory


def study_size(study: Study) -> str:
    """How many runs (or tasks of its own) ``study`` makes, in words."""
    if hasattr(study, "tasks"):
        return f"{len(study.tasks())} tasks"
    return f"{len(study.configs())} runs"


def study_folder(name: str, study: Study) -> str:
    """The folder of a study run by ``run.py study``: its name, then each option that
    differs from the study's default as ``_option-value`` (``real-wheels_contact-
    approximation-sap``), so that runs with other options keep their own results."""
    default = type(study)()
    parts = [name] + [f"{field.name.replace('_', '-')}-"
                      f"{_folder_token(getattr(study, field.name))}"
                      for field in dataclasses.fields(study)
                      if getattr(study, field.name) != getattr(default, field.name)]
    return re.sub(r"[^A-Za-z0-9.,+=_-]", "", "_".join(parts))


def _folder_token(value) -> str:
    """A value in a folder name: a number as ``%g``, a sequence of up to
    :data:`FOLDER_ITEMS` items joined by commas, a longer one as ``first..last,n=count``."""
    if isinstance(value, (tuple, list)):
        items = [_folder_token(item) for item in value]
        return (",".join(items) if len(items) <= FOLDER_ITEMS
                else f"{items[0]}..{items[-1]},n={len(items)}")
    return f"{value:g}" if isinstance(value, float) else str(value)


FOLDER_ITEMS = 4


def write_figures(reproduction: Reproduction, directory: Path) -> dict[str, str]:
    """Save every result's figures under ``directory``; return their paths relative to
    the report by stem.

    Raises:
        ValueError: if two studies name a figure alike.
    """
    directory.mkdir(parents=True, exist_ok=True)
    paths: dict[str, dict[str, str]] = {}
    for name, result in reproduction.results.items():
        paths[name] = {}
        for stem, figure in result.figures():
            if any(stem in other for other in paths.values()):
                raise ValueError(f"study {name} names a figure {stem!r} that another "
                                 "study names too")
            save_figure(figure, directory / f"{stem}.png", dpi=REPORT_DPI)
            paths[name][stem] = f"{directory.name}/{stem}.png"
    return {stem: path for figures in paths.values() for stem, path in figures.items()}


def render_report(reproduction: Reproduction, figures: dict[str, str]) -> list[str]:
    """The renderer: the lines of ``report.md`` for a reproduction whose figures were
    saved where ``figures`` says, by stem."""
    findings = reproduction.findings
    lines = ["# Reproduction report: finite-time tracking of the four-wheeled mecanum robot",
             "",
             "Written by `python run.py paper`. The paper's numbers were measured in "
             "Gazebo-ROS; ours come from Drake: the planar model (`planar`), the "
             "Gazebo-equivalent pipeline (`gazebo`: Euler torque-to-velocity step, "
             "force-based-move body at 1 ms, 25 Hz odometry; `gazebo-clipped` adds the "
             "plugin's 0.6 m/s, 0.5 rad/s limits; `gazebo-rebased` re-bases the Euler step "
             "on the measured velocity), and the MultibodyPlant robot with roller-carrier "
             "wheels (`multibody`). Controller: alpha = 0.75 (FT) and 1 (AS), K_eta = K_z = "
             "diag(2, 2, 1), sampled every 0.01 s. " + never_rule()
             + ". Every finding, with its verdict, is also in `findings.md`.", "",
             f"Wall time {reproduction.total_seconds:.1f} s ("
             + ", ".join(f"{name} {seconds:.1f} s"
                         for name, seconds in reproduction.seconds.items()) + ").", ""]
    lines += ["## Headline findings", "",
              "Each finding is computed from the runs and studies below; \"holds\" and "
              "\"does not hold\" are the outcome of its test on them.", ""]
    lines += finding_lines(finding for found in findings.values() for finding in found
                           if finding.headline)
    lines.append("")
    for name, study in registered().items():
        if name in reproduction.results:
            result = reproduction.results[name]
            lines += result.section(figures, **reproduction.inputs(result))
        elif name in reproduction.not_run:
            lines += study.not_run_section()
    for name, result in reproduction.results.items():   # studies outside the registry
        if name not in registered():
            lines += result.section(figures, **reproduction.inputs(result))
    return lines


def render_findings(reproduction: Reproduction) -> list[str]:
    """The lines of ``findings.md``: every finding of every study, with its verdict and
    its evidence."""
    lines = ["# Findings", "",
             "Written by `python run.py paper` with `report.md`: every finding of the "
             "reproduction, computed from its runs, with its verdict (\"holds\" or \"does "
             "not hold\") and the numbers that decide it. `report.md` has the tables and "
             "figures behind them.", ""]
    for name, found in reproduction.findings.items():
        if not found:
            continue
        holding = sum(finding.holds for finding in found)
        title = type(reproduction.results[name].study).title or name
        lines += [f"## {title}", "", f"{holding} of {len(found)} hold.", ""]
        lines += finding_lines(found) + [""]
    for study in reproduction.not_run.values():
        lines += [f"## {study.title or study.name}", "",
                  "Not run: `python run.py paper --rollers` adds it.", ""]
    return lines
