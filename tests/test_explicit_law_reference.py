"""The paper's law against stored reference samples: the check that catches a change to
the law's formulas, at a tolerance that the rounding of another CPU cannot reach
(:mod:`explicit_law_reference` says how the samples were made and where they stop)."""

import numpy as np
import pytest

import explicit_law_reference as reference
from fwmr_drake.batch import simulator as batch
from fwmr_drake.core import control_law
from fwmr_drake.drake.controllers import finite_time

RUNS = [(case, driver) for case in reference.UNTIL for driver in ("diagram", "batch")]


@pytest.fixture(scope="module")
def stored():
    return reference.load()


@pytest.mark.parametrize("case, driver", RUNS)
def test_the_explicit_law_matches_its_reference_samples(case, driver, stored):
    result = reference.simulate_with(driver, reference.reference_config(case))
    deviation = reference.worst_deviation(result, stored[f"{case}/{driver}"])
    assert deviation <= reference.TOLERANCE, f"{case} in the {driver}: {deviation:.1e}"


def _changed_control(change: float):
    """The law with one formula changed: tau_bar gains an extra ``change * e`` term."""
    def changed(eta, nu, eta_d, eta_d_dot, eta_d_ddot, gains, dynamics,
                discretization=control_law.EXPLICIT, d_hat=None):
        extra = change * (np.asarray(eta, dtype=float) - np.asarray(eta_d, dtype=float))
        return control_law.control(eta, nu, eta_d, eta_d_dot, eta_d_ddot, gains, dynamics,
                                   discretization, extra if d_hat is None else d_hat + extra)
    return changed


@pytest.mark.parametrize("driver", ["diagram", "batch"])
def test_a_changed_law_fails_the_reference_check(driver, stored, monkeypatch):
    """A term of 1e-6 e added to tau_bar (a millionth of the cross term -Q e) moves the
    samples far beyond the tolerance, and so would any real change to the law."""
    for module in (finite_time, batch):
        monkeypatch.setattr(module, "control", _changed_control(1e-6))
    result = reference.simulate_with(driver, reference.reference_config("case2"))
    assert reference.worst_deviation(result, stored[f"case2/{driver}"]) \
        > 100 * reference.TOLERANCE


def test_an_initial_error_changed_at_the_rounding_level_passes(stored):
    """What another CPU's rounding does, several orders of magnitude larger: e(0) moved by
    a relative 1e-12 stays within the tolerance."""
    config = reference.reference_config("case1")
    nudged = config.with_changes(initial_error=tuple(
        np.array(config.initial_error) * (1.0 + 1e-12)))
    result = reference.simulate_with("batch", nudged)
    assert reference.worst_deviation(result, stored["case1/batch"]) <= reference.TOLERANCE
