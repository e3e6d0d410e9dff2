"""What the controller measures, as data and math (pure numpy and scipy, no Drake): the
sensing spec, its presets, and the sensors' and estimators' equations.

Sampled at the control period h, at t_k = k h:

* wheel encoders of ``encoder_cpr`` counts per wheel revolution, decoded 1x, 2x or 4x,
  count c_k = floor(phi(t_k) / q) of the wheel angle phi, with the quantum
  q = 2 pi / (cpr decoding) [rad] (:func:`encoder_counts`);
* a gyro on the yaw rate averaged over the last sample, plus b_k + n_k: white noise
  n_k of density N [rad/s/sqrt(Hz)] (standard deviation N / sqrt(h) per sample), a
  bias b_k that starts at ``gyro_bias`` and walks with density ``gyro_bias_walk``
  [rad/s/sqrt(s)] (:func:`gyro_errors`), seeded;
* the pose, exact (motion capture) or dead-reckoned from the measured velocity
  (odometry: encoders for u and v, the gyro, if there is one, for omega);
* a delay of ``delay_samples`` samples between the measurement and the controller.

The velocity the controller reads comes from the encoders by ``estimator``:

* ``difference``: the count differences over one sample, (c_k - c_(k-1)) q / h per
  wheel, mapped to the body by J (what naive code does); the gyro, if fitted, gives
  omega;
* ``kalman``: a steady-state Kalman filter per wheel on (angle, speed), driven by the
  wheels' motion that the controller's model, nu' = f(nu) + B tau, predicts for the
  command tau it sent (:class:`WheelFilter`, :func:`model_wheel_motion`); the
  measurement is the count's cell [c q, (c + 1) q), whose innovation is the distance
  of the predicted angle to that cell (zero inside it), so a filter whose model
  predicts the wheel exactly stays on the model's prediction instead of following the
  quantisation. Its omega is the encoders' (J of the filtered wheel speeds): a gyro's
  bias would offset the loop by itself; a gyro then serves odometry's heading only;
* ``kalman-disturbance``: the same with a constant wheel acceleration per wheel as a
  third state, whose body image J b_hat is the disturbance estimate the law cancels
  (the ``d_hat`` of the disturbance observer). It replaces the disturbance observer
  (``observer="dob"`` does not combine with it): both estimate the same lumped
  acceleration, the observer by differencing the measured velocity, which passes the
  counts' quantisation into the estimate, the filter from the innovations of the angles.

With a model-based estimator and a delay, the estimate is predicted over the delay with
the commands sent since (:func:`predict_over_delay`). With no estimator named, the
encoders (if fitted) are read by ``difference``; without encoders the velocity is read
exactly (but for the gyro's omega).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from fwmr_drake.core.validation import (require_choice, require_finite, require_non_negative,
                                        require_whole, set_checked)

ENCODER_DECODINGS = (1, 2, 4)
POSE_SOURCES = ("exact", "odometry")
ESTIMATORS = ("difference", "kalman", "kalman-disturbance")
MODEL_BASED_ESTIMATORS = ("kalman", "kalman-disturbance")
MAX_ENCODER_CPR = 1_000_000
MAX_DELAY_SAMPLES = 100
# The wheel filter's process noise: the error of the model's wheel acceleration, white
# per sample [rad/s^2] (a few percent of the wheels' accelerations in the paper's cases),
# and the random walk of the disturbance variant's constant acceleration [rad/s^2/sqrt(s)].
ACCELERATION_NOISE = 0.5
DISTURBANCE_WALK = 0.5


@dataclass(frozen=True)
class SensorSpec:
    """What the controller and the observer measure (module docstring).

    Attributes:
        encoder_cpr: encoder counts per wheel revolution before decoding (768 on the
            Nexus: 12 counts behind a 64:1 gearbox), an integer in [1, 1e6]; ``None``:
            no encoders, the wheel speeds are read exactly.
        encoder_decoding: 1, 2 or 4 edges counted per count (1x, 2x, 4x decoding).
        gyro_noise: the gyro's white-noise density [rad/s/sqrt(Hz)], >= 0.
        gyro_bias: its constant bias [rad/s], finite.
        gyro_bias_walk: the density of its bias's random walk [rad/s/sqrt(s)], >= 0.
        pose: ``exact`` (motion capture) or ``odometry`` (dead reckoning).
        delay_samples: the measurement's delay in control samples, in [0, 100].
        estimator: ``difference``, ``kalman`` or ``kalman-disturbance`` (each needs
            encoders); ``None``: ``difference`` with encoders, the exact velocity
            without.
    """

    encoder_cpr: int | None = None
    encoder_decoding: int = 1
    gyro_noise: float = 0.0
    gyro_bias: float = 0.0
    gyro_bias_walk: float = 0.0
    pose: str = "exact"
    delay_samples: int = 0
    estimator: str | None = None

    def __post_init__(self) -> None:
        if self.encoder_cpr is not None:
            object.__setattr__(self, "encoder_cpr", require_whole(
                "encoder_cpr", self.encoder_cpr, 1, MAX_ENCODER_CPR))
        if self.encoder_decoding not in ENCODER_DECODINGS or isinstance(
                self.encoder_decoding, bool):
            raise ValueError(f"encoder_decoding must be one of 1, 2, 4, "
                             f"got {self.encoder_decoding!r}")
        object.__setattr__(self, "encoder_decoding", int(self.encoder_decoding))
        set_checked(self, require_non_negative, "gyro_noise", "gyro_bias_walk")
        set_checked(self, require_finite, "gyro_bias")
        require_choice("pose", self.pose, POSE_SOURCES)
        object.__setattr__(self, "delay_samples", require_whole(
            "delay_samples", self.delay_samples, 0, MAX_DELAY_SAMPLES))
        if self.estimator is not None:
            require_choice("estimator", self.estimator, ESTIMATORS)
        if not self.has_encoders:
            if self.estimator is not None:
                raise ValueError(f"estimator {self.estimator!r} needs encoders: give "
                                 "encoder_cpr")
            if self.pose == "odometry":
                raise ValueError("pose 'odometry' needs encoders: give encoder_cpr")

    @property
    def has_encoders(self) -> bool:
        return self.encoder_cpr is not None

    @property
    def has_gyro(self) -> bool:
        return bool(self.gyro_noise or self.gyro_bias or self.gyro_bias_walk)

    @property
    def is_ideal(self) -> bool:
        """Whether the controller reads the plant's exact state (today's loop)."""
        return self == SensorSpec()

    @property
    def count_quantum(self) -> float:
        """q = 2 pi / (cpr decoding), one count's wheel angle [rad]."""
        return 2.0 * math.pi / (self.encoder_cpr * self.encoder_decoding)

    @property
    def velocity_estimator(self) -> str | None:
        """The estimator that reads the encoders (``None``: no encoders)."""
        return (self.estimator or "difference") if self.has_encoders else None

    @property
    def is_model_based(self) -> bool:
        return self.velocity_estimator in MODEL_BASED_ESTIMATORS

    @property
    def name(self) -> str:
        """The preset's name if the spec is one, else ``custom``."""
        return next((name for name, spec in SENSOR_PRESETS.items() if spec == self),
                    "custom")


