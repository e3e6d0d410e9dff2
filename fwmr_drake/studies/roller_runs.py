"""The tasks of the studies on explicit-roller wheels: one multibody run summarised
(:class:`RollerRun`), and a wheel's detent (:class:`DetentTask`), each with a typed
summary that the cache stores as plain JSON data."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Sequence

import numpy as np

from fwmr_drake.core.config import (CONTACT_APPROXIMATIONS, DEFAULT_CONTACT_APPROXIMATION,
                                    MultibodyRobotPlant, SimulationConfig)
from fwmr_drake.core.metrics import final_seconds, settling_time, steady_tail, wheel_slip_speed
from fwmr_drake.core.model import RobotParameters
from fwmr_drake.core.validation import require_plain_numbers, require_positive
from fwmr_drake.drake.diagrams import SimulationFailed, simulate
from fwmr_drake.drake.multibody.contact import (available_contact_approximations,
                                               require_contact_approximation)
from fwmr_drake.drake.multibody.explicit_rollers import (DEFAULT_ROLLER_RADIUS,
                                                         breakaway_acceleration,
                                                         measure_breakaway_acceleration,
                                                         rolling_radius_ripple,
                                                         sideways_speed_deficit)
from fwmr_drake.studies.base import Study
from fwmr_drake.studies.runs import THRESHOLDS, listed, require_grid
from fwmr_drake.studies.spread import add_spread_argument, perturbed, require_spread_runs


def _tuple(value):
    return None if value is None else tuple(value)


@dataclass(frozen=True)
class RollerRunSummary:
    """What the roller studies keep of a multibody run; a run that Drake could not
    finish keeps only the time it failed at (``failed_at``; every other field ``None``).

    Attributes:
        failed_at: the simulated time at which the run failed [s], or ``None``.
        band_e, band_z2: max |e_i|, max |z2_i| over the tail, per component.
        tail_max_abs_tau_bar: max |tau_bar_i| over the tail (x, y [m/s^2], theta
            [rad/s^2]).
        settling_eta_bands: e's settling times into each band of the task's thresholds
            (``None``: never).
        tv_tau_bar: the TV of each component of tau_bar over the run.
        max_abs_wheel_torque: the peak |wheel torque| [N m].
        tail_mean_d_hat: the observer's mean estimate over the tail (``None`` without
            the observer).
        max_slip_speed, max_slip_speed_across, slip_fraction: the wheels' slip
            (:class:`~fwmr_drake.core.metrics.SlipMetrics`).
        tail_mean_slip_speed: the wheels' mean sliding speed over the tail (their
            creep) [m/s].
        wall_time: the run's wall time [s].
    """

    failed_at: float | None = None
    band_e: tuple[float, float, float] | None = None
    band_z2: tuple[float, float, float] | None = None
    tail_max_abs_tau_bar: tuple[float, float, float] | None = None
    settling_eta_bands: tuple | None = None
    tv_tau_bar: tuple[float, float, float] | None = None
    max_abs_wheel_torque: float | None = None
    tail_mean_d_hat: tuple[float, float, float] | None = None
    max_slip_speed: float | None = None
    max_slip_speed_across: float | None = None
    slip_fraction: float | None = None
    tail_mean_slip_speed: float | None = None
    wall_time: float | None = None

    @property
    def failed(self) -> bool:
        return self.failed_at is not None

    @property
    def band(self) -> float:
        """max |e_i| over the tail and the components (NaN for a failed run)."""
        return float("nan") if self.failed else max(self.band_e)

    def settling(self, threshold: float, thresholds: Sequence[float]) -> float | None:
        """e's settling time into ``threshold``, one of ``thresholds`` (those of the
        task that made it); ``None``: never, or the run failed."""
        return None if self.failed else self.settling_eta_bands[list(thresholds).index(
            threshold)]

    def to_data(self) -> dict:
        """Plain data for the cache: only ``failed_at`` for a failed run."""
        return {"failed_at": self.failed_at} if self.failed else asdict(self)

    @classmethod
    def from_data(cls, data) -> RollerRunSummary:
        """The inverse of :meth:`to_data`; ``ValueError`` if ``data`` does not fit."""
        keys = ({"failed_at"} if isinstance(data, dict) and data.get("failed_at") is not None
                else {f.name for f in fields(cls)})
        if not isinstance(data, dict) or set(data) != keys:
            raise ValueError("a roller-run summary has the wrong keys")
        for key, value in data.items():
            require_plain_numbers(key, value)
        return cls(**{key: _tuple(value) if isinstance(value, list) else value
                      for key, value in data.items()})


@dataclass(frozen=True)
class RollerRun:
    """A task: one closed-loop run on the multibody plant, summarised for the roller
    studies (:class:`RollerRunSummary`); a run that Drake cannot finish is kept as the
    time it failed at.

    The bands are taken over the run's tail: its last ``tail_seconds``, or with ``None``
    its last ``STEADY_TAIL_FRACTION``; the settling times are into each band of
    ``thresholds``.
    """

    config: SimulationConfig
    thresholds: tuple[float, ...] = THRESHOLDS
    tail_seconds: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "thresholds", require_grid("thresholds", self.thresholds))
        if self.tail_seconds is not None:
            require_positive("tail_seconds", self.tail_seconds)

    def run(self) -> RollerRunSummary:
        try:
            result = simulate(self.config)
        except SimulationFailed as failure:
            return RollerRunSummary(failed_at=failure.time)
        tail = (steady_tail(len(result.t)) if self.tail_seconds is None
                else final_seconds(result.t, self.tail_seconds))
        return RollerRunSummary(
            band_e=tuple(np.max(np.abs(result.e[tail]), axis=0).tolist()),
            band_z2=tuple(np.max(np.abs(result.z2[tail]), axis=0).tolist()),
            tail_max_abs_tau_bar=tuple(np.max(np.abs(result.tau_bar[tail]),
                                              axis=0).tolist()),
            settling_eta_bands=tuple(settling_time(result.t, result.e, band)
                                     for band in self.thresholds),
            tv_tau_bar=tuple(result.metrics.tv_tau_bar),
            max_abs_wheel_torque=result.metrics.max_abs_wheel_torque,
            tail_mean_d_hat=(tuple(np.mean(result.extra["d_hat"][tail], axis=0).tolist())
                             if "d_hat" in result.extra else None),
            max_slip_speed=result.slip.max_slip_speed,
            max_slip_speed_across=result.slip.max_slip_speed_across,
            slip_fraction=result.slip.slip_fraction,
            tail_mean_slip_speed=float(np.mean(wheel_slip_speed(
                result.extra["slip_velocity"][tail]))),
            wall_time=result.wall_time)

    def encode_result(self, summary: RollerRunSummary) -> dict:
        return summary.to_data()

    def decode_result(self, data) -> RollerRunSummary:
        return RollerRunSummary.from_data(data)


@dataclass(frozen=True)
class Detent:
    """A wheel of N explicit rollers' detent (the dip of its rolling radius at each
    roller handover).

    Attributes:
        ripple: the rolling radius's ripple [m].
        sideways_deficit: the sideways speed limit 1 - sinc(pi / N).
        breakaway_predicted: the body acceleration that breaks the resting robot away,
            from the shape (quasi-static): forward, sideways [m/s^2], yaw [rad/s^2].
        breakaway_measured: the same measured on the MultibodyPlant (a slow ramp):
            sideways [m/s^2], yaw [rad/s^2] (forward and sideways share the prediction).
    """

    ripple: float
    sideways_deficit: float
    breakaway_predicted: tuple[float, float, float]
    breakaway_measured: tuple[float, float]

    def breakaway_limit(self) -> tuple[float, float, float]:
        """The measured breakaway as a limit on (tau_bar_x, tau_bar_y, tau_bar_theta)."""
        sideways, yaw = self.breakaway_measured
        return (sideways, sideways, yaw)

    def to_data(self) -> dict:
        return asdict(self)

    @classmethod
    def from_data(cls, data) -> Detent:
        """The inverse of :meth:`to_data`; ``ValueError`` if ``data`` does not fit."""
        if not isinstance(data, dict) or set(data) != {f.name for f in fields(cls)}:
            raise ValueError("a detent summary has the wrong keys")
        for key, value in data.items():
            require_plain_numbers(key, value)
        return cls(**{key: _tuple(value) if isinstance(value, list) else value
                      for key, value in data.items()})


@dataclass(frozen=True)
class DetentTask:
    """A task: the :class:`Detent` of a wheel of N explicit rollers, from its shape and
    measured on the MultibodyPlant with ``contact_approximation``
    (:mod:`fwmr_drake.drake.multibody.explicit_rollers`)."""

    rollers: int
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION

    def run(self) -> Detent:
        params = RobotParameters()
        b = DEFAULT_ROLLER_RADIUS
        return Detent(
            ripple=rolling_radius_ripple(params, self.rollers, b),
            sideways_deficit=sideways_speed_deficit(self.rollers),
            breakaway_predicted=tuple(breakaway_acceleration(params, self.rollers,
                                                             b).tolist()),
            breakaway_measured=tuple(measure_breakaway_acceleration(
                axis, params, self.rollers, b, self.contact_approximation)
                for axis in (1, 2)))

    def encode_result(self, detent: Detent) -> dict:
        return detent.to_data()

    def decode_result(self, data) -> Detent:
        return Detent.from_data(data)


def roller_wheels(roller_counts: Sequence[int], contact_approximation: str
                  ) -> tuple[MultibodyRobotPlant, ...]:
    """The wheels the roller studies compare: the roller-carrier wheel (the ideal,
    ripple-free wheel), then N explicit rollers for each of ``roller_counts``, all with
    ``contact_approximation`` and the multibody plant's default step."""
    return (MultibodyRobotPlant(contact_approximation=contact_approximation),
            *(MultibodyRobotPlant(wheels="rollers", rollers=n,
                                  contact_approximation=contact_approximation)
              for n in roller_counts))


