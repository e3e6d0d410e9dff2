"""Finite time on real wheels: the roller detent and the disturbance observer.

On wheels of N explicit rollers the rolling radius dips at each roller handover, so a
robot at rest sits in a detent that a small command does not break: the paper's law,
whose command vanishes with the error, stalls in it. The study runs the paper's law,
its implicit discretization, and the implicit law cancelling the disturbance observer's
estimate on the roller-carrier wheel and on explicit rollers, measures each wheel's
detent, and sweeps the observer's filter time T_f on the roller wheels; it compares
with a prototype of the same study in another physics engine (:data:`PROTOTYPE`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.cases import CASES, FINITE_TIME_ALPHA, case_config
from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, DEFAULT_PERIOD,
                                    FiniteTimeBackstepping, SimulationConfig)
from fwmr_drake.core.control_law import DISCRETIZATIONS
from fwmr_drake.core.model import RobotParameters
from fwmr_drake.core.observer import (DEFAULT_GATE_SPEED, DEFAULT_LIMIT,
                                      DEFAULT_TIME_CONSTANT_SAMPLES, OBSERVERS,
                                      ObserverOptions)
from fwmr_drake.core.validation import require_alpha, require_choice, require_positive
from fwmr_drake.drake.multibody.explicit_rollers import (DEFAULT_ROLLER_RADIUS,
                                                         breakaway_acceleration,
                                                         rolling_radius_ripple)
from fwmr_drake.studies.base import (Finding, StudyResult, finding_lines, format_number,
                                     present, register, strictly_increasing)
from fwmr_drake.studies.observer_noise import (OBSERVER_TV_ALLOWANCE, require_time_constant,
                                               time_constant_text)
from fwmr_drake.studies.plotting import BAND_FLOOR, settling_line
from fwmr_drake.studies.roller_runs import (Detent, RollerRun, RollerRunSummary, WheelStudy,
                                            grid, wheel_label)
from fwmr_drake.studies.runs import require_grid
from fwmr_drake.studies.spread import PERTURBATION, spread_note, spread_text
from fwmr_drake.viz.tables import format_seconds, markdown_table

PLAIN_LAW = ("explicit", "none")             # the paper's law
IMPLICIT_LAW = ("implicit", "none")          # its implicit discretization alone
OBSERVER_LAW = ("implicit", "dob")           # the implicit law cancelling the observer
# The laws the study compares, as (discretization, observer).
REAL_WHEEL_LAWS = (PLAIN_LAW, IMPLICIT_LAW, OBSERVER_LAW)
REAL_WHEEL_THRESHOLDS = (1e-3, 1e-4, 1e-6)   # e's settling bands the study reports
DEFAULT_TIME_CONSTANT = DEFAULT_TIME_CONSTANT_SAMPLES * DEFAULT_PERIOD   # T_f [s]
LAW_LABELS = {PLAIN_LAW: "plain (the paper's law)", IMPLICIT_LAW: "implicit law",
              OBSERVER_LAW: "implicit law + observer"}

DETENT_CANCELLED = 100.0   # "cancels the detent": Case 1's band this many times narrower
SAME_SETTLING = 0.05       # the observer "leaves the settling" within this fraction
SAME_PEAK_TORQUE = 0.05    # ... and the peak wheel torque within this fraction
PROTOTYPE_TV_RISE = 4.0    # the prototype's TV rose 2 to 4 times on roller wheels
CASE2_YAW_FLOOR = 1e-4     # the prototype's Case 2 floor on 12 rollers is 3e-4 rad
SETTLING_BANDS = (1e-3, 1e-4)   # the settling times the observer should leave alone
LATE_SETTLING = 0.10            # settling "shows the breakaway" when this much later ...
PROTOTYPE_LONGEST_TIME = 10 * DEFAULT_PERIOD   # ... than at the default T_f [s]


@dataclass(frozen=True)
class PrototypeCell:
    """One cell of the prototype's table: the band max |e_i| over the last 2.5 s, and
    the times [s] to 1e-3 and to 1e-4 (``None``: never, or not reported)."""

    band: float
    to_1e3: float | None = None
    to_1e4: float | None = None

    def text(self, reported: bool) -> str:
        cells = [f"{self.band:.0e}"]
        if reported:
            cells += [_time(self.to_1e3), _time(self.to_1e4)]
        return ", ".join(cells)


#: Reference data: a prototype of this study in a second physics engine (12- and
#: 24-roller wheels, 0.01 s hold, ideal motors, mu = 1.5, 15 s runs, band max |e_i|
#: over the last 2.5 s), by (case, rollers (0: the ideal wheel), law); its Case 2 cells
#: give the band only. It ran the paper's law and the implicit law with the observer,
#: under its own names (:data:`PROTOTYPE_LAWS`), and reported its detent with 12
#: rollers (:data:`PROTOTYPE_DETENT_12`).
PROTOTYPE = {
    ("case1", 0, PLAIN_LAW): PrototypeCell(9e-8, 3.5, 3.8),
    ("case1", 12, PLAIN_LAW): PrototypeCell(1e-2),
    ("case1", 24, PLAIN_LAW): PrototypeCell(5e-3),
    ("case1", 0, OBSERVER_LAW): PrototypeCell(1e-16, 3.6, 3.9),
    ("case1", 12, OBSERVER_LAW): PrototypeCell(8e-8, 3.5, 4.5),
    ("case1", 24, OBSERVER_LAW): PrototypeCell(5e-9, 3.5, 5.5),
    ("case2", 0, PLAIN_LAW): PrototypeCell(1e-6),
    ("case2", 12, PLAIN_LAW): PrototypeCell(1e-3),
    ("case2", 24, PLAIN_LAW): PrototypeCell(1e-4),
    ("case2", 0, OBSERVER_LAW): PrototypeCell(2e-6),
    ("case2", 12, OBSERVER_LAW): PrototypeCell(3e-4),
    ("case2", 24, OBSERVER_LAW): PrototypeCell(1e-4),
}
PROTOTYPE_LAWS = {PLAIN_LAW: "plain (today's law)",
                  OBSERVER_LAW: "implicit law + speed-gated disturbance observer"}
#: The prototype's detent with 12 rollers: the breakaway body acceleration in
#: translation [m/s^2] and in yaw [rad/s^2].
PROTOTYPE_DETENT_12 = (0.07, 0.43)


def _time(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def _index_of(values, value) -> int | None:
    """The position of ``value`` in ``values`` (within rounding), or None."""
    matches = np.flatnonzero(np.isclose(values, value, rtol=1e-9, atol=0.0))
    return int(matches[0]) if len(matches) else None


def law_label(law) -> str:
    return LAW_LABELS.get(tuple(law), " + ".join(law))


@register("real_wheels", help="the paper's law against the implicit law and the "
          "disturbance observer on the carrier wheel and on 12 and 24 explicit rollers, "
          "Cases 1 and 2", order=80,
          title="Finite time on real wheels: the roller detent and the disturbance observer")
@dataclass(frozen=True)
class RealWheelStudy(WheelStudy):
    """Finite time on real wheels: each law of ``laws`` on the multibody plant's
    roller-carrier wheel (ideal) and on wheels of N explicit rollers, Cases 1 and 2 at
    ``alpha``, sampled at the case's 0.01 s with ideal motors, ``duration`` seconds per
    run, the band taken over the last ``tail_seconds``; and each wheel's detent.

    ``laws`` holds (discretization, observer) pairs (:data:`REAL_WHEEL_LAWS`); the
    observer runs with its default options (:class:`fwmr_drake.core.observer.ObserverOptions`).
    Besides, on each explicit-roller wheel, Case 1 with the implicit law and the
    observer at each filter time T_f [s] of ``time_constants``: how long a T_f the
    detent allows. Every run on explicit rollers runs again ``spread_runs`` times with
    e(0) perturbed (:mod:`fwmr_drake.studies.spread`): the detent makes its figures move
    with the rounding.
    """

    cases: tuple[str, ...] = ("case1", "case2")
    roller_counts: tuple[int, ...] = (12, 24)
    laws: tuple[tuple[str, str], ...] = REAL_WHEEL_LAWS
    time_constants: tuple[float, ...] = tuple(n * DEFAULT_PERIOD for n in (2, 3, 5, 10, 20))
    alpha: float = FINITE_TIME_ALPHA
    duration: float = 15.0
    tail_seconds: float = 2.5
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION
    spread_runs: int = 3

    uses = ("observer_noise",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "cases", tuple(self.cases))
        if not self.cases:
            raise ValueError("cases must not be empty")
        for case in self.cases:
            require_choice("case", case, ("case1", "case2"))
        self._check_wheels()
        object.__setattr__(self, "laws", tuple(tuple(law) for law in self.laws))
        if not self.laws:
            raise ValueError("laws must not be empty")
        for discretization, observer in self.laws:
            require_choice("discretization", discretization, DISCRETIZATIONS)
            require_choice("observer", observer, OBSERVERS)
        if self.time_constants:
            object.__setattr__(self, "time_constants", require_grid(
                "time_constants", self.time_constants,
                lambda name, value: require_time_constant(name, value, DEFAULT_PERIOD)))
        object.__setattr__(self, "alpha", require_alpha(self.alpha))
        require_positive("duration", self.duration)
        require_positive("tail_seconds", self.tail_seconds)
        if not self.duration > self.tail_seconds:
            raise ValueError(f"duration must be longer than the tail of "
                             f"{self.tail_seconds:g} s the band is taken over, got "
                             f"{self.duration!r}")

    def configs(self) -> list[SimulationConfig]:
        return [case_config(case, alpha=self.alpha, duration=self.duration, plant=wheel,
                            controller=FiniteTimeBackstepping(discretization=discretization,
                                                              observer=observer))
                for case in self.cases for wheel in self.wheels
                for discretization, observer in self.laws]

    def sweep_configs(self) -> list[SimulationConfig]:
        """Case 1 on each explicit-roller wheel, implicit law and observer, each T_f."""
        return [case_config("case1", alpha=self.alpha, duration=self.duration, plant=wheel,
                            controller=FiniteTimeBackstepping(
                                discretization="implicit", observer="dob",
                                observer_options=ObserverOptions(time_constant)))
                for wheel in self.wheels[1:] for time_constant in self.time_constants]

    def runs(self) -> list[RollerRun]:
        """The run of each cell of the table, then of the T_f sweep."""
        return [RollerRun(config, REAL_WHEEL_THRESHOLDS, self.tail_seconds)
                for config in self.configs() + self.sweep_configs()]

    def assemble(self, results: list) -> RealWheelEffects:
        summaries, detents, spread = self.results(results)
        shape = (len(self.cases), len(self.wheels), len(self.laws))
        sweep_shape = (len(self.roller_counts), len(self.time_constants))
        main = int(np.prod(shape))
        return RealWheelEffects(
            study=self, runs=grid(summaries[:main], shape), detents=detents,
            sweep=grid(summaries[main:], sweep_shape), runs_spread=grid(spread[:main], shape),
            sweep_spread=grid(spread[main:], sweep_shape))

    @classmethod
    def add_arguments(cls, parser) -> None:
        super().add_arguments(parser)
        parser.add_argument("--duration", type=float, default=cls.duration,
                            help=f"simulated time per run [s], > the {cls.tail_seconds:g} s "
                                 "tail (default %(default)s)")

    @classmethod
    def from_arguments(cls, args) -> RealWheelStudy:
        return cls(duration=args.duration, **cls.wheel_options(args))


@dataclass
class RealWheelEffects(StudyResult):
    """``runs[case, wheel, law]``: the :class:`RollerRunSummary` of each run (wheel 0
    the carrier, then ``study.roller_counts``; laws as ``study.laws``);
    ``detents[k]``: the :class:`Detent` of ``study.roller_counts[k]``; ``sweep[k, j]``:
    Case 1 on ``study.roller_counts[k]`` rollers with the observer at T_f
    ``study.time_constants[j]``. ``runs_spread`` and ``sweep_spread`` hold the perturbed
    runs of each cell (none on the carrier wheel)."""

    study: RealWheelStudy
    runs: np.ndarray
    detents: list[Detent]
    sweep: np.ndarray
    runs_spread: np.ndarray
    sweep_spread: np.ndarray

    def _index(self, case: str, wheel: int, law) -> tuple[int, int, int]:
        study = self.study
        return study.cases.index(case), wheel, study.laws.index(tuple(law))

    def run(self, case: str, wheel: int, law: tuple[str, str]) -> RollerRunSummary:
        """The summary of ``case`` on wheel column ``wheel`` under ``law``."""
        return self.runs[self._index(case, wheel, law)]

    def with_spread(self, case: str, wheel: int, law) -> list[RollerRunSummary]:
        """The run of :meth:`run`, then its perturbed runs that finished."""
        index = self._index(case, wheel, law)
        return [self.runs[index], *(run for run in self.runs_spread[index] if not run.failed)]

    def bands(self) -> np.ndarray:
        """The band of every run, shape (cases, wheels, laws)."""
        return np.vectorize(lambda run: run.band, otypes=[float])(self.runs)

    def settling(self, run: RollerRunSummary, threshold: float) -> float | None:
        return run.settling(threshold, REAL_WHEEL_THRESHOLDS)

    def findings(self, observer_noise=None) -> list[Finding]:
        """The study's findings (the observer-noise study's result, which the section
        weighs the detent's T_f against, decides none of them)."""
        return present(observer_cancels_the_detent(self), paper_law_stalls_in_the_detent(self),
                       observer_leaves_the_ideal_wheel_alone(self),
                       observer_keeps_the_peak_torque(self), observer_effort_on_rollers(self),
                       case2_keeps_a_floor_on_12_rollers(self),
                       more_rollers_drag_in_case2(self),
                       detent_limits_the_time_constant(self))

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "real_wheels", band_figure(self)

    def _cell(self, runs: list[RollerRunSummary]) -> str:
        """A run's band, time to 1e-3 and time to 1e-4, each with its spread."""
        if runs[0].failed:
            return f"failed at {runs[0].failed_at:.2f} s"
        return ", ".join([spread_text([run.band for run in runs], "{:.1e}".format),
                          *(spread_text([self.settling(run, t) for run in runs], _time)
                            for t in REAL_WHEEL_THRESHOLDS[:2])])

    def section(self, figure_paths: dict[str, str], observer_noise=None) -> list[str]:
        study = self.study
        wheels = ["ideal"] + [str(n) for n in study.roller_counts]
        lines = [f"## {study.title}", "",
                 f"Cases {' and '.join(c[-1] for c in study.cases)} at alpha = "
                 f"{study.alpha:g} on the MultibodyPlant robot, on the roller-carrier wheel "
                 "(\"ideal\": its rolling radius does not ripple) and on wheels of N "
                 "explicit rollers; sampled every 0.01 s, ideal motors, mu = 1.5, "
                 f"{study.duration:g} s runs, contact approximation "
                 f"{study.contact_approximation} at a {1e3 * study.wheels[0].time_step:g} ms "
                 "step. Each cell: the band (max |e_i| over the last "
                 f"{study.tail_seconds:g} s), the time to 1e-3, the time to 1e-4 [s]; \"-\" "
                 "is never. The observer runs with its defaults (T_f = "
                 f"{time_constant_text(DEFAULT_TIME_CONSTANT)}, s_c = {DEFAULT_GATE_SPEED:g} "
                 f"m/s, d_max = ({', '.join(f'{x:g}' for x in DEFAULT_LIMIT)})). A prototype "
                 "of this study in a second physics engine (the same set-up) beside ours; "
                 "it did not run the implicit law alone, and its PI and super-twisting rows "
                 "are not implemented here." + spread_note(
                     study.spread_runs, "on explicit rollers the detent makes these figures "
                     "move with the rounding"), ""]
        header = ["law"] + [f"{CASES[case].title}, alpha {study.alpha:g}: "
                            + " / ".join(wheels) for case in study.cases]
        rows = []
        for law in study.laws:
            rows.append([f"{law_label(law)}, ours"] + [
                " / ".join(self._cell(self.with_spread(case, w, law))
                           for w in range(len(study.wheels))) for case in study.cases])
            if tuple(law) in PROTOTYPE_LAWS:
                rows.append([f"{PROTOTYPE_LAWS[tuple(law)]}, prototype"] + [
                    " / ".join(PROTOTYPE[(case, n, tuple(law))].text(case == "case1")
                               if (case, n, tuple(law)) in PROTOTYPE else "?"
                               for n in (0, *study.roller_counts)) for case in study.cases])
        lines += markdown_table(header, rows) + [""]
        lines += ["Control effort and torque: TV of tau_bar (summed over its components), "
                  "peak |wheel torque| [N m], max |tau_bar_i| over the tail (x, y [m/s^2], "
                  "theta [rad/s^2]) and the wheels' largest slip speed [m/s]:", ""]
        rows = []
        for case in study.cases:
            for w, wheel in enumerate(study.wheels):
                for law in study.laws:
                    runs = self.with_spread(case, w, law)
                    if runs[0].failed:
                        rows.append([case, wheel.name, law_label(law)] + ["-"] * 4)
                        continue
                    rows.append([case, wheel.name, law_label(law),
                                 spread_text([sum(r.tv_tau_bar) for r in runs], "{:.1f}".format),
                                 spread_text([r.max_abs_wheel_torque for r in runs],
                                             "{:.3f}".format),
                                 ", ".join(spread_text([r.tail_max_abs_tau_bar[i] for r in runs],
                                                       "{:.2g}".format) for i in range(3)),
                                 spread_text([r.max_slip_speed for r in runs],
                                             lambda v: format_number(v, 2))])
        lines += markdown_table(["case", "wheel", "law", "TV", "peak |tau|",
                                 "tail max |tau_bar|", "max slip"], rows) + [""]
        rows = [[f"{n}", f"{1e6 * detent.ripple:.1f}",
                 f"{detent.breakaway_predicted[1]:.3f} / {detent.breakaway_measured[0]:.3f}",
                 f"{detent.breakaway_predicted[2]:.3f} / {detent.breakaway_measured[1]:.3f}",
                 " / ".join(f"{x:g}" for x in PROTOTYPE_DETENT_12) if n == 12 else "-"]
                for n, detent in zip(study.roller_counts, self.detents)]
        lines += ["The detent (the wheels' rolling radius dips at each roller handover): the "
                  "ripple and the body acceleration that breaks the resting robot away, "
                  "predicted from the shape (quasi-static) / measured on the MultibodyPlant "
                  "(a slow ramp), beside the prototype's:", ""]
        lines += markdown_table(["rollers", "ripple [um]", "breakaway sideways [m/s^2]",
                                 "breakaway yaw [rad/s^2]", "prototype (translation / yaw)"],
                                rows) + [""]
        lines += ["Where ours differ from the prototype's, and why:", ""]
        if 12 in study.roller_counts:
            ours = self.detents[study.roller_counts.index(12)]
            params = RobotParameters()
            fattest = 0.5 * params.wheel_radius
            fat = breakaway_acceleration(params, 12, fattest)
            lines.append(f"- The detent: with 12 rollers ours breaks away at "
                         f"{ours.breakaway_measured[0]:.2f} m/s^2 and "
                         f"{ours.breakaway_measured[1]:.2f} rad/s^2 "
                         f"({1e6 * ours.ripple:.0f} um of ripple, rollers of radius "
                         f"{1e3 * DEFAULT_ROLLER_RADIUS:g} mm), the prototype at "
                         f"{PROTOTYPE_DETENT_12[0]:g} and {PROTOTYPE_DETENT_12[1]:g}. Even the "
                         f"fattest rollers of our shape (radius r / 2 = {1e3 * fattest:g} mm) "
                         f"would break away at {fat[0]:.3f} m/s^2 and {fat[2]:.2f} rad/s^2 "
                         f"({1e6 * rolling_radius_ripple(params, 12, fattest):.0f} um of "
                         "ripple): the prototype's rollers are fatter than ours, its detent "
                         "shallower. Where the paper's law stalls depends on how the robot "
                         "comes into the detent, not only on its depth, so the bands differ "
                         "in both directions.")
        lines.append(f"- The contact solver: ours is Drake's {study.contact_approximation} "
                     "approximation, the prototype's another engine's; the friction "
                     "coefficient is the same (mu = 1.5). Where the paper's law stalls "
                     "depends on the solver: `python run.py study real-wheels --contact sap` "
                     "(or tamsi, on Drake before 1.57) reruns this table with another one "
                     "(README).")
        lines.append("- The band is max |e_i| (the largest component), settling is every "
                     "component inside the threshold and staying there for 1 s to the end of "
                     "the run (`metrics.settling_time`).")
        lines += [""] + self._time_constant_lines(observer_noise)
        lines += [""] + finding_lines(self.findings())
        if "real_wheels" in figure_paths:
            lines += ["", f"![real wheels]({figure_paths['real_wheels']})"]
        return lines + [""]

    def _time_constant_lines(self, noise) -> list[str]:
        """The observer's T_f on roller wheels: Case 1's settling and TV at each T_f, and
        the T_f that both the detent and the velocity noise (the observer-noise study
        ``noise``, if given) allow."""
        study = self.study
        if self.sweep.size == 0:
            return []
        rows = []
        for k, n in enumerate(study.roller_counts):
            for j, t in enumerate(study.time_constants):
                runs = [self.sweep[k, j],
                        *(run for run in self.sweep_spread[k, j] if not run.failed)]
                failed = runs[0].failed
                rows.append([f"{n}", time_constant_text(t), self._cell(runs),
                             "-" if failed else spread_text(
                                 [self.settling(run, 1e-6) for run in runs], _time),
                             "-" if failed else spread_text(
                                 [sum(run.tv_tau_bar) for run in runs], "{:.1f}".format)])
        lines = ["The observer's filter time on roller wheels: Case 1, implicit law with the "
                 "observer, at each T_f (band, time to 1e-3, to 1e-4; then to 1e-6; TV):", ""]
        lines += markdown_table(["rollers", "T_f", "band, to 1e-3, to 1e-4", "to 1e-6", "TV"],
                                rows)
        longest = [t for t in longest_time_constant(self) if t is not None]
        if not longest or noise is None or "implicit" not in noise.study.discretizations:
            return lines
        limit = min(longest)
        method = noise.study.discretizations.index("implicit")
        parts = []
        for i, sigma in enumerate(noise.study.noise_levels):
            needed = noise.recommended_time_constant()[i][method]
            if needed is not None and needed <= limit:
                parts.append(f"{sigma:g} m/s: {time_constant_text(needed)} (the noise asks "
                             f"for at least {time_constant_text(needed)}, the detent allows up "
                             f"to {time_constant_text(limit)})")
                continue
            column = _index_of(noise.study.time_constants, limit)
            at_limit = (f"; at {time_constant_text(limit)} the TV is "
                        f"{noise.tv_ratio[i, method, 2 + column]:.2f} times the noise floor's"
                        if column is not None else "")
            parts.append(f"{sigma:g} m/s: no T_f meets both (the noise asks for "
                         + (time_constant_text(needed) if needed is not None
                            else "more than the grid")
                         + f", the detent allows up to {time_constant_text(limit)}){at_limit}")
        return lines + ["", "The T_f for the implicit law with the observer on roller "
                        "wheels, the longest the detent allows (settling to 1e-4 within "
                        f"{LATE_SETTLING:.0%} of the default's) against the shortest the "
                        "velocity noise allows (TV within "
                        f"{OBSERVER_TV_ALLOWANCE:.0%} of the noise floor's, planar study): "
                        + "; ".join(parts) + "."]

    def record(self) -> dict:
        study = self.study
        return {"cases": list(study.cases), "alpha": study.alpha,
                "duration": study.duration, "tail_seconds": study.tail_seconds,
                "wheels": [w.name for w in study.wheels],
                "laws": [list(law) for law in study.laws],
                "contact_approximation": study.contact_approximation,
                "time_step": study.wheels[0].time_step,
                "thresholds": list(REAL_WHEEL_THRESHOLDS), "bands": self.bands(),
                "runs": self.runs.tolist(),
                "detents": dict(zip((str(n) for n in study.roller_counts), self.detents)),
                "time_constants": list(study.time_constants),
                "time_constant_sweep": self.sweep.tolist(),
                "perturbation": PERTURBATION,
                "runs_spread": self.runs_spread.tolist(),
                "time_constant_sweep_spread": self.sweep_spread.tolist()}