# The Nexus 4WD: 12-count encoders behind a 64:1 gearbox read 1x, an MPU-6050-class gyro
# (0.05 deg/s rms over a 100 Hz bandwidth, a 0.2 deg/s zero-rate offset), one sample of
# computation delay, the pose by motion capture (the paper's period, 0.01 s, is the
# config's own default).
SENSOR_PRESETS: dict[str, SensorSpec] = {
    "ideal": SensorSpec(),
    "nexus": SensorSpec(encoder_cpr=768, encoder_decoding=1,
                        gyro_noise=math.radians(0.05) / math.sqrt(100.0),
                        gyro_bias=math.radians(0.2), delay_samples=1),
}


def sensor_preset(name: str) -> SensorSpec:
    """The spec of :data:`SENSOR_PRESETS` called ``name``."""
    return SENSOR_PRESETS[require_choice("sensors", name, tuple(SENSOR_PRESETS))]


# --------------------------------------------------------------------------- sensors


def encoder_counts(angle, quantum: float) -> np.ndarray:
    """The counts floor(phi / q) of wheel angles ``phi`` [rad] (whole numbers, as floats)."""
    return np.floor(np.asarray(angle, dtype=float) / quantum)


def gyro_errors(spec: SensorSpec, period: float, samples: int, seed: int) -> np.ndarray:
    """The gyro's error b_k + n_k at samples k = 0 .. samples - 1 (shape ``(samples,)``):
    b_0 = ``gyro_bias``, b_(k+1) = b_k + W sqrt(h) w_k, n_k = N / sqrt(h) v_k, with w, v
    standard normal from a generator seeded by ``(seed, 1)`` (apart from the velocity
    noise's), drawn sample by sample, so a longer run extends a shorter one's errors."""
    draws = np.random.default_rng((seed, 1)).standard_normal((int(samples), 2))
    walk = spec.gyro_bias_walk * math.sqrt(period) * np.concatenate(
        ([0.0], np.cumsum(draws[:-1, 0])))
    return spec.gyro_bias + walk + spec.gyro_noise / math.sqrt(period) * draws[:, 1]