def require_roller_counts(values) -> tuple[int, ...]:
    """Roller counts as a tuple of ints, each checked by the plant spec."""
    return tuple(MultibodyRobotPlant(wheels="rollers", rollers=n).rollers for n in values)


def wheel_label(roller_counts: Sequence[int], wheel: int) -> str:
    """The wheel of column ``wheel`` in prose: the ideal wheel, or N rollers."""
    return "ideal wheel" if wheel == 0 else f"{roller_counts[wheel - 1]} rollers"


def on_rollers(task: RollerRun) -> bool:
    return task.config.plant.wheels == "rollers"


def spread_tasks(tasks: Sequence[RollerRun], count: int) -> list[RollerRun]:
    """The perturbed runs (:func:`~fwmr_drake.studies.spread.perturbed`) of the tasks on
    explicit-roller wheels, whose figures move with the rounding in the detent:
    ``count`` of each, in turn."""
    return [RollerRun(config, task.thresholds, task.tail_seconds)
            for task in tasks if on_rollers(task) for config in perturbed(task.config, count)]


def wheel_tasks(runs: Sequence[RollerRun], roller_counts: Sequence[int],
                contact_approximation: str, spread_runs: int) -> list:
    """The tasks of a study on explicit-roller wheels: its ``runs``, the detent of each
    roller count, then ``spread_runs`` perturbed runs of each run on rollers."""
    return [*runs, *(DetentTask(n, contact_approximation) for n in roller_counts),
            *spread_tasks(runs, spread_runs)]