# --------------------------------------------------------------------------- findings


def _with_laws(effects: RealWheelEffects, *laws) -> RealWheelEffects | None:
    """``effects`` if its study ran every law of ``laws``."""
    return None if any(law not in effects.study.laws for law in laws) else effects


def observer_cancels_the_detent(effects: RealWheelEffects) -> Finding | None:
    study = effects.study
    if (_with_laws(effects, PLAIN_LAW, OBSERVER_LAW) is None or "case1" not in study.cases
            or not study.roller_counts):
        return None
    ratios, parts = [], []
    for wheel in range(1, len(study.wheels)):
        plain, observed = (effects.run("case1", wheel, law).band
                           for law in (PLAIN_LAW, OBSERVER_LAW))
        ratio = plain / observed if observed > 0.0 else np.inf
        ratios.append(ratio)
        plain_text, observed_text = (
            spread_text([run.band for run in effects.with_spread("case1", wheel, law)],
                        "{:.1e}".format) for law in (PLAIN_LAW, OBSERVER_LAW))
        parts.append(f"{wheel_label(study.roller_counts, wheel)}: {plain_text} against "
                     f"{observed_text} ({ratio:.1e}x)")
    return Finding(f"On explicit rollers the implicit law with the observer ends Case 1 in "
                   f"a band at least {DETENT_CANCELLED:g} times narrower than the paper's "
                   "law", bool(np.all(np.array(ratios) >= DETENT_CANCELLED)),
                   f"Max |e_i| over the last {study.tail_seconds:g} s: " + "; ".join(parts)
                   + ".")