def odometry_step(eta, nu, period: float) -> np.ndarray:
    """Dead reckoning over one sample: eta + h Q(theta_mid)^T nu, with the heading at
    the sample's middle, theta_mid = theta + h omega / 2."""
    x, y, theta = eta
    u, v, omega = nu
    middle = theta + 0.5 * period * omega
    c, s = math.cos(middle), math.sin(middle)
    return np.array([x + period * (c * u - s * v), y + period * (s * u + c * v),
                     theta + period * omega])


# --------------------------------------------------------------------------- estimators


@dataclass(frozen=True)
class WheelFilter:
    """The steady-state Kalman filter of one wheel sampled every ``period`` h.

    The state is x = (phi, phi') or, with ``disturbance``, (phi, phi', b), b a constant
    acceleration; the known input is the model's motion over the sample
    (:func:`model_wheel_motion`), which for the filter's covariance is an acceleration
    a_k held over it::

        phi_(k+1)  = phi_k + h phi'_k + h^2 / 2 (a_k + b_k)
        phi'_(k+1) = phi'_k + h (a_k + b_k)
        b_(k+1)    = b_k + (random walk)

    The process noise is a white acceleration error of :data:`ACCELERATION_NOISE` per
    sample (and b's walk of :data:`DISTURBANCE_WALK`); the measurement is the angle with
    the count's uniform error, variance q^2 / 12. ``gain`` is the steady-state Kalman
    gain L from the discrete algebraic Riccati equation, applied to the innovation of
    :func:`cell_innovation`; ``covariance`` the steady-state posterior covariance.
    """

    period: float
    quantum: float
    disturbance: bool = False

    @property
    def size(self) -> int:
        return 3 if self.disturbance else 2

    @property
    def transition(self) -> np.ndarray:
        h = self.period
        full = np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
        return full[:self.size, :self.size]

    @property
    def input_map(self) -> np.ndarray:
        """How the known acceleration a_k enters: (h^2 / 2, h[, 0])."""
        h = self.period
        return np.array([h * h / 2, h, 0.0])[:self.size]

    @cached_property
    def _riccati(self) -> tuple[np.ndarray, np.ndarray]:
        g = self.input_map[:2]
        process = np.zeros((self.size, self.size))
        process[:2, :2] = ACCELERATION_NOISE**2 * np.outer(g, g)
        if self.disturbance:
            process[2, 2] = DISTURBANCE_WALK**2 * self.period
        measurement = np.eye(1, self.size)
        noise = np.array([[self.quantum**2 / 12.0]])
        prior = scipy.linalg.solve_discrete_are(self.transition.T, measurement.T, process,
                                                noise)
        gain = prior @ measurement.T / (measurement @ prior @ measurement.T + noise)
        return gain[:, 0], (np.eye(self.size) - np.outer(gain, measurement)) @ prior

    @property
    def gain(self) -> np.ndarray:
        return self._riccati[0]

    @property
    def covariance(self) -> np.ndarray:
        return self._riccati[1]


