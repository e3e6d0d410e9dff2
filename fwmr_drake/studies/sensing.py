"""Finite time with real sensors: each realism layer of the sensing stage alone and all
together (the Nexus preset), with and without the wheels' Kalman filter, for the
explicit and the implicit law, on the planar plant in the Drake diagram (the batch
simulator models ideal sensors only); and the Nexus preset again on the multibody
plant, on the roller-carrier wheel and on explicit rollers, with and without the
disturbance observer that the rollers' detent needs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, FiniteTimeBackstepping,
                                    SimulationConfig)
from fwmr_drake.core.control_law import DISCRETIZATIONS
from fwmr_drake.core.metrics import settling_time, steady_tail
from fwmr_drake.core.model import RobotParameters
from fwmr_drake.core.sensors import SENSOR_PRESETS, OdometryDrift, SensorSpec
from fwmr_drake.core.validation import (require_choice, require_plain_numbers,
                                        require_positive, require_whole)
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.studies.base import (Finding, Study, StudyResult, finding_lines,
                                     format_number, register)
from fwmr_drake.studies.roller_runs import require_roller_counts, roller_wheels, wheel_label
from fwmr_drake.studies.runs import listed
from fwmr_drake.viz.tables import markdown_table

NEXUS = SENSOR_PRESETS["nexus"]
SETTLING_BANDS = (1e-3, 1e-4, 1e-6)
MAX_SEEDS = 100
# The targets the study checks: the Nexus preset without an estimator ends in a band within
# NEXUS_BAND and raises the TV more than NEXUS_TV_FACTOR times over the exact state's;
# with the Kalman filter, the band is within KALMAN_BAND_FACTOR of the exact state's with
# the same delay (or below ROUNDING_BAND) and the TV within KALMAN_TV_FACTOR of its.
NEXUS_BAND = (1e-5, 1e-2)
NEXUS_TV_FACTOR = 10.0
KALMAN_BAND_FACTOR = 10.0
ROUNDING_BAND = 1e-9
KALMAN_TV_FACTOR = 1.5
ODOMETRY_HEADING_TOLERANCE = 0.1


@dataclass(frozen=True)
class SensingRow:
    """One row of the study: the sensing, whether the law cancels the disturbance
    observer's estimate, and the row (of the same delay and observer) without the
    realism the row's estimator is to undo: its reference for the targets."""

    sensors: SensorSpec
    reference: str
    observer: str = "none"


def _layers() -> dict[str, SensingRow]:
    """The rows by their labels."""
    gyro = SensorSpec(gyro_noise=NEXUS.gyro_noise, gyro_bias=NEXUS.gyro_bias)
    counts_4x = SensorSpec(encoder_cpr=NEXUS.encoder_cpr, encoder_decoding=4)
    counts_1x = SensorSpec(encoder_cpr=NEXUS.encoder_cpr)
    delay = SensorSpec(delay_samples=1)
    kalman = {"estimator": "kalman"}
    return {
        "exact state": SensingRow(SensorSpec(), "exact state"),
        "one-sample delay": SensingRow(delay, "one-sample delay"),
        "768 counts, 4x": SensingRow(counts_4x, "exact state"),
        "768 counts, 1x": SensingRow(counts_1x, "exact state"),
        "gyro 0.05 deg/s rms + 0.2 deg/s bias": SensingRow(gyro, "exact state"),
        "768 counts, 4x, kalman": SensingRow(replace(counts_4x, **kalman), "exact state"),
        "768 counts, 1x, kalman": SensingRow(replace(counts_1x, **kalman), "exact state"),
        "nexus": SensingRow(NEXUS, "one-sample delay"),
        "nexus, kalman": SensingRow(replace(NEXUS, **kalman), "one-sample delay"),
        "nexus, odometry": SensingRow(replace(NEXUS, pose="odometry"), "one-sample delay"),
        "one-sample delay, observer": SensingRow(delay, "one-sample delay, observer", "dob"),
        "768 counts, 1x, delay, observer": SensingRow(
            replace(counts_1x, delay_samples=1), "one-sample delay, observer", "dob"),
        "gyro, delay, observer": SensingRow(replace(gyro, delay_samples=1),
                                            "one-sample delay, observer", "dob"),
        "nexus, observer": SensingRow(NEXUS, "one-sample delay, observer", "dob"),
        "nexus, kalman-disturbance": SensingRow(replace(NEXUS, estimator="kalman-disturbance"),
                                                "one-sample delay, observer"),
    }


