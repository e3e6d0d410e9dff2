"""Finite time with real sensors: each realism layer of the sensing stage alone and all
together (the Nexus preset), with and without the wheels' Kalman filter, for the
explicit and the implicit law, on the planar plant in the Drake diagram (the batch
simulator models ideal sensors only).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import FiniteTimeBackstepping, SimulationConfig
from fwmr_drake.core.control_law import DISCRETIZATIONS
from fwmr_drake.core.metrics import settling_time, steady_tail
from fwmr_drake.core.sensors import SENSOR_PRESETS, OdometryDrift, SensorSpec
from fwmr_drake.core.validation import (require_choice, require_plain_numbers,
                                        require_positive, require_whole)
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.studies.base import (Finding, Study, StudyResult, finding_lines,
                                     format_number, register)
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


def _layers() -> dict[str, tuple[SensorSpec, str]]:
    """The sensing of each row by its label, and the row (of the same delay) without
    the realism the row's estimator is to undo: its reference for the Kalman targets."""
    gyro = SensorSpec(gyro_noise=NEXUS.gyro_noise, gyro_bias=NEXUS.gyro_bias)
    counts_4x = SensorSpec(encoder_cpr=NEXUS.encoder_cpr, encoder_decoding=4)
    counts_1x = SensorSpec(encoder_cpr=NEXUS.encoder_cpr)
    kalman = {"estimator": "kalman"}
    return {
        "exact state": (SensorSpec(), "exact state"),
        "one-sample delay": (SensorSpec(delay_samples=1), "one-sample delay"),
        "768 counts, 4x": (counts_4x, "exact state"),
        "768 counts, 1x": (counts_1x, "exact state"),
        "gyro 0.05 deg/s rms + 0.2 deg/s bias": (gyro, "exact state"),
        "768 counts, 4x, kalman": (replace(counts_4x, **kalman), "exact state"),
        "768 counts, 1x, kalman": (replace(counts_1x, **kalman), "exact state"),
        "nexus": (NEXUS, "one-sample delay"),
        "nexus, kalman": (replace(NEXUS, **kalman), "one-sample delay"),
        "nexus, odometry": (replace(NEXUS, pose="odometry"), "one-sample delay"),
    }


LAYERS = _layers()


@dataclass(frozen=True)
class SensingSummary:
    """What the study keeps of a run: the tail band max |e_i| over the last 10% of it,
    e's settling into each of :data:`SETTLING_BANDS` [s] (``None``: never), the TV of
    tau_bar summed over its components, the peak wheel torque [N m], the odometry's
    largest position drift [m] (``None`` with the pose exact) and the wall time [s]."""

    band: float
    settling: tuple
    tv: float
    peak_torque: float
    drift: float | None
    heading_drift: float | None
    wall_time: float

    @classmethod
    def of(cls, result) -> "SensingSummary":
        drift = (OdometryDrift.of(result.eta, result.extra["measurement"][:, :3])
                 if result.config.sensors.pose == "odometry" else None)
        return cls(band=float(np.abs(result.e[steady_tail(len(result.t))]).max()),
                   settling=tuple(settling_time(result.t, result.e, band)
                                  for band in SETTLING_BANDS),
                   tv=float(sum(result.metrics.tv_tau_bar)),
                   peak_torque=float(result.metrics.max_abs_wheel_torque),
                   drift=None if drift is None else drift.max_position,
                   heading_drift=None if drift is None else drift.final_heading,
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
    """Every row of :data:`LAYERS` for each law of ``laws``, on ``case`` (the planar
    plant), the rows with gyro noise over ``seeds`` seeds (0 .. seeds - 1), the others
    once (they are deterministic), each ``duration`` seconds long (``None``: the case's)."""

    laws: tuple[str, ...] = DISCRETIZATIONS
    seeds: int = 10
    case: str = "case1"
    duration: float | None = None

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

    @property
    def run_duration(self) -> float:
        return self.duration or CASES[self.case].duration

    def cells(self) -> list[tuple[str, str, int]]:
        """(law, row, seed) of every run."""
        return [(law, row, seed) for law in self.laws for row, (spec, _) in LAYERS.items()
                for seed in range(self.seeds if spec.gyro_noise else 1)]

    def tasks(self) -> list[SensingRun]:
        return [SensingRun(case_config(self.case, duration=self.run_duration).with_changes(
            controller=FiniteTimeBackstepping(discretization=law), sensors=LAYERS[row][0],
            noise_seed=seed))
            for law, row, seed in self.cells()]

    def assemble(self, summaries: list[SensingSummary]) -> SensingTable:
        runs: dict[tuple[str, str], list[SensingSummary]] = {}
        for (law, row, _), summary in zip(self.cells(), summaries):
            runs.setdefault((law, row), []).append(summary)
        return SensingTable(self, runs)

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--seeds", type=int, default=cls.seeds, metavar="N",
                            help=f"seeds of the rows with gyro noise, in [1, {MAX_SEEDS}] "
                                 "(default %(default)s)")
        parser.add_argument("--laws", nargs="+", choices=DISCRETIZATIONS,
                            default=list(cls.laws), help="the laws (default: both)")
        parser.add_argument("--duration", type=float, help="simulated time of every run "
                            "[s], > 0 (default: the case's)")

    @classmethod
    def from_arguments(cls, args) -> SensingStudy:
        return cls(laws=tuple(args.laws), seeds=args.seeds, duration=args.duration)