def cell_innovation(predicted_angle, counts, quantum: float) -> np.ndarray:
    """The signed distance from the predicted angles to the measured cells
    [c q, (c + 1) q): zero inside, the measurement's information being only that the
    angle lies in its cell."""
    low = np.asarray(counts, dtype=float) * quantum
    predicted = np.asarray(predicted_angle, dtype=float)
    return np.maximum(low - predicted, 0.0) - np.maximum(predicted - (low + quantum), 0.0)


def model_step(dynamics, state, wheel_torque, period: float) -> list[float]:
    """One RK3 step (:func:`fwmr_drake.core.integration.rk3_step`'s tableau) of the model
    eta' = Q^T nu, nu' = f(nu) + B tau under the held ``wheel_torque``, from ``state`` =
    (eta, nu), with the integral of nu over the step appended: 9 floats. (On Python
    floats: the estimators take two such steps a sample.)"""
    actuation = (dynamics.torque_map @ np.asarray(wheel_torque, dtype=float)).tolist()
    drift = dynamics.drift_components

    def rate(x):
        theta, u, v, omega = x[2:6]
        du, dv, domega = drift(u, v, omega)
        c, s = math.cos(theta), math.sin(theta)
        return (c * u - s * v, s * u + c * v, omega, actuation[0] + du,
                actuation[1] + dv, actuation[2] + domega, u, v, omega)

    h = period
    x = [*map(float, state), 0.0, 0.0, 0.0]
    k1 = rate(x)
    k2 = rate([a + 0.5 * h * b for a, b in zip(x, k1)])
    k3 = rate([a - h * b + 2 * h * c for a, b, c in zip(x, k1, k2)])
    return [a + h / 6 * b + 4 * h / 6 * c + h / 6 * d for a, b, c, d in zip(x, k1, k2, k3)]


def model_wheel_motion(dynamics, nu, wheel_torque, period: float):
    """What the model adds over one sample to wheels turning at J+ nu at its start,
    under the held ``wheel_torque``: ``(angle, speed)``, the wheel angles beyond
    h J+ nu and the change of the wheel speeds, J+ (integral of nu - h nu_0) and
    J+ (nu(h) - nu_0) (:func:`model_step`)."""
    nu = np.asarray(nu, dtype=float)
    moved = np.array(model_step(dynamics, [0.0, 0.0, 0.0, *nu.tolist()], wheel_torque,
                                period))
    return (dynamics.wheel_speeds(moved[6:] - period * nu),
            dynamics.wheel_speeds(moved[3:6] - nu))


def predict_over_delay(dynamics, state, commands, period: float) -> np.ndarray:
    """The state ``(eta, nu)`` carried over the delay: one :func:`model_step` per period
    under each wheel-torque command sent since the state was measured, oldest first."""
    for command in commands:
        state = model_step(dynamics, state, command, period)[:6]
    return np.asarray(state, dtype=float)


@dataclass(frozen=True)
class OdometryDrift:
    """How far the measured pose strayed from the true one over a run.

    Attributes:
        final_position: ||(x, y)_measured - (x, y)|| at the end [m].
        max_position: its largest value over the run [m].
        final_heading: |theta_measured - theta| at the end [rad].
    """

    final_position: float
    max_position: float
    final_heading: float

    @classmethod
    def of(cls, eta, measured_pose) -> "OdometryDrift":
        """The drift of the measured poses (N, 3) from the true ``eta`` (N, 3)."""
        error = np.asarray(measured_pose, dtype=float) - np.asarray(eta, dtype=float)
        position = np.linalg.norm(error[:, :2], axis=1)
        return cls(float(position[-1]), float(position.max()), float(abs(error[-1, 2])))