def wheel_results(runs: Sequence[RollerRun], results: Sequence, roller_counts: Sequence[int],
                  spread_runs: int) -> tuple[list, list, list]:
    """The results of :func:`wheel_tasks` as the summary of each run, the detent of each
    roller count, and the perturbed runs of each run (none on the carrier wheel)."""
    summaries = list(results[:len(runs)])
    detents = list(results[len(runs):len(runs) + len(roller_counts)])
    perturbed_runs, start = [], len(runs) + len(roller_counts)
    for task in runs:
        size = spread_runs if on_rollers(task) else 0
        perturbed_runs.append(tuple(results[start:start + size]))
        start += size
    return summaries, detents, perturbed_runs


class WheelStudy(Study):
    """What the studies on explicit-roller wheels share: a subclass (a frozen dataclass
    with the fields ``roller_counts``, ``contact_approximation`` and ``spread_runs``)
    lists its :class:`RollerRun` tasks with ``runs()``; it runs them, the detent of each
    roller count, and ``spread_runs`` perturbed runs of each run on rollers
    (:func:`wheel_tasks`)."""

    long_running = True

    def _check_wheels(self) -> None:
        """Check the wheel fields (call it from ``__post_init__``)."""
        object.__setattr__(self, "roller_counts", require_roller_counts(self.roller_counts))
        MultibodyRobotPlant(contact_approximation=self.contact_approximation)   # checks it
        object.__setattr__(self, "spread_runs", require_spread_runs(self.spread_runs))

    @property
    def wheels(self) -> tuple[MultibodyRobotPlant, ...]:
        """The wheel of each column: the carrier, then N explicit rollers."""
        return roller_wheels(self.roller_counts, self.contact_approximation)

    def runs(self) -> list[RollerRun]:
        raise NotImplementedError

    def tasks(self) -> list:
        return wheel_tasks(self.runs(), self.roller_counts, self.contact_approximation,
                           self.spread_runs)

    def results(self, results: list) -> tuple[list, list, list]:
        """The results of :meth:`tasks` as :func:`wheel_results` splits them."""
        return wheel_results(self.runs(), results, self.roller_counts, self.spread_runs)

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--rollers", type=int, nargs="+", default=cls.roller_counts,
                            metavar="N", help="rollers per wheel of the explicit-roller "
                            "wheels, the carrier wheel always runs too (default "
                            f"{listed(cls.roller_counts)})")
        parser.add_argument("--contact", choices=CONTACT_APPROXIMATIONS,
                            metavar="{" + ",".join(available_contact_approximations()) + "}",
                            default=cls.contact_approximation,
                            help="Drake's discrete contact approximation, of those this "
                                 "Drake offers (default %(default)s)")
        add_spread_argument(parser, cls.spread_runs, "each run on explicit rollers")

    @classmethod
    def wheel_options(cls, args) -> dict:
        """The fields that the options of :meth:`add_arguments` set."""
        return {"roller_counts": tuple(args.rollers),
                "contact_approximation": require_contact_approximation(args.contact,
                                                                       "contact"),
                "spread_runs": args.spread_runs}


def grid(values: Sequence, shape: tuple[int, ...]) -> np.ndarray:
    """``values`` (summaries, or tuples of them) as an object array of ``shape``."""
    array = np.empty(len(values), dtype=object)
    for index, value in enumerate(values):
        array[index] = value
    return array.reshape(shape)
