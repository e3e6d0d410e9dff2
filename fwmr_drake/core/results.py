"""The typed results of one closed-loop run (pure numpy).

:func:`fwmr_drake.drake.diagrams.simulate` (the Drake diagram) and
:func:`fwmr_drake.batch.simulator.simulate_batch` (the numpy batch) both return a :class:`Result`;
:class:`RunRecord` is what a run leaves in ``metrics.json``, typed until it is written.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from fwmr_drake.core.bounds import lyapunov
from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.control_law import tracking_errors
from fwmr_drake.core.hump_metrics import Case3Analysis, HumpMetrics, analyse_hump_run
from fwmr_drake.core.metrics import (ComputeTime, SlipMetrics, TrackingMetrics,
                                     slip_metrics, tracking_metrics)


def initial_state(config: SimulationConfig) -> tuple[np.ndarray, np.ndarray]:
    """eta(0) = eta_d(0) + e(0) and nu(0) = z2(0) + Psi(0)."""
    eta_d, eta_d_dot, _ = config.trajectory.evaluate(0.0)
    eta = eta_d + np.array(config.initial_error)
    _, _, psi = tracking_errors(eta, np.zeros(3), eta_d, eta_d_dot, config.gains)
    return eta, np.array(config.initial_z2) + psi


@dataclass
class Result:
    """The time series and metrics of one run, sampled at the control period.

    ``e`` and ``z2`` are the law's errors at the logged (true) states; ``tau_bar`` and
    ``wheel_torque_command`` are what the controller computes at each sample: the law
    at the measured states (the true ones without velocity noise), less the
    disturbance estimate when the observer runs. ``wheel_torque`` is what the motors
    applied, logged at the same times (so under a zero-order hold it is the command
    held since the previous sample). ``extra`` holds further logged outputs at the same
    times, as (N, n) arrays: the plant's
    (:attr:`fwmr_drake.drake.systems.plant.PlantPorts.extra_outputs`), ``d_hat`` (the
    observer's estimate) and ``measured_state`` (with velocity noise). ``slip``
    summarizes ``extra["slip_velocity"]`` (the multibody robot's wheel slip), or is
    ``None`` for a plant without one. ``compute_times`` holds the wall time [s] of each
    evaluation of the controller's law (in the batch, of each batched evaluation over
    the batch's size), and ``compute`` their median and 99th percentile.
    """

    config: SimulationConfig
    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    eta_d: np.ndarray
    e: np.ndarray
    z2: np.ndarray
    tau_bar: np.ndarray
    wheel_torque_command: np.ndarray
    wheel_torque: np.ndarray
    wall_time: float
    extra: dict = field(default_factory=dict)
    compute_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    metrics: TrackingMetrics = field(init=False)
    slip: SlipMetrics | None = field(init=False)
    compute: ComputeTime = field(init=False)

    def __post_init__(self) -> None:
        self.metrics = tracking_metrics(self.t, self.e, self.z2, self.tau_bar,
                                        self.wheel_torque, self.config.gains,
                                        v0=self.paper_v0)
        self.compute = ComputeTime.of(self.compute_times)
        slip = self.extra.get("slip_velocity")
        self.slip = None if slip is None else slip_metrics(self.t, slip)

    @property
    def paper_v0(self) -> float:
        """V0 = (|e(0)|^2 + |z2(0)|^2) / 2 with the paper's (explicit) z2 at the first
        sample, which sets the bound T (eq. ``time``) whatever the discretization: the
        implicit law's own z2 = nu - Psi_lambda differs from it."""
        eta_d, eta_d_dot, _ = self.config.trajectory.evaluate(self.t[0])
        e, z2, _ = tracking_errors(self.eta[0], self.nu[0], eta_d, eta_d_dot,
                                   self.config.gains)
        return float(lyapunov(e, z2))

    SERIES = ("eta", "nu", "eta_d", "e", "z2", "tau_bar", "wheel_torque_command",
              "wheel_torque")

    def to_data(self) -> dict:
        """Everything but the config (and the metrics, which follow from the rest) as
        plain data: numpy arrays, a float and a dict of arrays."""
        return {"t": self.t, **{name: getattr(self, name) for name in self.SERIES},
                "wall_time": self.wall_time, "extra": dict(self.extra),
                "compute_times": self.compute_times}

    @classmethod
    def from_data(cls, config: SimulationConfig, data: dict) -> "Result":
        """The inverse of :meth:`to_data`, checking its schema: the keys, and every
        series a finite float array of shape (N, n) with the N of ``t``.

        Raises:
            ValueError: naming the first entry that does not fit.
        """
        if not isinstance(data, dict) or set(data) != {"t", *cls.SERIES, "wall_time",
                                                       "extra", "compute_times"}:
            raise ValueError(f"a Result has the keys t, {', '.join(cls.SERIES)}, "
                             f"wall_time, extra and compute_times, got {sorted(data)!r}")
        t = data["t"]
        if not (isinstance(t, np.ndarray) and t.dtype == float and t.ndim == 1
                and np.all(np.isfinite(t))):
            raise ValueError("t must be a finite float array of shape (N,)")
        extra = data["extra"]
        if not isinstance(extra, dict):
            raise ValueError("extra must be a dict of arrays")
        for name, value in [*((n, data[n]) for n in cls.SERIES), *extra.items()]:
            if not (isinstance(value, np.ndarray) and value.dtype == float
                    and value.ndim == 2 and len(value) == len(t)):
                raise ValueError(f"{name} must be a float array of shape ({len(t)}, n)")
        wall_time = data["wall_time"]
        if not isinstance(wall_time, float) or not wall_time > 0.0:
            raise ValueError(f"wall_time must be a float > 0, got {wall_time!r}")
        compute_times = data["compute_times"]
        if not (isinstance(compute_times, np.ndarray) and compute_times.ndim == 1
                and np.all(compute_times >= 0.0)):
            raise ValueError("compute_times must be an array of shape (n,) of times >= 0")
        return cls(config=config, t=t, **{name: data[name] for name in cls.SERIES},
                   wall_time=wall_time, extra=extra, compute_times=compute_times)

    @property
    def real_time_factor(self) -> float:
        return self.config.duration / self.wall_time

    def timeseries(self) -> dict[str, np.ndarray]:
        """The columns of ``timeseries.csv``: name -> (N,) array."""
        columns = {"t": self.t}
        groups = {"eta": self.eta, "eta_d": self.eta_d, "e": self.e, "nu": self.nu,
                  "z2": self.z2, "tau_bar": self.tau_bar, "tau": self.wheel_torque,
                  **self.extra}
        for name, values in groups.items():
            for i in range(values.shape[1]):
                columns[f"{name}_{i + 1}"] = values[:, i]
        return columns


@dataclass(frozen=True)
class ObserverEstimate:
    """A run with the disturbance observer: its options (T_f resolved for the period)
    and its estimate d_hat's peak and final values."""

    observer_time: float
    observer_gate: float
    observer_limit: list
    peak_abs_d_hat: list
    final_d_hat: list

    @classmethod
    def of(cls, result: Result) -> "ObserverEstimate":
        config = result.config
        options, d_hat = config.controller.observer_options, result.extra["d_hat"]
        return cls(observer_time=options.filter_time(config.period),
                   observer_gate=options.gate_speed, observer_limit=list(options.limit),
                   peak_abs_d_hat=np.max(np.abs(d_hat), axis=0).tolist(),
                   final_d_hat=d_hat[-1].tolist())


@dataclass(frozen=True)
class RunRecord:
    """What a run leaves in ``metrics.json``, typed: its config, its metrics, for a
    multibody run its wheels' slip (:class:`~fwmr_drake.core.metrics.SlipMetrics`) and, for a
    run over a hump, the hump's (:class:`~fwmr_drake.core.hump_metrics.HumpMetrics`)."""

    config: SimulationConfig
    metrics: TrackingMetrics
    slip: SlipMetrics | None
    hump: HumpMetrics | None
    wall_time: float
    observer: ObserverEstimate | None = None
    compute: ComputeTime = ComputeTime(None, None)

    @classmethod
    def of(cls, result: Result, hump_analysis: Case3Analysis | None = None) -> "RunRecord":
        """The record of ``result``; a run over a hump is analysed here unless its
        ``hump_analysis`` is given."""
        hump = None
        if over_a_hump(result.config):
            hump = (hump_analysis or analyse_hump_run(result)).metrics
        observer = ObserverEstimate.of(result) if result.config.has_observer else None
        return cls(result.config, result.metrics, result.slip, hump, result.wall_time,
                   observer, result.compute)

    @property
    def real_time_factor(self) -> float:
        return self.config.duration / self.wall_time

    def metrics_json(self) -> dict:
        """The fields of ``metrics.json`` by its keys, with their typed values (the JSON
        encoder, :func:`fwmr_drake.app.outputs.json_ready`, turns them into JSON)."""
        config = self.config
        record = {
            "case": config.case,
            "alpha": config.gains.alpha,
            "k_eta": [list(row) for row in config.gains.k_eta],
            "k_z": [list(row) for row in config.gains.k_z],
            "period": config.period,
            "controller": config.controller.name,
            **config.controller.metrics_fields(config.period),
            "motor": config.motor,
            "plant": config.plant.name,
            "duration": config.duration,
            "initial_error": list(config.initial_error),
            "initial_z2": list(config.initial_z2),
            "velocity_noise": config.velocity_noise,
            "noise_seed": config.noise_seed,
            **(asdict(self.observer) if self.observer is not None else {}),
            **asdict(self.metrics),
            **(asdict(self.slip) if self.slip is not None else {}),
            "wall_time": self.wall_time,
            "real_time_factor": self.real_time_factor,
            **asdict(self.compute),
        }
        if hasattr(config.plant, "contact_approximation"):   # the multibody plant
            record["contact_approximation"] = config.plant.contact_approximation
            record["plant_step"] = config.plant.time_step
        if self.hump is not None:
            record["hump"] = asdict(config.plant.hump)
            record.update(asdict(self.hump))
        return record


def over_a_hump(config: SimulationConfig) -> bool:
    """Whether the run's plant has a hump on its ground."""
    return getattr(config.plant, "hump", None) is not None
