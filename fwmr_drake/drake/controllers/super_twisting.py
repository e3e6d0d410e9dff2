"""Super-twisting sliding-mode tracking control, with its explicit and its implicit
discretization.

The sliding variable is the inertial-frame tracking error filtered by a first-order
surface, one component per coordinate of eta::

    e  = eta - eta_d                (yaw wrapped to (-pi, pi])
    e' = Q^T nu - eta_d'
    s  = e' + Lambda e              (Lambda = diag(sliding_gain) > 0)

On s = 0 the error decays as e' = -Lambda e. With the body acceleration nu' = f(nu) +
tau_bar + d, the derivative of eta' = Q^T nu is eta'' = (Q^T)' nu + Q^T nu', so the
commanded body acceleration::

    tau_bar = -f(nu) + Q (eta_d'' - Lambda e' - (Q^T)' nu + v)

reduces the sliding dynamics to one scalar integrator per component, s' = v + Delta,
where Delta (the disturbance Q^T d, the model's mismatch and the effect of holding
tau_bar over a sample) is what the super-twisting algorithm (STA) rejects::

    v  = -k1 |s|^(1/2) sgn(s) + w,     w' = -k2 sgn(s)

With |Delta'| <= L, Levant's gains k1 = 1.5 sqrt(L), k2 = 1.1 L
(:func:`levant_gains`) satisfy the usual sufficient condition k2 > L for finite-time
convergence of s and s' to zero. The wheel torques are tau = J^T M_q tau_bar, the
minimum-norm solution of B tau = tau_bar.

Sampled at period h, the algorithm is discretized in one of two ways
(:func:`explicit_step`, :func:`implicit_step`):

* explicit (forward Euler): v_k = -k1 |s_k|^(1/2) sgn(s_k) + w_k and
  w_(k+1) = w_k - h k2 sgn(s_k). It chatters: on the sliding variable's own dynamics the
  limit cycle has |s| = O(h^2) and |s'| = O(h).
* implicit (Brogliato, Polyakov and Efimov, IEEE TAC 2020): v_k and w_(k+1) are those of
  the implicit Euler step of the STA on the nominal prediction s_(k+1) = s_k + h v_k::

      s_(k+1) = s_k + h w_k - h k1 |s_(k+1)|^(1/2) sgn(s_(k+1)) - h^2 k2 xi,
      w_(k+1) = w_k - h k2 xi,   xi in Sgn(s_(k+1))  (the set-valued sign)

  whose unique solution is explicit: with z = s_k + h w_k, s_(k+1) = 0 and
  xi = z / (h^2 k2) when |z| <= h^2 k2, else s_(k+1) = sgn(z) r^2 with r the positive
  root of r^2 + h k1 r + h^2 k2 - |z| = 0 and xi = sgn(z). Then v_k = (s_(k+1) - s_k) / h.
  On the sliding variable's dynamics under a perturbation |Delta'| <= k2 this reaches
  s = s' = 0 exactly in finitely many steps and stays there: no discrete-time chattering.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fwmr_drake.core.components import Vector3
from fwmr_drake.core.config import ControllerSpec, SimulationConfig
from fwmr_drake.core.control_law import wrap_angle
from fwmr_drake.core.model import MecanumDynamics, RobotParameters, YawMatrix
from fwmr_drake.core.validation import require_choice, require_positive, require_vector
from fwmr_drake.drake.controllers.base import ControllerSystem
from fwmr_drake.drake.controllers.registry import register
from fwmr_drake.drake.systems.plant import PlanarState

DISCRETIZATIONS = ("explicit", "implicit")

#: Levant's choice of the STA's gains for a disturbance with |Delta'| <= L:
#: k1 = LEVANT_K1 sqrt(L), k2 = LEVANT_K2 L.
LEVANT_K1, LEVANT_K2 = 1.5, 1.1


def levant_gains(lipschitz_bound):
    """``(k1, k2)`` = (1.5 sqrt(L), 1.1 L), Levant's gains against a disturbance whose
    rate is bounded by L (arrays broadcast)."""
    bound = np.asarray(lipschitz_bound, dtype=float)
    return LEVANT_K1 * np.sqrt(bound), LEVANT_K2 * bound


def explicit_step(s, w, k1, k2, h):
    """The forward-Euler STA step: ``(v_k, w_(k+1))`` from the sliding variable ``s_k``
    and the integral state ``w_k`` (arrays broadcast)::

        v_k = -k1 |s_k|^(1/2) sgn(s_k) + w_k,   w_(k+1) = w_k - h k2 sgn(s_k)
    """
    sign = np.sign(s)
    return -k1 * np.sqrt(np.abs(s)) * sign + w, w - h * k2 * sign


def implicit_step(s, w, k1, k2, h):
    """The implicit-Euler STA step (module docstring): ``(v_k, w_(k+1), s_(k+1))``, with
    s_(k+1) the nominal prediction s_k + h v_k, exactly 0 when
    |s_k + h w_k| <= h^2 k2 (arrays broadcast)."""
    s, w = np.asarray(s, dtype=float), np.asarray(w, dtype=float)
    z = s + h * w
    size = np.abs(z)
    threshold = h * h * k2
    outside = size > threshold
    # r^2 + h k1 r - (|z| - h^2 k2) = 0, its positive root (in the stable form that
    # keeps its digits when h k1 dominates).
    excess = np.where(outside, size - threshold, 0.0)
    root = 2.0 * excess / (h * k1 + np.sqrt((h * k1) ** 2 + 4.0 * excess))
    s_next = np.where(outside, np.sign(z) * root * root, 0.0)
    xi = np.where(outside, np.sign(z), z / threshold)
    return (s_next - s) / h, w - h * k2 * xi, s_next


#: the sliding gain of the defaults [1/s]: the grid value of the ``tuning`` study
#: (:mod:`fwmr_drake.studies.tuning`) whose Case 1 settling time to 1e-3 is closest to the
#: finite-time law's
TUNED_SLIDING_GAIN = 4.0

STEPS = {"explicit": explicit_step, "implicit": lambda *args: implicit_step(*args)[:2]}


@dataclass(frozen=True)
class SuperTwisting(ControllerSpec):
    """The super-twisting sliding-mode controller's options.

    The default sliding gain, :data:`TUNED_SLIDING_GAIN` in each component, is the value
    of a one-parameter grid whose Case 1 settling time to 1e-3 best matches the
    finite-time law's (``python run.py study tuning`` reruns the procedure, and its
    finding checks the default). The disturbance-rate bound is not tuned: it is a
    robustness assumption, not a performance knob.

    Attributes:
        sliding_gain: Lambda, the surface's diagonal (x, y, theta) [1/s], each > 0.
        lipschitz_bound: L, the bound on the rate of the disturbance of s' in each
            component [m/s^3, m/s^3, rad/s^3], each > 0; the gains are Levant's
            (:func:`levant_gains`).
        discretization_scheme: ``explicit`` (forward Euler) or ``implicit``
            (Brogliato, Polyakov and Efimov).
    """

    name: ClassVar[str] = "super-twisting"

    sliding_gain: tuple[float, float, float] = (TUNED_SLIDING_GAIN,) * 3
    lipschitz_bound: tuple[float, float, float] = (4.0, 4.0, 4.0)
    discretization_scheme: str = "implicit"

    field_choices: ClassVar[dict[str, tuple[str, ...]]] = {
        "discretization_scheme": DISCRETIZATIONS}

    def __post_init__(self) -> None:
        for name in ("sliding_gain", "lipschitz_bound"):
            value = require_vector(name, getattr(self, name), 3)
            for component in value:
                require_positive(name, component)
            object.__setattr__(self, name, value)
        require_choice("discretization_scheme", self.discretization_scheme, DISCRETIZATIONS)

    def check(self, config: SimulationConfig) -> None:
        if not config.period > 0.0:
            raise ValueError(f"controller {self.name!r} needs a sampled controller "
                             "(period > 0), got period 0")

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """``(k1, k2)``, each of shape (3,)."""
        return levant_gains(self.lipschitz_bound)


def sliding_variable(eta, nu, eta_d, eta_d_dot, sliding_gain):
    """``(e, e', s)``: the pose error (yaw wrapped), its rate Q^T nu - eta_d' and the
    sliding variable s = e' + Lambda e, each of shape ``(..., 3)``."""
    eta, eta_d = np.asarray(eta, dtype=float), np.asarray(eta_d, dtype=float)
    e = eta - eta_d
    e[..., 2] = wrap_angle(e[..., 2])
    e_dot = (YawMatrix.rotation(eta[..., 2]).T @ Vector3.of(nu)).array() - eta_d_dot
    return e, e_dot, e_dot + np.asarray(sliding_gain) * e


def equivalent_acceleration(eta, nu, eta_d_ddot, e_dot, v, sliding_gain,
                            dynamics: MecanumDynamics) -> np.ndarray:
    """tau_bar = -f(nu) + Q (eta_d'' - Lambda e' - (Q^T)' nu + v), which makes
    s' = v (module docstring); shape (3,)."""
    nu = Vector3.of(nu)
    Q = YawMatrix.rotation(float(eta[2]))
    transposed_rate = Q.rate(nu[2]).T    # (Q^T)' = (Q')^T
    inertial = Vector3.of(np.asarray(eta_d_ddot) - np.asarray(sliding_gain) * e_dot + v)
    return (Q @ (inertial - transposed_rate @ nu) - dynamics.drift(nu)).array()


class SuperTwistingController(ControllerSystem):
    """The super-twisting tracking law (module docstring), sampled at ``period``.

    .. pydrake_system::

        name: SuperTwistingController
        input_ports:
        - state
        - eta_d
        - eta_d_dot
        - eta_d_ddot
        output_ports:
        - wheel_torque_command

    ``state`` is the plant's :class:`~fwmr_drake.drake.systems.plant.PlanarState`, the
    reference inputs eta_d and its two derivatives (3 each); ``wheel_torque_command``
    is tau = J^T M_q tau_bar [N m]. The command is a feedthrough of the inputs and of
    the discrete state w (the STA's integral term, 3), which a periodic update at the
    sampling instants t_k = k h advances to w_(k+1) by the chosen discretization; the
    loop holds the command over each period.

    Args:
        spec: the controller's options.
        params: the controller's model of the robot.
        period: the sampling period h [s], > 0.
    """

    def __init__(self, spec: SuperTwisting, params: RobotParameters, period: float):
        super().__init__()
        self.spec = spec
        self.period = require_positive("period", period)
        self.dynamics = MecanumDynamics(params)
        self.k1, self.k2 = spec.gains
        self.sliding_gain = np.array(spec.sliding_gain)
        self.step = STEPS[spec.discretization_scheme]
        self.integral_state = self.DeclareDiscreteState(3)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update_integral)

    def law(self, context, state, eta_d, eta_d_dot, eta_d_ddot):
        """``(wheel torques, w_(k+1))`` at the inputs and the integral state w_k."""
        measured = PlanarState(state)
        w = context.get_discrete_state(self.integral_state).get_value()
        _, e_dot, s = sliding_variable(measured.eta, measured.nu, eta_d, eta_d_dot,
                                       self.sliding_gain)
        v, w_next = self.step(s, w, self.k1, self.k2, self.period)
        tau_bar = equivalent_acceleration(measured.eta, measured.nu, eta_d_ddot, e_dot, v,
                                          self.sliding_gain, self.dynamics)
        return self.dynamics.wheel_torques(tau_bar), w_next

    def wheel_torques(self, context, state, *reference):
        return self.law(context, state, *reference)[0]

    def _update_integral(self, context, discrete_state):
        reference = [port.Eval(context) for port in self.reference_inputs]
        w_next = self.law(context, self.state_input.Eval(context), *reference)[1]
        discrete_state.set_value(self.integral_state, w_next)


def make(spec: SuperTwisting, config: SimulationConfig) -> SuperTwistingController:
    """The controller of ``spec`` for the run ``config`` (its model robot and period)."""
    return SuperTwistingController(spec, config.model_robot, config.period)


register(SuperTwisting, make)
