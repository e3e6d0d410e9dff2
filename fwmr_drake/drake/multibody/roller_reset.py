"""The roller-carrier wheel's roller reset: the passive roller angles go back to zero
between simulator steps, before they wind up.

Each roller-carrier wheel has a passive joint ``<wheel>_roller`` about its contact
roller's axis. Its angle tilts the spin axis out of the horizontal plane; the next
roller in contact on a real wheel has its axis back at 45 degrees. The wheel's collision
shape is a sphere about its centre, on the roller axis, so setting the angles back to
zero changes no contact geometry and no velocity.

A state is changed between steps, not during one: a simulator monitor is semantically a
publish and must leave the context alone. So the monitor only says when a reset is due:
:meth:`RollerReset.status` returns ``EventStatus.ReachedTermination``, which stops
``Simulator.AdvanceTo`` at that plant step boundary, before the discrete update
scheduled there; :func:`advance_with_resets` makes the reset and advances on, so the
update starts from zero roller angles. The closed loop's monitor
(:func:`fwmr_drake.drake.diagrams.run_closed_loop`) does this beside its checks of the
plant; :func:`advance_with_roller_reset` is the same for a diagram of one's own. Without
the resets the robot's
:class:`~fwmr_drake.drake.multibody.adapter.MultibodyToPlanarAdapter` refuses the
wound-up state, so a plain ``AdvanceTo`` fails instead of silently giving wrong
sideways motion.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import SimulatorStatus
from pydrake.systems.framework import EventStatus

#: The largest roller angle [rad] that the reset lets build up. A tilt phi of the spin
#: axis about the roller axis scales the rolling constraint along the roller axis by
#: cos(phi) (the sphere's contact point stays below its centre), so the kinematics stay
#: within 1 - cos(0.05) = 0.125% of nu = J rho'.
MAX_ROLLER_ANGLE = 0.05
#: The longest interval between two resets [s], whatever the roller rates.
MAX_RESET_INTERVAL = 0.02
_SUCCEEDED = EventStatus.Succeeded()


class RollerReset:
    """When and how the roller angles of a roller-carrier robot are reset, for one run.

    A reset at every plant step would cost a Python round trip per step. Instead the
    resets come at plant step boundaries, each as many steps after the last as take the
    angle to half :data:`MAX_ROLLER_ANGLE` at the rate it grew by since then, which
    leaves room for that rate to double within the interval, and at most twice as many
    steps as the last time, at most ``max_interval``. The first comes one step after
    ``start_time``.

    Args:
        robot: the :class:`~fwmr_drake.drake.multibody.robot.MultibodyRobot`, with
            roller-carrier wheels.
        start_time: the time the run starts at [s].
        max_interval: the longest interval between two resets [s]; one plant step or
            less resets every step.

    Attributes:
        due_time: the time of the next reset [s], a multiple of the plant step.
        cleared: the largest |roller angle| [rad] that each reset so far cleared.
    """

    def __init__(self, robot, start_time: float = 0.0,
                 max_interval: float = MAX_RESET_INTERVAL):
        if not robot.roller_carrier:
            raise ValueError("RollerReset: the robot has no roller-carrier wheels")
        self.plant, self.roller_angles = robot.plant, robot.roller_positions
        self.time_step = robot.time_step
        self.max_stride = max(1, int(max_interval / self.time_step + 1e-9))
        self.stride = 1
        self.next_step = int(np.floor((start_time + 0.5 * self.time_step)
                                      / self.time_step)) + 1
        self.due_time = self.next_step * self.time_step
        self.cleared: list[float] = []

    def status(self, time: float) -> EventStatus:
        """A simulator monitor's status at ``time``: ``ReachedTermination`` once the
        next reset is due, which stops ``AdvanceTo`` there; ``Succeeded`` before."""
        if time >= self.due_time:
            return EventStatus.ReachedTermination(self.plant, "roller reset due")
        return _SUCCEEDED

    def __call__(self, root_context) -> None:
        """Reset the four roller angles to zero, keeping every rate, if a reset is due at
        the context's time, and schedule the next."""
        if root_context.get_time() < self.due_time:
            return
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        q = self.plant.GetPositions(plant_context)
        cleared = float(np.max(np.abs(q[self.roller_angles])))
        q[self.roller_angles] = 0.0
        self.plant.SetPositions(plant_context, q)
        self.cleared.append(cleared)
        room = (self.max_stride if cleared == 0.0
                else int(0.5 * self.stride * MAX_ROLLER_ANGLE / cleared))
        self.stride = max(1, min(room, 2 * self.stride, self.max_stride))
        self.next_step += self.stride
        self.due_time = self.next_step * self.time_step


def advance_with_resets(simulator, t_final: float, reset: RollerReset | None) -> None:
    """Advance ``simulator`` to ``t_final``, calling ``reset(root_context)`` whenever its
    monitor stops it short of ``t_final`` (:meth:`RollerReset.status`).

    Args:
        simulator: a Simulator whose monitor asks ``reset`` when to stop.
        t_final: the time to advance to [s].
        reset: the run's :class:`RollerReset`, or ``None`` for a plain ``AdvanceTo``.
    """
    context = simulator.get_mutable_context()
    stopped = SimulatorStatus.ReturnReason.kReachedTerminationCondition
    status = simulator.AdvanceTo(t_final)
    while (reset is not None and status.reason() == stopped
           and context.get_time() < t_final):
        reset(context)
        status = simulator.AdvanceTo(t_final)


def advance_with_roller_reset(simulator, robot, t_final: float,
                              max_interval: float = MAX_RESET_INTERVAL,
                              ) -> RollerReset | None:
    """Advance ``simulator`` to ``t_final``, resetting ``robot``'s roller angles before
    any of them exceeds :data:`MAX_ROLLER_ANGLE` (:class:`RollerReset`).

    For the call, the simulator's monitor is the reset's :meth:`RollerReset.status`;
    the one it had is restored after. A robot without roller-carrier joints just
    advances.

    Args:
        simulator: the Simulator of a diagram that holds ``robot``.
        robot: the :class:`~fwmr_drake.drake.multibody.robot.MultibodyRobot`.
        t_final: the time to advance to [s].
        max_interval: the longest interval between two resets [s].

    Returns:
        the :class:`RollerReset` (with the :attr:`~RollerReset.cleared` angles), or
        ``None`` for a robot without roller-carrier joints.
    """
    if not robot.roller_carrier:
        simulator.AdvanceTo(t_final)
        return None
    reset = RollerReset(robot, simulator.get_context().get_time(), max_interval)
    previous = simulator.get_monitor()
    simulator.set_monitor(lambda root_context: reset.status(root_context.get_time()))
    try:
        advance_with_resets(simulator, t_final, reset)
    finally:
        if previous is None:
            simulator.clear_monitor()
        else:
            simulator.set_monitor(previous)
    return reset
