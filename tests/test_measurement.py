"""Velocity-measurement noise (fwmr_drake.core.measurement)."""

import numpy as np
import pytest

from fwmr_drake.core.measurement import velocity_noise


def test_noise_is_seeded_white_and_of_the_given_deviation():
    noise = velocity_noise(1e-3, seed=4, samples=20000)
    assert noise.shape == (20000, 3)
    np.testing.assert_array_equal(noise, velocity_noise(1e-3, seed=4, samples=20000))
    assert not np.array_equal(noise, velocity_noise(1e-3, seed=5, samples=20000))
    np.testing.assert_allclose(noise.std(axis=0), 1e-3, rtol=0.03)
    np.testing.assert_allclose(noise.mean(axis=0), 0.0, atol=3e-5)
    lag_one = np.mean(noise[1:] * noise[:-1], axis=0) / noise.var(axis=0)
    assert np.all(np.abs(lag_one) < 0.03)
    np.testing.assert_array_equal(velocity_noise(0.0, seed=4, samples=5), np.zeros((5, 3)))


@pytest.mark.parametrize("std", [-1e-3, float("nan"), float("inf")])
def test_bad_deviation_names_the_parameter(std):
    with pytest.raises(ValueError, match="velocity_noise must be"):
        velocity_noise(std, seed=0, samples=3)