LAYERS = _layers()
PLANAR = "planar"
# The rows of each plant. The planar plant's wheels neither slip nor ripple: it runs each
# realism layer alone and together, without the disturbance observer. The multibody
# plant runs the Nexus preset against the delay alone, with and without the observer
# that the explicit rollers' detent calls for, the observer with each of the preset's
# layers alone, and the Kalman filter that estimates the disturbance in its place.
PLANAR_ROWS = ("exact state", "one-sample delay", "768 counts, 4x", "768 counts, 1x",
               "gyro 0.05 deg/s rms + 0.2 deg/s bias", "768 counts, 4x, kalman",
               "768 counts, 1x, kalman", "nexus", "nexus, kalman", "nexus, odometry")
MULTIBODY_ROWS = ("one-sample delay", "nexus", "nexus, kalman", "one-sample delay, observer",
                  "768 counts, 1x, delay, observer", "gyro, delay, observer",
                  "nexus, observer", "nexus, kalman-disturbance")
# The target on explicit rollers: with the observer and the Nexus preset, a band within.
ROLLER_OBSERVER_BAND = 1e-5


@dataclass(frozen=True)
class SensingSummary:
    """What the study keeps of a run: the tail band max |e_i| over the last 10% of it,
    e's settling into each of :data:`SETTLING_BANDS` [s] (``None``: never), the TV of
    tau_bar summed over its components, the peak wheel torque [N m], the odometry's
    largest position drift [m] and final heading drift [rad] (``None`` with the pose
    exact), the fraction of the tail's logged samples at which a wheel's count changed
    (``None`` without encoders: what count differences make the command chatter with)
    and the wall time [s]."""

    band: float
    settling: tuple
    tv: float
    peak_torque: float
    drift: float | None
    heading_drift: float | None
    count_changes: float | None
    wall_time: float

    @classmethod
    def of(cls, result) -> "SensingSummary":
        sensors = result.config.sensors
        tail = steady_tail(len(result.t))
        drift = (OdometryDrift.of(result.eta, result.extra["measurement"][:, :3])
                 if sensors.pose == "odometry" else None)
        counts = result.extra["measurement"][tail, 6:] if sensors.has_encoders else None
        return cls(band=float(np.abs(result.e[tail]).max()),
                   settling=tuple(settling_time(result.t, result.e, band)
                                  for band in SETTLING_BANDS),
                   tv=float(sum(result.metrics.tv_tau_bar)),
                   peak_torque=float(result.metrics.max_abs_wheel_torque),
                   drift=None if drift is None else drift.max_position,
                   heading_drift=None if drift is None else drift.final_heading,
                   count_changes=None if counts is None else float(
                       np.any(np.diff(counts, axis=0) != 0.0, axis=1).mean()),
                   wall_time=result.wall_time)


@dataclass(frozen=True)
class SensingRun:
    """A task: one run in the Drake diagram, summarised."""

    config: SimulationConfig

    def run(self) -> SensingSummary:
        return SensingSummary.of(simulate(self.config))

    def encode_result(self, summary: SensingSummary) -> dict:
        return {**asdict(summary), "settling": list(summary.settling)}

    def decode_result(self, data) -> SensingSummary:
        """The summary of ``data``, else ``ValueError``."""
        names = list(SensingSummary.__dataclass_fields__)
        if not isinstance(data, dict) or sorted(data) != sorted(names):
            raise ValueError("a sensing summary has the wrong keys")
        for key, value in data.items():
            require_plain_numbers(key, value)
        return SensingSummary(**{**data, "settling": tuple(data["settling"])})


@register("sensing", help="finite time with encoders, gyro, delay and a Kalman filter",
          order=95, title="Finite time with real sensors")
