"""Files a run leaves behind: metrics.json, timeseries.csv, PNG plots, summary.md."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from fwmr_drake.hump_metrics import analyse_hump_run
from fwmr_drake.cases import CASES
from fwmr_drake.scenario import SCENARIO_FILE, write_scenario
from fwmr_drake.viz.hump_plots import hump_figures
from fwmr_drake.viz.plots import result_figures


def metrics_record(result, hump_analysis=None) -> dict:
    """The content of ``metrics.json`` for a :class:`fwmr_drake.results.Result`; a run
    over a hump adds the hump and :class:`fwmr_drake.hump_metrics.HumpMetrics`
    (from ``hump_analysis`` if given, else analysed here), and a multibody run its
    :class:`fwmr_drake.metrics.SlipMetrics` (``max_slip_speed``, ``slip_fraction``...)."""
    config = result.config
    record = {
        "case": config.case,
        "alpha": config.gains.alpha,
        "k_eta": [list(row) for row in config.gains.k_eta],
        "k_z": [list(row) for row in config.gains.k_z],
        "period": config.period,
        "discretization": config.discretization,
        "implicit_step": config.law_discretization.step,
        "prediction": config.prediction,
        "motor": config.motor,
        "plant": config.plant.name,
        "duration": config.duration,
        "initial_error": list(config.initial_error),
        "initial_z2": list(config.initial_z2),
        "velocity_noise": config.velocity_noise,
        "noise_seed": config.noise_seed,
        "observer": config.observer,
        **_observer_record(result),
        **result.metrics.to_json(),
        **(result.slip.to_json() if result.slip is not None else {}),
        "wall_time": result.wall_time,
        "real_time_factor": result.real_time_factor,
    }
    hump = getattr(config.plant, "hump", None)
    if hump is not None:
        record["hump"] = asdict(hump)
        record.update((hump_analysis or analyse_hump_run(result)).metrics.to_json())
    return record


def _observer_record(result) -> dict:
    """The observer's options (T_f resolved for the period) and its estimate's peak and
    final values, for a run with the observer; nothing otherwise."""
    config = result.config
    if not config.has_observer:
        return {}
    options, d_hat = config.observer_options, result.extra["d_hat"]
    return {"observer_time": options.filter_time(config.period),
            "observer_gate": options.gate_speed, "observer_limit": list(options.limit),
            "peak_abs_d_hat": np.max(np.abs(d_hat), axis=0).tolist(),
            "final_d_hat": d_hat[-1].tolist()}


def _over_a_hump(result) -> bool:
    return getattr(result.config.plant, "hump", None) is not None


def run_figures(result, hump_analysis=None) -> dict:
    """The figures of a run by file stem: the standard ones, and for a run over a hump
    those of its analysis (``hump_analysis`` if given, else analysed here)."""
    figures = result_figures(result)
    if _over_a_hump(result):
        figures.update(hump_figures(result, hump_analysis or analyse_hump_run(result)))
    return figures


def write_json(record: dict, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2) + "\n")


def write_run(result, directory: Path) -> dict:
    """Write the scenario.yaml that reproduces a run, its metrics.json, timeseries.csv
    and PNG plots; return the record."""
    directory.mkdir(parents=True, exist_ok=True)
    write_scenario(result.config, directory / SCENARIO_FILE)
    hump_analysis = analyse_hump_run(result) if _over_a_hump(result) else None
    record = metrics_record(result, hump_analysis)
    write_json(record, directory / "metrics.json")
    columns = result.timeseries()
    np.savetxt(directory / "timeseries.csv", np.column_stack(list(columns.values())),
               delimiter=",", header=",".join(columns), comments="", fmt="%.10g")
    for stem, figure in run_figures(result, hump_analysis).items():
        figure.savefig(directory / f"{stem}.png", dpi=110)
    return record


def format_seconds(value, digits: int = 2) -> str:
    """A time for a table: ``"4.24 s"``, ``"inf"``, or ``"never"`` for a settling that
    did not happen (``None``, or NaN in a study's arrays)."""
    if value is None or math.isnan(value):
        return "never"
    return "inf" if math.isinf(value) else f"{value:.{digits}f} s"


def _summary_rows(finite: dict, asymptotic: dict | None, paper) -> list[tuple]:
    rows = [("guaranteed bound T", format_seconds(finite["bound_T"]),
             f"{paper.bound_T:.4f} s" if paper else "", "inf (alpha = 1)", "")]
    for key, label, paper_ft, paper_as in (
            ("settling_time_eta", "settling e (1e-6)", "settling_time_eta",
             "asymptotic_settling_time_eta"),
            ("settling_time_z2", "settling z2 (1e-6)", "settling_time_z2",
             "asymptotic_settling_time_z2")):
        rows.append((label, format_seconds(finite[key]),
                     f"{getattr(paper, paper_ft):.2f} s" if paper else "",
                     format_seconds(asymptotic[key]) if asymptotic else "",
                     f"{getattr(paper, paper_as):.2f} s" if paper else ""))
    for i in range(3):
        rows.append((f"TV tau_bar({i + 1})", f"{finite['tv_tau_bar'][i]:.2f}",
                     f"{paper.tv_tau_bar[i]:.2f}" if paper else "",
                     f"{asymptotic['tv_tau_bar'][i]:.2f}" if asymptotic else "",
                     f"{paper.asymptotic_tv_tau_bar[i]:.2f}" if paper else ""))
    for key, label in (("steady_band_eta", "final band max|e|"),
                       ("steady_band_z2", "final band max|z2|")):
        rows.append((label, f"{finite[key]:.1e}", "",
                     f"{asymptotic[key]:.1e}" if asymptotic else "", ""))
    return rows


def _hump_table(title: str, finite: dict, asymptotic: dict | None) -> list[str]:
    """Case 3's table: the hump crossing, finite time against asymptotic."""
    hump = finite["hump"]

    def triple(values):
        return ", ".join(f"{v:.4f}" for v in values)

    rows = [("peak abs e at the hump (x, y, theta)", "peak_abs_eta_error_hump", triple),
            ("RMS position error [m]", "rms_position_error", lambda v: f"{v:.4f}"),
            ("max chassis rise [m]", "max_chassis_rise", lambda v: f"{v:.4f}"),
            ("peak estimated disturbance", "estimated_disturbance_peak",
             lambda v: f"{v:.3f}"),
            ("Upsilon (Delta = 0.1)", "upsilon", lambda v: f"{v:.3f}"),
            ("TV tau_bar", "tv_tau_bar", lambda v: ", ".join(f"{x:.2f}" for x in v)),
            ("max abs wheel torque [N m]", "max_abs_wheel_torque", lambda v: f"{v:.3f}"),
            ("final abs e", "final_abs_eta_error", lambda v: ", ".join(f"{x:.1e}" for x in v)),
            ("real-time factor", "real_time_factor", lambda v: f"{v:.1f}")]
    lines = [f"## {title}", "",
             f"A hump {hump['height'] * 100:g} cm high and {hump['length']:g} m long at "
             f"x = {hump['x']:g} m; alpha = {finite['alpha']:g} against 1, period "
             f"{finite['period']:g} s, plant {finite['plant']}, motors {finite['motor']}. "
             "The paper shows this case only in figures (fig:XZ, fig:torqueG), without "
             "numbers to compare.", "",
             "| metric | finite time | asymptotic |", "|---|---|---|"]
    for label, key, text in rows:
        lines.append(f"| {label} | {text(finite[key])} | "
                     f"{text(asymptotic[key]) if asymptotic else ''} |")
    lines.append("")
    if asymptotic:
        ours, theirs = (run["peak_abs_eta_error_hump"][0] for run in (finite, asymptotic))
        verdict = "better" if ours < theirs else "not better"
        lines += [f"Over the hump the finite-time controller holds the path {verdict} "
                  f"than the asymptotic one: peak |e_x| {ours:.4f} m against {theirs:.4f} m, "
                  f"RMS position error {finite['rms_position_error']:.4f} m against "
                  f"{asymptotic['rms_position_error']:.4f} m.", ""]
    return lines


def write_summary(records: list[dict], path: Path) -> None:
    """A Markdown table per case: finite time against asymptotic, beside the paper's
    Tables 1 and 2 (which the paper measured in Gazebo)."""
    lines = ["# Summary", "",
             "Our runs beside the paper's Tables 1 and 2. The paper's figures were measured "
             "in Gazebo; ours come from the Drake diagram with the controller sampled at "
             "the stated period. \"never\" means the error was still outside the 1e-6 band "
             "at the end of the run; the final band is max |.| over the last 10% of it.",
             ""]
    by_case: dict[str, dict] = {}
    for record in records:
        kind = ("implicit" if record["discretization"] == "implicit"
                else "finite" if record["alpha"] < 1.0 else "asymptotic")
        by_case.setdefault(record["case"], {})[kind] = record
    for case, runs in by_case.items():
        finite = runs.get("finite")
        if finite is None:
            continue
        definition = CASES.get(case)
        paper = definition.paper if definition else None
        asymptotic = runs.get("asymptotic")
        if "hump" in finite:
            lines += _hump_table(definition.title if definition else case, finite, asymptotic)
            continue
        implicit = runs.get("implicit")
        rows = _summary_rows(finite, asymptotic, paper)
        header = ("| metric | ours, finite time | paper, finite time | ours, asymptotic "
                  "| paper, asymptotic |")
        if implicit is not None:   # the same law discretized implicitly (issue 8)
            rows = [row + (cell[1],)
                    for row, cell in zip(rows, _summary_rows(implicit, None, paper))]
            header += " ours, finite time, implicit |"
        lines += [f"## {definition.title if definition else case}", "",
                  f"alpha = {finite['alpha']:g} against 1, period {finite['period']:g} s, "
                  f"plant {finite['plant']}, motors {finite['motor']}."
                  + (f" The implicit column evaluates the same law in its implicit "
                     f"(resolvent) discretization, lambda = {implicit['implicit_step']:g} s."
                     if implicit is not None else ""), "",
                  header, "|---" * (len(rows[0])) + "|"]
        lines += [f"| {' | '.join(row)} |" for row in rows]
        lines.append("")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