def paper_law_stalls_in_the_detent(effects: RealWheelEffects) -> Finding | None:
    study = effects.study
    if (_with_laws(effects, PLAIN_LAW) is None or "case1" not in study.cases
            or not study.roller_counts):
        return None
    holds, parts = True, []
    for wheel in range(1, len(study.wheels)):
        run = effects.run("case1", wheel, PLAIN_LAW)
        label = wheel_label(study.roller_counts, wheel)
        if run.failed:
            holds = False
            parts.append(f"{label}: the run failed")
            continue
        limit = effects.detents[wheel - 1].breakaway_limit()
        below = all(run.tail_max_abs_tau_bar[i] < limit[i] for i in range(3))
        to_1e4 = effects.settling(run, 1e-4)
        holds &= below and to_1e4 is None
        parts.append(f"{label}: e to 1e-4 {format_seconds(to_1e4)}, tail commands (x, y, "
                     "theta) " + ", ".join(f"{v:.2g}" for v in run.tail_max_abs_tau_bar)
                     + f" against a measured breakaway of {limit[1]:.2g} m/s^2 and "
                     f"{limit[2]:.2g} rad/s^2")
    return Finding("On explicit rollers the paper's law stalls in the detent in Case 1: e "
                   "never stays within 1e-4, and its commands over the tail stay below the "
                   "acceleration that breaks the robot away", holds, "; ".join(parts) + ".")


