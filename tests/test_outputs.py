"""What a run writes: the one JSON encoder and metrics.json's keys."""

import dataclasses
import json
import math

import numpy as np

from fwmr_drake.app.outputs import json_ready, write_json
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import Hump
from fwmr_drake.core.metrics import SlipMetrics
from fwmr_drake.core.results import RunRecord
from fwmr_drake.drake.diagrams import simulate

# The keys metrics.json has had (users' scripts read them), in order: the finite-time
# law's options (discretization to observer) follow the controller's name, and the
# controller's compute time per step follows the run's timing.
METRICS_KEYS = [
    "case", "alpha", "k_eta", "k_z", "period", "controller", "discretization",
    "implicit_step", "prediction", "observer", "motor", "plant", "duration",
    "initial_error", "initial_z2", "velocity_noise", "noise_seed", "bound_T",
    "settling_time_eta", "settling_time_z2", "settling_time_eta_components",
    "settling_time_z2_components", "tv_tau_bar", "max_abs_tau_bar", "max_abs_wheel_torque", "settled_within_bound",
    "final_abs_eta_error", "steady_band_eta", "steady_band_z2", "upsilon",
    "upsilon_neighbourhood", "wall_time", "real_time_factor", "compute_per_step_median",
    "compute_per_step_p99"]
# A multibody run also records its contact approximation and plant step.
MULTIBODY_KEYS = ["contact_approximation", "plant_step"]
HUMP_KEYS = ["hump", "peak_abs_eta_error_hump", "rms_position_error", "max_chassis_rise",
             "estimated_disturbance_peak"]


def test_the_encoder_writes_inf_and_nan_as_null_and_arrays_as_lists(tmp_path):
    value = {"bound": math.inf, "never": np.nan, "grid": np.array([[1.0, np.inf]]),
             "count": np.int64(3), "flag": np.bool_(True), "pair": (np.float32(0.5), -np.inf),
             "hump": Hump()}
    assert json_ready(value) == {"bound": None, "never": None, "grid": [[1.0, None]],
                                 "count": 3, "flag": True, "pair": [0.5, None],
                                 "hump": {"height": 0.025, "length": 0.3, "x": 1.5,
                                          "width": 2.0}}
    write_json(value, tmp_path / "v.json")
    assert json.loads((tmp_path / "v.json").read_text())["grid"] == [[1.0, None]]


def test_metrics_json_keeps_its_keys_and_writes_the_infinite_bound_as_null(tmp_path):
    record = RunRecord.of(simulate(case_config("case1", alpha=1.0, duration=1.0)))
    assert list(record.metrics_json()) == METRICS_KEYS
    assert record.metrics.bound_T == math.inf   # typed until written
    write_json(record.metrics_json(), tmp_path / "metrics.json")
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert written["bound_T"] is None and written["plant"] == "planar"


def test_a_multibody_run_over_the_hump_adds_its_slip_and_the_hump_s_keys():
    record = RunRecord.of(simulate(case_config("case3", duration=0.5)))
    slip = [field.name for field in dataclasses.fields(SlipMetrics)]
    assert list(record.metrics_json()) == (METRICS_KEYS[:-4] + slip + METRICS_KEYS[-4:]
                                           + MULTIBODY_KEYS + HUMP_KEYS)
    assert record.metrics_json()["hump"] == {"height": 0.025, "length": 0.3, "x": 1.5,
                                             "width": 2.0}
