"""The metrics: settling time with its dwell, total variation, the steady band."""

import numpy as np
import pytest

from fwmr_drake.core.metrics import (component_settling_times, final_seconds, settling_time,
                                     steady_band, total_variation)

T = np.linspace(0.0, 10.0, 1001)


def test_settling_time_is_the_first_time_after_which_the_signal_stays_in_the_band():
    signal = np.exp(-T)            # 1e-2 at t = 4.605 s
    assert settling_time(T, signal, 1e-2) == pytest.approx(4.61)
    assert settling_time(T, np.zeros_like(T)) == 0.0
    both = np.column_stack([np.exp(-T), np.exp(-2 * T)])
    assert settling_time(T, both, 1e-2) == pytest.approx(4.61)
    assert component_settling_times(T, both, 1e-2) == pytest.approx([4.61, 2.31])


def test_a_signal_inside_the_band_only_at_the_end_has_not_settled():
    chatter = np.where(T < 9.5, 1e-3 * np.sin(40 * T), 0.0)
    assert settling_time(T, chatter, 1e-6) is None            # inside for 0.5 s < 1 s
    assert settling_time(T, chatter, 1e-6, min_dwell=0.2) == pytest.approx(9.5, abs=0.02)
    assert settling_time(T, np.ones_like(T), 0.5) is None     # never inside


def test_total_variation_sums_absolute_steps_per_component():
    samples = np.array([[0.0, 1.0], [2.0, 1.0], [1.0, 3.0]])
    np.testing.assert_allclose(total_variation(samples), [3.0, 2.0])


def test_steady_band_is_the_largest_magnitude_over_the_tail():
    signal = np.concatenate([np.full(90, 5.0), np.array([0.1, -0.3] * 5)])
    assert steady_band(signal) == pytest.approx(0.3)


def test_final_seconds_is_the_tail_of_a_fixed_length():
    tail = final_seconds(T, 2.5)   # T samples every 0.01 s up to 10 s
    assert T[tail][0] == pytest.approx(7.5) and T[tail][-1] == 10.0
    assert len(T[tail]) == 251      # the sample at the edge is in
    assert len(T[final_seconds(T, 0.0)]) == 1
    assert len(T[final_seconds(T, 100.0)]) == len(T)