@dataclass(frozen=True)
class SensingStudy(Study):
    """Every row of :data:`PLANAR_ROWS` on ``case`` on the planar plant, ``duration``
    seconds long (``None``: the case's), and every row of :data:`MULTIBODY_ROWS` on the
    multibody plant's roller-carrier wheel and on wheels of N explicit rollers for each
    of ``roller_counts``, ``multibody_duration`` seconds long; each for each law of
    ``laws``. The rows with gyro noise run over ``seeds`` seeds (0 .. seeds - 1) on the
    planar plant and ``multibody_seeds`` on the multibody plant (0: no multibody run),
    the others once (they are deterministic)."""

    laws: tuple[str, ...] = DISCRETIZATIONS
    seeds: int = 10
    case: str = "case1"
    duration: float | None = None
    roller_counts: tuple[int, ...] = (12,)
    multibody_seeds: int = 3
    multibody_duration: float = 15.0

    long_running = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "laws", tuple(self.laws))
        if not self.laws:
            raise ValueError("laws must not be empty")
        for law in self.laws:
            require_choice("laws", law, DISCRETIZATIONS)
        object.__setattr__(self, "seeds", require_whole("seeds", self.seeds, 1, MAX_SEEDS))
        case_config(self.case)   # a known case, or ValueError
        if self.duration is not None:
            object.__setattr__(self, "duration", require_positive("duration", self.duration))
        object.__setattr__(self, "roller_counts", require_roller_counts(self.roller_counts))
        object.__setattr__(self, "multibody_seeds", require_whole(
            "multibody_seeds", self.multibody_seeds, 0, MAX_SEEDS))
        require_positive("multibody_duration", self.multibody_duration)

    @property
    def run_duration(self) -> float:
        return self.duration or CASES[self.case].duration

    @property
    def plants(self) -> dict[str, object]:
        """The plant spec of each plant's label: the planar plant (the case's), then,
        with multibody seeds, the roller-carrier wheel and each explicit-roller wheel."""
        plants = {PLANAR: CASES[self.case].plant}
        if self.multibody_seeds:
            wheels = roller_wheels(self.roller_counts, DEFAULT_CONTACT_APPROXIMATION)
            plants.update((wheel_label(self.roller_counts, index), wheel)
                          for index, wheel in enumerate(wheels))
        return plants

    def layout(self, plant: str) -> tuple[tuple[str, ...], int, float]:
        """What the plant labelled ``plant`` runs: its rows, the seeds of its rows with
        gyro noise and each run's duration [s]."""
        if plant == PLANAR:
            return PLANAR_ROWS, self.seeds, self.run_duration
        return MULTIBODY_ROWS, self.multibody_seeds, self.multibody_duration

    def cells(self) -> list[tuple[str, str, str, int]]:
        """(plant, law, row, seed) of every run."""
        cells = []
        for plant in self.plants:
            rows, seeds, _ = self.layout(plant)
            cells += [(plant, law, row, seed) for law in self.laws for row in rows
                      for seed in range(seeds if LAYERS[row].sensors.gyro_noise else 1)]
        return cells

    def tasks(self) -> list[SensingRun]:
        plants = self.plants
        return [SensingRun(case_config(
            self.case, plant=plants[plant], duration=self.layout(plant)[2],
            controller=FiniteTimeBackstepping(discretization=law,
                                              observer=LAYERS[row].observer),
            sensors=LAYERS[row].sensors, noise_seed=seed))
            for plant, law, row, seed in self.cells()]

    def assemble(self, summaries: list[SensingSummary]) -> SensingTable:
        runs: dict[tuple[str, str, str], list[SensingSummary]] = {}
        for (plant, law, row, _), summary in zip(self.cells(), summaries):
            runs.setdefault((plant, law, row), []).append(summary)
        return SensingTable(self, runs)

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--seeds", type=int, default=cls.seeds, metavar="N",
                            help=f"seeds of the planar rows with gyro noise, in [1, "
                                 f"{MAX_SEEDS}] (default %(default)s)")
        parser.add_argument("--multibody-seeds", type=int, default=cls.multibody_seeds,
                            metavar="N", help="seeds of the multibody rows with gyro noise, "
                            f"in [0, {MAX_SEEDS}]; 0 runs the planar plant only (default "
                            "%(default)s)")
        parser.add_argument("--rollers", type=int, nargs="*", default=cls.roller_counts,
                            metavar="N", help="rollers per wheel of the explicit-roller "
                            "wheels; the carrier wheel always runs too (default "
                            f"{listed(cls.roller_counts)})")
        parser.add_argument("--laws", nargs="+", choices=DISCRETIZATIONS,
                            default=list(cls.laws), help="the laws (default: both)")
        parser.add_argument("--duration", type=float, help="simulated time of every planar "
                            "run [s], > 0 (default: the case's)")
        parser.add_argument("--multibody-duration", type=float,
                            default=cls.multibody_duration, help="simulated time of every "
                            "multibody run [s], > 0 (default %(default)s)")

    @classmethod
    def from_arguments(cls, args) -> SensingStudy:
        return cls(laws=tuple(args.laws), seeds=args.seeds, duration=args.duration,
                   roller_counts=tuple(args.rollers), multibody_seeds=args.multibody_seeds,
                   multibody_duration=args.multibody_duration)