def observer_leaves_the_ideal_wheel_alone(effects: RealWheelEffects) -> Finding | None:
    if _with_laws(effects, IMPLICIT_LAW, OBSERVER_LAW) is None:
        return None
    worst, parts = 0.0, []
    for case in effects.study.cases:
        without, observed = (effects.run(case, 0, law) for law in (IMPLICIT_LAW,
                                                                   OBSERVER_LAW))
        for threshold in SETTLING_BANDS:
            a, b = effects.settling(without, threshold), effects.settling(observed, threshold)
            change = np.inf if a is None or b is None else abs(b - a) / a
            worst = max(worst, change)
            parts.append(f"{case} to {threshold:g}: {format_seconds(b)} against "
                         f"{format_seconds(a)}")
    return Finding("On the ideal (carrier) wheel the observer leaves the implicit law's "
                   f"settling times to {' and '.join(f'{t:g}' for t in SETTLING_BANDS)} "
                   f"within {SAME_SETTLING:.0%} (the prototype: within 1 to 4%)",
                   bool(worst <= SAME_SETTLING),
                   "With the observer against without: " + "; ".join(parts)
                   + f" (largest change {worst:.1%}).")


def observer_keeps_the_peak_torque(effects: RealWheelEffects) -> Finding | None:
    if _with_laws(effects, IMPLICIT_LAW, OBSERVER_LAW) is None:
        return None
    changes = []
    for case in effects.study.cases:
        for wheel in range(len(effects.study.wheels)):
            without, observed = (effects.run(case, wheel, law)
                                 for law in (IMPLICIT_LAW, OBSERVER_LAW))
            if not without.failed and not observed.failed:
                changes.append(observed.max_abs_wheel_torque / without.max_abs_wheel_torque
                               - 1.0)
    worst = max(np.abs(changes)) if changes else np.inf
    return Finding(f"The observer leaves the peak wheel torque within {SAME_PEAK_TORQUE:.0%} "
                   "on every wheel (the prototype: unchanged)", bool(worst <= SAME_PEAK_TORQUE),
                   f"Its change against the implicit law alone: {min(changes):+.1%} to "
                   f"{max(changes):+.1%} over {len(changes)} pairs of runs.")