@dataclass
class SensingTable(StudyResult):
    """The summaries of each (law, row), one per seed (one for a row without noise)."""

    study: SensingStudy
    runs: dict

    def values(self, law: str, row: str, name: str) -> np.ndarray:
        """The field ``name`` of the runs of (law, row), by seed; NaN for ``None``."""
        def number(value):
            return np.nan if value is None else value
        return np.array([[number(v) for v in value] if isinstance(value, tuple)
                         else number(value)
                         for value in (getattr(summary, name)
                                       for summary in self.runs[law, row])], dtype=float)

    def findings(self) -> list[Finding]:
        return [nexus_needs_an_estimator(self), kalman_gives_the_exact_state_back(self),
                odometry_heading_drifts_with_the_bias(self)]

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        study = self.study
        lines = [f"## {study.title}", "",
                 f"{CASES[study.case].title} on the planar plant (the Drake diagram), "
                 f"{study.run_duration:g} s, alpha = 0.75, sampled every 0.01 s, the pose "
                 "exact unless the row says odometry. Band: max |e_i| over the last 10% "
                 "of the run; settling of e into 1e-3, 1e-4, 1e-6 [s] (\"-\": never); TV "
                 "of tau_bar summed over its components; peak wheel torque; the "
                 "odometry's largest position drift. A "
                 f"row with gyro noise gives the median over {study.seeds} seeds and, in "
                 "brackets, their range. Without an estimator the velocity is the count "
                 "differences over one sample; kalman is the wheels' Kalman filter driven "
                 "by the command sent, which predicts over the delay. Produced by "
                 "`python run.py study sensing`.", ""]
        rows = []
        for law in study.laws:
            for row in LAYERS:
                if (law, row) not in self.runs:
                    continue
                settling = [self.values(law, row, "settling")[:, i]
                            for i in range(len(SETTLING_BANDS))]
                rows.append([law, row, self._spread(law, row, "band", "{:.1e}"),
                             " / ".join(format_number(np.median(times), 3)
                                        for times in settling),
                             self._spread(law, row, "tv", "{:.0f}"),
                             self._spread(law, row, "peak_torque", "{:.2f}"),
                             self._spread(law, row, "drift", "{:.1e}")])
        lines += markdown_table(["law", "sensing", "band", "settling 1e-3 / 1e-4 / 1e-6 [s]",
                                 "TV", "peak torque [N m]", "odometry drift [m]"], rows)
        lines += [""] + finding_lines(self.findings()) + [""]
        return lines

    def _spread(self, law: str, row: str, name: str, form: str) -> str:
        values = self.values(law, row, name)
        if np.all(np.isnan(values)):
            return "-"
        text = form.format(np.median(values))
        if len(values) > 1:
            text += f" [{form.format(values.min())}, {form.format(values.max())}]"
        return text

    def record(self) -> dict:
        return {"case": self.study.case, "laws": list(self.study.laws),
                "seeds": self.study.seeds, "settling_bands": list(SETTLING_BANDS),
                "rows": {row: asdict(spec) for row, (spec, _) in LAYERS.items()},
                "runs": {f"{law}, {row}": [asdict(summary) for summary in summaries]
                         for (law, row), summaries in self.runs.items()}}


# --------------------------------------------------------------------------- findings


def nexus_needs_an_estimator(table: SensingTable) -> Finding:
    parts, holds = [], True
    for law in table.study.laws:
        band = table.values(law, "nexus", "band")
        ratio = table.values(law, "nexus", "tv") / table.values(law, "exact state", "tv")
        holds &= bool(np.all((band >= NEXUS_BAND[0]) & (band <= NEXUS_BAND[1]))
                      and np.all(ratio > NEXUS_TV_FACTOR))
        parts.append(f"{law}: band {band.min():.1e} to {band.max():.1e}, TV "
                     f"{ratio.min():.1f} to {ratio.max():.1f} times the exact state's")
    return Finding(f"With the nexus sensors and count differences, every run ends in a band "
                   f"in [{NEXUS_BAND[0]:g}, {NEXUS_BAND[1]:g}] with a TV more than "
                   f"{NEXUS_TV_FACTOR:g} times the exact state's, for each law", holds,
                   "; ".join(parts) + ".", headline=True)


def kalman_gives_the_exact_state_back(table: SensingTable) -> Finding:
    parts, holds = [], True
    for law in table.study.laws:
        for row in ("768 counts, 1x, kalman", "nexus, kalman"):
            reference = LAYERS[row][1]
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
