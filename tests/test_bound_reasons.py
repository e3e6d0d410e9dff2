"""Why a run settles after its bound T: the reasons come from its data and config."""

import numpy as np

from fwmr_drake.core.bound_reasons import late_settling, saturated_fraction
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.results import RunRecord
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.viz.tables import late_settling_text


def test_limited_motors_that_settle_after_the_bound_name_saturation_and_ideal_ones_nothing():
    limited = RunRecord.of(simulate(case_config("case1", motor="limited")))
    signal, time = late_settling(limited.metrics)
    assert time > limited.metrics.bound_T
    assert limited.late_reasons[0].startswith("saturation: the limited motors")
    assert "saturation" in late_settling_text(limited, "finite-time")
    ideal = RunRecord.of(simulate(case_config("case1", duration=8.0)))
    assert ideal.metrics.settling_time_eta < ideal.metrics.bound_T
    assert late_settling(ideal.metrics) is None and ideal.late_reasons == ()


def test_saturation_is_an_applied_torque_other_than_the_held_command():
    command = np.array([[1.0, -1.0, 0.5, 0.0]] * 4)
    assert saturated_fraction(command, np.roll(command, 1, axis=0)) == 0.0   # held exactly
    applied = command.copy()
    applied[2, 0] = 0.8   # the motor gave less at one of the three held samples
    assert np.isclose(saturated_fraction(command, applied), 1 / 3)
