"""ReferenceSource: a reference trajectory eta_d(t) as a Drake source system.

Named so as not to shadow ``pydrake.systems.primitives.TrajectorySource``, which plays
back a ``Trajectory`` of Drake's own.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from fwmr_drake.core.trajectories import Trajectory
from fwmr_drake.core.validation import (require_finite_signal, require_instance,
                                        require_non_negative)


class ReferenceSource(LeafSystem):
    """Outputs a reference pose and its first two derivatives at the context time.

    .. pydrake_system::

        name: ReferenceSource
        output_ports:
        - eta_d
        - eta_d_dot
        - eta_d_ddot

    Each output is a 3-vector (x, y, theta) in the inertial frame, at time t + lead.
    The three share one cache entry that depends on time only. A trajectory that
    evaluates to a non-finite value raises
    :class:`~fwmr_drake.core.validation.NonFiniteSignal`.

    Args:
        trajectory: any :class:`fwmr_drake.core.trajectories.Trajectory`.
        lead: how far ahead of the context time the reference is read [s], >= 0 (half
            a period for the controller's half-step prediction).
    """

    def __init__(self, trajectory: Trajectory, lead: float = 0.0):
        super().__init__()
        self.trajectory = require_instance("trajectory", trajectory, Trajectory)
        self.lead = require_non_negative("lead", lead)
        self._reference = self.DeclareCacheEntry(
            "reference", ValueProducer(allocate=Value[object]().Clone,
                                       calc=self._calc_reference),
            {self.time_ticket()})
        prerequisites = {self.time_ticket()}
        self.DeclareVectorOutputPort("eta_d", 3, self._calc_eta_d,
                                     prerequisites_of_calc=prerequisites)
        self.DeclareVectorOutputPort("eta_d_dot", 3, self._calc_eta_d_dot,
                                     prerequisites_of_calc=prerequisites)
        self.DeclareVectorOutputPort("eta_d_ddot", 3, self._calc_eta_d_ddot,
                                     prerequisites_of_calc=prerequisites)

    def _calc_reference(self, context, value):
        reference = np.array(self.trajectory.evaluate(context.get_time() + self.lead),
                             dtype=float)
        require_finite_signal("ReferenceSource", "reference", reference.ravel(),
                              context.get_time())
        value.set_value(reference)

    def _calc_eta_d(self, context, output: BasicVector):
        output.SetFromVector(self._reference.Eval(context)[0])

    def _calc_eta_d_dot(self, context, output: BasicVector):
        output.SetFromVector(self._reference.Eval(context)[1])

    def _calc_eta_d_ddot(self, context, output: BasicVector):
        output.SetFromVector(self._reference.Eval(context)[2])
