"""The sampling study: the control period against alpha."""

import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.studies.runs import run_study
from fwmr_drake.studies.sampling import SamplingStudy

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


def test_sampling_widens_the_chattering_band():
    effects = run_study(SamplingStudy(periods=(0.0, 0.02), alphas=(0.75,), duration=8.0),
                        LOCAL)
    assert effects.band_z2[1, 0] > 1e3 * effects.band_z2[0, 0]
    assert effects.settling_eta.shape == (2, 1, 3)
    assert effects.settling_eta[0, 0, 0] == pytest.approx(4.0, abs=0.1)
    # z2 ends within 1e-6 under continuous control only.
    assert effects.fine_periods() == [0.0] and effects.fine_periods_text() == "continuous"
    assert effects.fine_periods(alpha=0.9) == [] and effects.fine_periods_text(0.9) == "none"
    text = "\n".join(effects.section({"sampling": "s.png"}))
    assert "| continuous (1 ms RK3) | 0.75 |" in text and "![sampling](s.png)" in text


@pytest.mark.parametrize("make, message", [
    (lambda: SamplingStudy(periods=(-0.01,)), "period"),
    (lambda: SamplingStudy(duration=0.0), "duration"),
])
def test_bad_sampling_input_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()