@dataclass
class SensingTable(StudyResult):
    """The summaries of each (plant, law, row), one per seed (one for a row without
    noise)."""

    study: SensingStudy
    runs: dict

    def values(self, law: str, row: str, name: str, plant: str = PLANAR) -> np.ndarray:
        """The field ``name`` of the runs of (plant, law, row), by seed; NaN for
        ``None``."""
        def number(value):
            return np.nan if value is None else value
        return np.array([[number(v) for v in value] if isinstance(value, tuple)
                         else number(value)
                         for value in (getattr(summary, name)
                                       for summary in self.runs[plant, law, row])],
                        dtype=float)

    @property
    def roller_wheels(self) -> list[str]:
        """The labels of the explicit-roller wheels that ran."""
        return [label for label, plant in self.study.plants.items()
                if getattr(plant, "wheels", None) == "rollers"]

    def findings(self) -> list[Finding]:
        return [nexus_needs_an_estimator(self), kalman_gives_the_exact_state_back(self),
                odometry_heading_drifts_with_the_bias(self),
                *(rollers_with_the_observer(self, wheel) for wheel in self.roller_wheels)]

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        study = self.study
        lines = [f"## {study.title}", "",
                 f"{CASES[study.case].title}, alpha = 0.75, sampled every 0.01 s, the pose "
                 "exact unless the row says odometry; on the planar plant (the Drake "
                 f"diagram), {study.run_duration:g} s, and on the multibody plant's wheels "
                 f"(its default contact), {study.multibody_duration:g} s. Band: max |e_i| "
                 "over the last 10% of the run; settling of e into 1e-3, 1e-4, 1e-6 [s] "
                 "(\"-\": never); TV of tau_bar summed over its components; peak wheel "
                 "torque; the odometry's largest position drift. A row with gyro noise "
                 f"gives the median over {study.seeds} seeds on the planar plant and "
                 f"{study.multibody_seeds} on the multibody plant and, in brackets, their "
                 "range. Without an estimator the velocity is the count differences over "
                 "one sample and omega the gyro's; kalman is the wheels' Kalman filter "
                 "driven by the command sent, which predicts over the delay; "
                 "kalman-disturbance adds the disturbance to its states, in place of the "
                 "observer; observer is the disturbance observer, its estimate cancelled "
                 "by the law. Produced by `python run.py study sensing`.", ""]
        rows = []
        for plant, law, row in self.runs:
            settling = [self.values(law, row, "settling", plant)[:, i]
                        for i in range(len(SETTLING_BANDS))]
            rows.append([plant, law, row, self._spread(plant, law, row, "band", "{:.1e}"),
                         " / ".join(format_number(np.median(times), 3)
                                    for times in settling),
                         self._spread(plant, law, row, "tv", "{:.0f}"),
                         self._spread(plant, law, row, "peak_torque", "{:.2f}"),
                         self._spread(plant, law, row, "drift", "{:.1e}")])
        lines += markdown_table(["plant", "law", "sensing", "band",
                                 "settling 1e-3 / 1e-4 / 1e-6 [s]", "TV",
                                 "peak torque [N m]", "odometry drift [m]"], rows)
        lines += [""] + finding_lines(self.findings()) + [""]
        return lines

    def _spread(self, plant: str, law: str, row: str, name: str, form: str) -> str:
        values = self.values(law, row, name, plant)
        if np.all(np.isnan(values)):
            return "-"
        text = form.format(np.median(values))
        if len(values) > 1:
            text += f" [{form.format(values.min())}, {form.format(values.max())}]"
        return text

    def record(self) -> dict:
        study = self.study
        return {"case": study.case, "laws": list(study.laws), "seeds": study.seeds,
                "multibody_seeds": study.multibody_seeds,
                "plants": {plant: list(study.layout(plant)[0]) for plant in study.plants},
                "settling_bands": list(SETTLING_BANDS),
                "rows": {row: {**asdict(layer.sensors), "observer": layer.observer}
                         for row, layer in LAYERS.items()},
                "runs": {f"{plant}, {law}, {row}": [asdict(summary) for summary in summaries]
                         for (plant, law, row), summaries in self.runs.items()}}


# --------------------------------------------------------------------------- findings


def nexus_needs_an_estimator(table: SensingTable) -> Finding:
    parts, holds = [], True
    for law in table.study.laws:
        band = table.values(law, "nexus", "band")
        ratio = table.values(law, "nexus", "tv") / table.values(law, "exact state", "tv")
        holds &= bool(np.all((band >= NEXUS_BAND[0]) & (band <= NEXUS_BAND[1]))
                      and np.all(ratio > NEXUS_TV_FACTOR))
        changes = table.values(law, "nexus", "count_changes")
        counts_alone = table.values(law, "768 counts, 1x", "count_changes")[0]
        parts.append(f"{law}: band {band.min():.1e} to {band.max():.1e}, TV "
                     f"{ratio.min():.1f} to {ratio.max():.1f} times the exact state's; a "
                     f"count changed at {changes.min():.0%} to {changes.max():.0%} of the "
                     f"tail's samples, against {counts_alone:.0%} with the counts alone")
    return Finding(f"With the nexus sensors and count differences, every run ends in a band "
                   f"in [{NEXUS_BAND[0]:g}, {NEXUS_BAND[1]:g}] with a TV more than "
                   f"{NEXUS_TV_FACTOR:g} times the exact state's, for each law", holds,
                   "; ".join(parts) + ".", headline=True)