def observer_effort_on_rollers(effects: RealWheelEffects) -> Finding | None:
    study = effects.study
    if _with_laws(effects, PLAIN_LAW, OBSERVER_LAW) is None or not study.roller_counts:
        return None
    ratios, parts = [], []
    for case in study.cases:
        for wheel in range(1, len(study.wheels)):
            plain, observed = (effects.run(case, wheel, law) for law in (PLAIN_LAW,
                                                                       OBSERVER_LAW))
            if plain.failed or observed.failed:
                continue
            ratio = sum(observed.tv_tau_bar) / sum(plain.tv_tau_bar)
            ratios.append(ratio)
            parts.append(f"{case}, {wheel_label(study.roller_counts, wheel)}: {ratio:.2f}x")
    if not ratios:
        return None
    return Finding(f"On roller wheels the observer costs at most {PROTOTYPE_TV_RISE:g} times "
                   "the paper's law's control effort (TV of tau_bar, summed; the prototype: "
                   "2 to 4 times)", bool(max(ratios) <= PROTOTYPE_TV_RISE),
                   "; ".join(parts) + ".")


def case2_keeps_a_floor_on_12_rollers(effects: RealWheelEffects) -> Finding | None:
    study = effects.study
    if "case2" not in study.cases or 12 not in study.roller_counts:
        return None
    wheel = study.roller_counts.index(12) + 1
    yaw = {law: effects.run("case2", wheel, law).band_e[2] for law in study.laws
           if not effects.run("case2", wheel, law).failed}
    return Finding(f"Case 2 on 12 rollers keeps a yaw floor above {CASE2_YAW_FLOOR:g} rad "
                   "under every law (the prototype: about 3e-4 rad, the roller frequency "
                   "near the loop's Nyquist rate)",
                   bool(yaw) and min(yaw.values()) > CASE2_YAW_FLOOR,
                   "Max |e_theta| over the tail: " + "; ".join(
                       f"{' + '.join(law)}: {value:.1e} rad" for law, value in yaw.items())
                   + ".")


