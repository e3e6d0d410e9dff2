"""TrajectorySource: a reference trajectory eta_d(t) as a Drake source system."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem, ValueProducer

from fwmr_drake.trajectories import Trajectory


class TrajectorySource(LeafSystem):
    """Outputs a reference pose and its first two derivatives at the context time.

    .. pydrake_system::

        name: TrajectorySource
        output_ports:
        - eta_d
        - eta_d_dot
        - eta_d_ddot

    Each output is a 3-vector (x, y, theta) in the inertial frame. The three share one
    cache entry that depends on time only.

    Args:
        trajectory: any :class:`fwmr_drake.trajectories.Trajectory`.
    """

    def __init__(self, trajectory: Trajectory):
        super().__init__()
        self.trajectory = trajectory
        cache = self.DeclareCacheEntry(
            "reference", ValueProducer(allocate=Value[object]().Clone,
                                       calc=self._calc_reference),
            {self.time_ticket()})
        for index, name in enumerate(("eta_d", "eta_d_dot", "eta_d_ddot")):
            self.DeclareVectorOutputPort(
                name, 3,
                lambda context, out, index=index: out.SetFromVector(cache.Eval(context)[index]),
                prerequisites_of_calc={self.time_ticket()})

    def _calc_reference(self, context, value):
        value.set_value(np.array(self.trajectory.evaluate(context.get_time())))
