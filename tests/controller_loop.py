"""A controller with the documented ports (``state``, ``eta_d``, ``eta_d_dot``,
``eta_d_ddot`` in, ``wheel_torque_command`` out) in the planar sampled loop: the
reference source, the controller, a zero-order hold of the config's period and the
matched ``MecanumPlant`` with ideal motors, integrated by fixed-step RK3, one step a
period, as the closed loop's drivers do."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, ZeroOrderHold

from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.control_law import wrap_angle
from fwmr_drake.core.model import NUM_WHEELS
from fwmr_drake.core.results import initial_state
from fwmr_drake.drake.systems.plant import MecanumPlant
from fwmr_drake.drake.systems.reference import ReferenceSource


class LoopRun(NamedTuple):
    t: np.ndarray        # (n,) sample times
    state: np.ndarray    # (n, 6)
    e: np.ndarray        # (n, 3) pose error, yaw wrapped
    torque: np.ndarray   # (n, 4) the held wheel torques


def run_loop(config: SimulationConfig, controller, duration: float | None = None) -> LoopRun:
    """Simulate ``controller`` on the planar plant of ``config`` for ``duration``
    (default the config's)."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MecanumPlant(config.robot))
    reference = builder.AddSystem(ReferenceSource(config.trajectory))
    builder.AddSystem(controller)
    hold = builder.AddSystem(ZeroOrderHold(config.period, NUM_WHEELS))
    for name in ("eta_d", "eta_d_dot", "eta_d_ddot"):
        builder.Connect(reference.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(plant.GetOutputPort("state"), controller.GetInputPort("state"))
    builder.Connect(controller.GetOutputPort("wheel_torque_command"), hold.get_input_port())
    builder.Connect(hold.get_output_port(), plant.GetInputPort("wheel_torque"))
    state_log = LogVectorOutput(plant.GetOutputPort("state"), builder, config.period)
    torque_log = LogVectorOutput(hold.get_output_port(), builder, config.period)
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta3",
                                         max_step_size=config.period,
                                         use_error_control=False), simulator)
    context = simulator.get_mutable_context()
    plant.set_state(plant.GetMyMutableContextFromRoot(context), *initial_state(config))
    hold_context = hold.GetMyMutableContextFromRoot(context)
    hold.SetVectorState(hold_context, hold.get_input_port().Eval(hold_context))
    simulator.AdvanceTo(duration or config.duration)
    t = state_log.FindLog(context).sample_times()
    state = state_log.FindLog(context).data().T
    e = state[:, :3] - config.trajectory.evaluate(t)[0]
    e[:, 2] = wrap_angle(e[:, 2])
    return LoopRun(t, state, e, torque_log.FindLog(context).data().T)