def more_rollers_drag_in_case2(effects: RealWheelEffects) -> Finding | None:
    study = effects.study
    if (_with_laws(effects, PLAIN_LAW) is None or "case2" not in study.cases
            or len(study.roller_counts) < 2):
        return None
    counts = study.roller_counts
    order = np.argsort(counts)
    bands = [effects.run("case2", int(k) + 1, PLAIN_LAW).band for k in order]
    evidence = "Max |e_i| over the tail: " + ", ".join(
        f"{counts[k]} rollers {b:.1e}" for k, b in zip(order, bands)) + "."
    if OBSERVER_LAW in study.laws:
        estimates = [effects.run("case2", int(k) + 1, OBSERVER_LAW).tail_mean_d_hat
                     for k in order]
        evidence += (" The observer's mean estimate of the yaw disturbance over the tail, "
                     "which the paper's law balances with a yaw error: " + ", ".join(
                         f"{counts[k]} rollers {d[2]:+.3f} rad/s^2"
                         for k, d in zip(order, estimates) if d is not None) + ".")
    return Finding("In Case 2, which keeps moving, the paper's law ends in a narrower band "
                   "on the wheel with more rollers (smaller ripple), as in Case 1",
                   strictly_increasing(-np.array(bands)), evidence)


def settling_delays(effects: RealWheelEffects) -> np.ndarray:
    """By roller count and T_f of the sweep: how much later Case 1's e settles to 1e-4
    than at the default T_f (inf: never; NaN without the default)."""
    delays = np.full(effects.sweep.shape, np.nan)
    default = _index_of(effects.study.time_constants, DEFAULT_TIME_CONSTANT)
    if default is None:
        return delays
    for k in range(effects.sweep.shape[0]):
        reference = effects.settling(effects.sweep[k, default], 1e-4)
        for j in range(effects.sweep.shape[1]):
            t = effects.settling(effects.sweep[k, j], 1e-4)
            delays[k, j] = (np.inf if t is None or reference is None
                            else t / reference - 1.0)
    return delays


