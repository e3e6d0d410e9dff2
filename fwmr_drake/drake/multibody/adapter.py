"""MultibodyToPlanarAdapter: the multibody robot's state as the planar plant's outputs."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from fwmr_drake.core.model import NUM_WHEELS
from fwmr_drake.core.validation import require_finite_signal, require_positive
from fwmr_drake.drake.multibody.kinematics import planar_state
from fwmr_drake.drake.multibody.models import WHEEL_PREFIXES

#: [rad] how far a passive roller angle may wind up beyond one plant step's rotation
#: before the adapter refuses the state: far beyond what the roller reset lets build up
#: (:data:`fwmr_drake.drake.multibody.roller_reset.MAX_ROLLER_ANGLE`), reached within a few
#: hundredths of a second sideways once the resets stop.
ROLLER_WIND_UP_LIMIT = 0.2


class MultibodyToPlanarAdapter(LeafSystem):
    """Maps the multibody robot's state to the planar plant's outputs.

    .. pydrake_system::

        name: MultibodyToPlanarAdapter
        input_ports:
        - multibody_state
        output_ports:
        - state
        - wheel_speed
        - chassis_position

    ``multibody_state`` is the MultibodyPlant's full state [q; v]. ``state`` is the
    :class:`~fwmr_drake.drake.systems.plant.PlanarState` (x, y, theta, u, v, omega): the
    chassis origin, its heading and the velocity in the heading frame
    (:func:`fwmr_drake.drake.multibody.kinematics.planar_state`); ``theta`` is wrapped to
    (-pi, pi]. ``wheel_speed`` holds the four spin-joint rates rho' [rad/s] in the order
    front-left, rear-left, rear-right, front-right, signed so that nu = J rho' on level
    ground (paper eq. ``rho dot``). ``chassis_position`` is the chassis origin in the
    world (x, y, z) [m], for the path over the terrain.

    On roller-carrier wheels (joints ``<wheel>_roller``) the planar model holds only
    while the passive roller angles stay near zero, which the
    :class:`~fwmr_drake.drake.multibody.roller_reset.RollerReset` between simulator steps
    ensures. Without it they wind up, the spin axes tilt and the sideways motion goes
    silently wrong, so every output refuses, with a ``RuntimeError``, a state in which a
    roller angle exceeds one plant step's rotation (h times its rate) by more than
    :attr:`roller_wind_up_limit` (:data:`ROLLER_WIND_UP_LIMIT`; ``inf`` lifts the
    check). A non-finite state raises
    :class:`~fwmr_drake.core.validation.NonFiniteSignal`.

    Args:
        plant: the finalized, discrete MultibodyPlant.
        model_instance: the robot's model instance in it.
    """

    def __init__(self, plant, model_instance):
        super().__init__()
        chassis = plant.GetBodyByName("chassis", model_instance)
        nq = plant.num_positions()
        q0 = chassis.floating_positions_start()
        v0 = nq + chassis.floating_velocities_start_in_v()
        self._quaternion = slice(q0, q0 + 4)
        self._position = slice(q0 + 4, q0 + 7)
        self._angular_velocity = slice(v0, v0 + 3)
        self._velocity = slice(v0 + 3, v0 + 6)
        self._spin = np.array([nq + plant.GetJointByName(f"{w}_spin", model_instance)
                               .velocity_start() for w in WHEEL_PREFIXES])
        rollers = [plant.GetJointByName(f"{w}_roller", model_instance)
                   for w in WHEEL_PREFIXES if plant.HasJointNamed(f"{w}_roller",
                                                                  model_instance)]
        self._roller_angles = np.array([j.position_start() for j in rollers], dtype=int)
        self._roller_rates = nq + np.array([j.velocity_start() for j in rollers], dtype=int)
        self._time_step = require_positive("the plant's time_step", plant.time_step())
        self.roller_wind_up_limit = ROLLER_WIND_UP_LIMIT
        self.multibody_state_input = self.DeclareVectorInputPort(
            "multibody_state", plant.num_multibody_states())
        prerequisite = {self.multibody_state_input.ticket()}
        self.DeclareVectorOutputPort("state", 6, self._calc_state,
                                     prerequisites_of_calc=prerequisite)
        self.DeclareVectorOutputPort("wheel_speed", NUM_WHEELS, self._calc_wheel_speed,
                                     prerequisites_of_calc=prerequisite)
        self.DeclareVectorOutputPort("chassis_position", 3, self._calc_chassis_position,
                                     prerequisites_of_calc=prerequisite)

    def _multibody_state(self, context) -> np.ndarray:
        """The input, checked: finite, and no roller wound up."""
        x = self.multibody_state_input.Eval(context)
        require_finite_signal("MultibodyToPlanarAdapter", "multibody_state", x,
                              context.get_time())
        if self._roller_angles.size:
            wind_up = max(abs(angle) - self._time_step * abs(rate) for angle, rate in zip(
                x[self._roller_angles].tolist(), x[self._roller_rates].tolist()))
            if wind_up > self.roller_wind_up_limit:
                raise RuntimeError(
                    f"MultibodyToPlanarAdapter: a roller angle wound up by {wind_up:.3f} "
                    f"rad (limit {self.roller_wind_up_limit:g} rad) at t = "
                    f"{context.get_time():g} s; simulate the roller-carrier robot with "
                    "its roller reset (advance_with_roller_reset, or run_closed_loop), "
                    "not with a plain AdvanceTo")
        return x

    def _calc_state(self, context, output: BasicVector):
        x = self._multibody_state(context)
        output.SetFromVector(planar_state(x[self._quaternion], x[self._position],
                                          x[self._angular_velocity], x[self._velocity]))

    def _calc_wheel_speed(self, context, output: BasicVector):
        output.SetFromVector(self._multibody_state(context)[self._spin])

    def _calc_chassis_position(self, context, output: BasicVector):
        output.SetFromVector(self._multibody_state(context)[self._position])