def kalman_gives_the_exact_state_back(table: SensingTable) -> Finding:
    parts, holds = [], True
    for law in table.study.laws:
        for row in ("768 counts, 1x, kalman", "nexus, kalman"):
            reference = LAYERS[row].reference
            band = table.values(law, row, "band")
            exact_band = table.values(law, reference, "band")
            ratio = table.values(law, row, "tv") / table.values(law, reference, "tv")
            band_ok = np.all((band <= KALMAN_BAND_FACTOR * exact_band)
                             | (band < ROUNDING_BAND))
            holds &= bool(band_ok and np.all(ratio <= KALMAN_TV_FACTOR))
            parts.append(f"{law}, {row}: band {np.max(band):.1e} against {reference}'s "
                         f"{exact_band[0]:.1e}, TV {ratio.max():.2f} times its")
    return Finding(f"With the wheels' Kalman filter, the band is within "
                   f"{KALMAN_BAND_FACTOR:g} times that of the exact state with the same "
                   f"delay (or below {ROUNDING_BAND:g}) and the TV within "
                   f"{KALMAN_TV_FACTOR:g} times its, for each law", holds,
                   "; ".join(parts) + ".", headline=True)


def odometry_heading_drifts_with_the_bias(table: SensingTable) -> Finding:
    duration = table.study.run_duration
    expected = NEXUS.gyro_bias * duration
    drifts = np.concatenate([table.values(law, "nexus, odometry", "heading_drift")
                             for law in table.study.laws])
    positions = [np.median(table.values(law, "nexus, odometry", "drift"))
                 for law in table.study.laws]
    error = np.abs(drifts / expected - 1.0)
    return Finding(f"Dead reckoning with the nexus gyro drifts in heading by its bias "
                   f"times the run's length, within {ODOMETRY_HEADING_TOLERANCE:.0%}",
                   bool(np.all(error <= ODOMETRY_HEADING_TOLERANCE)),
                   f"Final heading drift {drifts.min():.4f} to {drifts.max():.4f} rad "
                   f"against {expected:.4f} rad; largest position drift "
                   + ", ".join(f"{law} {drift:.2e} m" for law, drift
                               in zip(table.study.laws, positions)) + " (median).")


# The observer's rows on explicit rollers with each of the Nexus preset's layers alone
# (each with its delay): those whose band exceeds the target limit the preset's.
ROLLER_LAYER_ROWS = ("one-sample delay, observer", "768 counts, 1x, delay, observer",
                     "gyro, delay, observer")


def rollers_with_the_observer(table: SensingTable, wheel: str) -> Finding:
    """The target on the explicit-roller wheel ``wheel``, and what limits it: each
    layer's band alone beside the preset's, and the disturbance-estimating filter's,
    beside one count's length at the rim, q r."""
    count_at_rim = NEXUS.count_quantum * RobotParameters().wheel_radius
    parts, holds = [], True
    for law in table.study.laws:
        band = table.values(law, "nexus, observer", "band", wheel)
        holds &= bool(np.all(band <= ROLLER_OBSERVER_BAND))
        alone = {row: np.max(table.values(law, row, "band", wheel))
                 for row in ROLLER_LAYER_ROWS}
        beyond = [row for row, value in alone.items() if value > ROLLER_OBSERVER_BAND]
        filtered = np.max(table.values(law, "nexus, kalman-disturbance", "band", wheel))
        parts.append(f"{law}: band up to {band.max():.1e}; alone, "
                     + ", ".join(f"{row} {value:.1e}" for row, value in alone.items())
                     + f" (beyond the target: {', '.join(beyond) or 'none'}); the "
                     f"kalman-disturbance filter in the observer's place {filtered:.1e}")
    return Finding(f"On {wheel} with the disturbance observer and the nexus sensors, every "
                   f"run ends in a band of at most {ROLLER_OBSERVER_BAND:g}, for each law",
                   holds, "; ".join(parts) + f". One count at the rim is q r = "
                   f"{count_at_rim:.1e} m.", headline=True)