def longest_time_constant(effects: RealWheelEffects) -> list[float | None]:
    """By roller count: the longest T_f [s] of the sweep up to which no T_f delays Case
    1's settling to 1e-4 by more than :data:`LATE_SETTLING` (None: not even the
    shortest)."""
    times = np.array(effects.study.time_constants)
    order = np.argsort(times)
    longest = []
    for row in settling_delays(effects):
        late = row[order] > LATE_SETTLING
        count = int(np.argmax(late)) if late.any() else len(order)
        longest.append(float(times[order][count - 1]) if count else None)
    return longest


def detent_limits_the_time_constant(effects: RealWheelEffects) -> Finding | None:
    if effects.sweep.size == 0 or np.isnan(settling_delays(effects)).all():
        return None
    study = effects.study
    longest = longest_time_constant(effects)
    parts = []
    for k, n in enumerate(study.roller_counts):
        times = ", ".join(
            f"{time_constant_text(t)} " + spread_text(
                [effects.settling(run, 1e-4) for run in (effects.sweep[k, j],
                                                         *effects.sweep_spread[k, j])],
                format_seconds)
            for j, t in enumerate(study.time_constants))
        parts.append(f"{n} rollers: {times} (longest within {LATE_SETTLING:.0%}: "
                     + (f"{time_constant_text(longest[k])})" if longest[k] is not None
                        else "none)"))
    holds = all(value is not None and value >= PROTOTYPE_LONGEST_TIME - 1e-12
                for value in longest)
    holds &= bool(np.all(settling_delays(effects)[
        :, np.array(study.time_constants) > PROTOTYPE_LONGEST_TIME + 1e-12] > LATE_SETTLING))
    return Finding(f"On explicit rollers the observer's T_f may reach "
                   f"{time_constant_text(PROTOTYPE_LONGEST_TIME)} and no further: up to it "
                   f"Case 1 settles to 1e-4 within {LATE_SETTLING:.0%} of the default "
                   f"{time_constant_text(DEFAULT_TIME_CONSTANT)}'s, above it the breakaway "
                   "shows (the prototype's limit)", holds,
                   "Settling of e to 1e-4 by T_f: " + "; ".join(parts) + ".")


