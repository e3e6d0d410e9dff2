"""Files a run leaves behind: metrics.json, timeseries.csv, PNG plots, summary.md; and the
one JSON encoder every written result goes through (:func:`json_ready`)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from fwmr_drake.app.files import RunFolder, atomic_file, write_text_atomic
from fwmr_drake.app.scenario import SCENARIO_FILE, has_scenario, write_scenario
from fwmr_drake.core.cases import CASES
from fwmr_drake.core.hump_metrics import analyse_hump_run
from fwmr_drake.core.results import Result, RunRecord, over_a_hump
from fwmr_drake.viz.hump_plots import hump_figures
from fwmr_drake.viz.plots import result_figures
from fwmr_drake.viz.tables import (HUMP_COMPARISON_HEADER, PAPER_COMPARISON_HEADER,
                                   hump_comparison_rows, markdown_table,
                                   paper_comparison_rows)


def json_ready(value):
    """``value`` as JSON data: the one encoding of every result this package writes.

    Dataclasses become dicts of their fields, numpy arrays and tuples become lists,
    numpy scalars become Python numbers, and NaN and +-inf become ``None`` (JSON has
    neither): a settling that never happened is NaN in a study's arrays and ``None`` in
    the metrics, and the asymptotic law's bound T is inf; all three are written as
    ``null``.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {field.name: json_ready(getattr(value, field.name))
                for field in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, dict):
        return {key: json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_json(value, path: Path) -> None:
    """Write ``value`` through :func:`json_ready` as indented JSON."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(json_ready(value), indent=2, allow_nan=False) + "\n")


def run_figures(result: Result, hump_analysis=None) -> dict:
    """The figures of a run by file stem: the standard ones, and for a run over a hump
    those of its analysis (``hump_analysis`` if given, else analysed here)."""
    figures = result_figures(result)
    if over_a_hump(result.config):
        figures.update(hump_figures(result, hump_analysis or analyse_hump_run(result)))
    return figures


def save_figure(figure, path: Path, dpi: int = 110) -> None:
    """Save ``figure`` as a PNG at ``path``, atomically."""
    with atomic_file(path) as handle:
        figure.savefig(handle, format="png", dpi=dpi)


def write_run(result: Result, directory: Path | RunFolder) -> RunRecord:
    """Write the scenario.yaml that reproduces a run (unless its controller is a user's
    own, which a file cannot hold: :func:`~fwmr_drake.app.scenario.has_scenario`), its
    metrics.json, timeseries.csv and PNG plots into ``directory`` (a
    :class:`~fwmr_drake.app.files.RunFolder`, or a path to make one of) as one unit: all
    of them replace the earlier run's, or (on an error) none; return its record."""
    folder = directory if isinstance(directory, RunFolder) else RunFolder(directory)
    with folder:
        if has_scenario(result.config):
            write_scenario(result.config, folder.path(SCENARIO_FILE))
        hump_analysis = analyse_hump_run(result) if over_a_hump(result.config) else None
        record = RunRecord.of(result, hump_analysis)
        write_json(record.metrics_json(), folder.path("metrics.json"))
        columns = result.timeseries()
        with open(folder.path("timeseries.csv"), "w") as handle:
            np.savetxt(handle, np.column_stack(list(columns.values())), delimiter=",",
                       header=",".join(columns), comments="", fmt="%.10g")
        for stem, figure in run_figures(result, hump_analysis).items():
            save_figure(figure, folder.path(f"{stem}.png"))
    return record


def _hump_lines(title: str, finite: RunRecord, asymptotic: RunRecord | None) -> list[str]:
    """Case 3's section: the hump crossing, finite time against asymptotic."""
    config, hump = finite.config, finite.config.plant.hump
    lines = [f"## {title}", "",
             f"A hump {hump.height * 100:g} cm high and {hump.length:g} m long at "
             f"x = {hump.x:g} m; alpha = {config.gains.alpha:g} against 1, period "
             f"{config.period:g} s, plant {config.plant.name}, motors {config.motor}. "
             "The paper shows this case only in figures (fig:XZ, fig:torqueG), without "
             "numbers to compare.", ""]
    lines += markdown_table(HUMP_COMPARISON_HEADER, hump_comparison_rows(finite, asymptotic))
    lines.append("")
    if asymptotic is not None:
        ours, theirs = (run.hump.peak_abs_eta_error_hump[0] for run in (finite, asymptotic))
        verdict = "better" if ours < theirs else "not better"
        lines += [f"Over the hump the finite-time controller holds the path {verdict} "
                  f"than the asymptotic one: peak |e_x| {ours:.4f} m against {theirs:.4f} m, "
                  f"RMS position error {finite.hump.rms_position_error:.4f} m against "
                  f"{asymptotic.hump.rms_position_error:.4f} m.", ""]
    return lines


def write_summary(records: list[RunRecord], path: Path) -> None:
    """A Markdown table per case: finite time against asymptotic, beside the paper's
    Tables 1 and 2 (which the paper measured in Gazebo)."""
    lines = ["# Summary", "",
             "Our runs beside the paper's Tables 1 and 2. The paper's figures were measured "
             "in Gazebo; ours come from the Drake diagram with the controller sampled at "
             "the stated period. \"never\" means the error was still outside the 1e-6 band "
             "at the end of the run; the final band is max |.| over the last 10% of it.",
             ""]
    by_case: dict[str, dict[str, RunRecord]] = {}
    for record in records:
        kind = ("implicit" if record.config.error_discretization.method == "implicit"
                else "finite" if record.config.gains.alpha < 1.0 else "asymptotic")
        by_case.setdefault(record.config.case, {})[kind] = record
    for case, runs in by_case.items():
        finite = runs.get("finite")
        if finite is None:
            continue
        definition = CASES.get(case)
        title = definition.title if definition else case
        asymptotic = runs.get("asymptotic")
        if finite.hump is not None:
            lines += _hump_lines(title, finite, asymptotic)
            continue
        config, implicit = finite.config, runs.get("implicit")
        paper = definition.paper if definition else None
        header = PAPER_COMPARISON_HEADER
        rows = paper_comparison_rows(finite.metrics,
                                     asymptotic.metrics if asymptotic else None, paper)
        if implicit is not None:   # the same law discretized implicitly
            header += ("ours, finite time, implicit",)
            rows = [row + (cell[1],) for row, cell in
                    zip(rows, paper_comparison_rows(implicit.metrics, None, paper))]
        lines += [f"## {title}", "",
                  f"alpha = {config.gains.alpha:g} against 1, period {config.period:g} s, "
                  f"plant {config.plant.name}, motors {config.motor}."
                  + (" The implicit column evaluates the same law in its implicit "
                     "(resolvent) discretization, lambda = "
                     f"{implicit.config.error_discretization.step:g} s."
                     if implicit is not None else ""), ""]
        lines += markdown_table(header, rows)
        lines.append("")
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, "\n".join(lines))