# --------------------------------------------------------------------------- figures


def band_figure(effects: RealWheelEffects) -> Figure:
    """The band max |e_i| over the tail of each law (bars) on each wheel, one panel per
    case, against the 1e-6 settling band (log scale; no bar: the run failed)."""
    study = effects.study
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    panels = figure.subplots(1, len(study.cases), squeeze=False)[0]
    positions = np.arange(len(study.wheels))
    width = 0.8 / len(study.laws)
    bands = effects.bands()
    for c, (axes, case) in enumerate(zip(panels, study.cases)):
        for k, law in enumerate(study.laws):
            axes.bar(positions + (k - 0.5 * (len(study.laws) - 1)) * width,
                     np.nan_to_num(np.maximum(bands[c, :, k], BAND_FLOOR), nan=0.0), width,
                     label=" + ".join(law), log=True)
        settling_line(axes)
        axes.set_xticks(positions, [w.name for w in study.wheels], fontsize="small")
        axes.set_ylabel(f"max |e_i| over the last {study.tail_seconds:g} s")
        axes.set_title(f"{case}, alpha = {study.alpha:g}")
        axes.grid(True, which="both", axis="y", alpha=0.3)
        axes.legend(fontsize="small")
    figure.suptitle("Finite time on real wheels: the paper's law against the observer")
    return figure
