"""The pages of docs/: their links resolve, and every number they quote is the code's."""

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from fwmr_drake.core.bounds import lyapunov, settling_time_bound
from fwmr_drake.core.cases import CASES
from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, DEFAULT_PERIOD,
                                    DEFAULT_PLANT_STEP, DEFAULT_ROLLERS, MAX_ROLLERS,
                                    MIN_ROLLERS)
from fwmr_drake.core.control_law import DEFAULT_IMPLICIT_STEP_PERIODS, ControlGains
from fwmr_drake.core.model import DcMotorParameters, RobotParameters
from fwmr_drake.drake.multibody.explicit_rollers import ROLLER_MASS
from fwmr_drake.drake.multibody.roller_reset import MAX_RESET_INTERVAL, MAX_ROLLER_ANGLE
from fwmr_drake.drake.systems.gazebo import GazeboParameters

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))


def _page(name: str) -> str:
    return (DOCS / name).read_text()


def test_the_pages_are_all_here_and_the_index_links_each():
    index = _page("README.md")
    assert {page.name for page in PAGES} >= {"README.md", "model.md", "parameters.md",
                                              "gazebo.md", "multibody.md"}
    for page in PAGES:
        assert page.name == "README.md" or f"]({page.name})" in index, page.name


@pytest.mark.parametrize("page", [*PAGES, ROOT / "README.md"],
                         ids=[*(page.name for page in PAGES), "top-level README.md"])
def test_links_and_named_files_exist(page):
    """Relative links (with their #anchors) and the repository paths in code spans."""
    text = page.read_text()
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if target.startswith("http"):
            continue
        path, _, anchor = target.partition("#")
        resolved = (page.parent / path).resolve() if path else page
        assert resolved.exists(), target
        if anchor:
            headings = re.findall(r"^#+ (.+)$", resolved.read_text(), re.MULTILINE)
            assert anchor in {_anchor(heading) for heading in headings}, target
    for named in re.findall(r"`((?:tests|benchmarks|models|examples|fwmr_drake)/[^`]*)`",
                            text):
        assert (ROOT / named).exists(), named
    assert "DESIGN" not in text and not re.search(r"(?i)\bissue \d", text)


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _assert_quotes(text: str, fragments) -> None:
    """Every fragment, each a number of the code in the page's words, is in ``text``."""
    missing = [fragment for fragment in fragments if fragment not in text]
    assert not missing, missing


def _sci(value: float, digits: int) -> str:
    """``value`` as the pages write it: 4.80e-4."""
    mantissa, exponent = f"{value:.{digits}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _case_bound(case: str, z2=None) -> float:
    definition = CASES[case]
    return settling_time_bound(lyapunov(definition.initial_error,
                                        definition.initial_z2 if z2 is None else z2),
                               ControlGains())


def test_the_parameters_page_quotes_the_code():
    text = _page("parameters.md")
    gains, robot, motor = ControlGains(), RobotParameters(), DcMotorParameters()
    diagonal = ", ".join(f"{x:g}" for x in np.diag(gains.k_eta_matrix))
    assert np.allclose(gains.k_z, gains.k_eta)
    assert (f"$\\alpha = {gains.alpha:g}$ and "
            f"$K_\\eta = K_z = \\mathrm{{diag}}({diagonal})$") in text
    assert f"is {_case_bound('case1'):.4f} s" in text
    printed = CASES["case2"].paper.bound_T
    assert f"give {_case_bound('case2'):.4f} s, not the printed {printed:.4f} s" in text
    # "The printed value is the bound for a squared norm 2 V0 smaller by exactly 3,
    # as with z2(0) = (-1, 1, 1)."
    beta = 0.5 * (1.0 + gains.alpha)
    c = 2.0**beta * min(np.diag(gains.k_eta_matrix))
    printed_v0 = (printed * c * (1.0 - beta)) ** (1.0 / (1.0 - beta))
    definition = CASES["case2"]
    assert 2.0 * (lyapunov(definition.initial_error, definition.initial_z2)
                  - printed_v0) == pytest.approx(3.0, abs=2e-3)
    assert round(_case_bound("case2", z2=(-1.0, 1.0, 1.0)), 4) == printed
    _assert_quotes(text, (
        f"| mass $m$ | {robot.mass:.4f} kg |",
        f"| yaw inertia $I_z$ | {robot.yaw_inertia:.4f} kg m$^2$ |",
        f"| wheel radius $r$ | {robot.wheel_radius:.3f} m |",
        f"$(\\pm {robot.half_wheelbase:.3f}, \\pm {robot.half_track:.3f})$ m",
        f"| wheel spin inertia $I_m$ | {_sci(robot.wheel_spin_inertia, 2)} "
        "kg m$^2$ |",
        f"$D$ = {_sci(robot.wheel_viscous_friction, 0)} N m s/rad",
        f"one {motor.supply_voltage:g} V",
        f"$R$ = {motor.armature_resistance:g} ohm",
        f"$k_t$ = {1e3 * motor.torque_constant:g} mN m/A",
        f"a {motor.gear_ratio:g}:1 gearbox",
        f"of {100 * motor.gearbox_efficiency:g}% efficiency"))


def test_the_gazebo_page_quotes_the_pipeline():
    text = _page("gazebo.md")
    plugin = GazeboParameters()
    _assert_quotes(text, (f"$k_{{xy}}$ = {plugin.velocity_gain_xy:g} N/(m/s)",
                     f"$k_\\psi$ = {plugin.velocity_gain_yaw:g} N m/(rad/s)",
                     f"steps it at {1e3 * plugin.physics_step:g} ms",
                     f"at {plugin.max_velocity_xy:g} m/s along x and y and "
                     f"{plugin.max_yaw_rate:g} rad/s in yaw",
                     f"at {1.0 / plugin.odometry_period:g} Hz",
                     f"every {DEFAULT_PERIOD:g} s"))


def test_the_multibody_page_quotes_the_code():
    text = _page("multibody.md")
    models = (ROOT / "models" / "mecanum_robot.sdf").read_text()
    assert "<drake:mu_dynamic>1.5</drake:mu_dynamic>" in models
    assert "<drake:point_contact_stiffness>1.0e6</drake:point_contact_stiffness>" in models
    _assert_quotes(text, (f"exceeds\n  {MAX_ROLLER_ANGLE:g} rad",
                     f"$1 - \\cos {MAX_ROLLER_ANGLE:g}$",
                     f"at most {1e3 * MAX_RESET_INTERVAL:g} ms apart",
                     f"({MIN_ROLLERS} to {MAX_ROLLERS}, {DEFAULT_ROLLERS} by\ndefault)",
                     f"rollers of {1e3 * ROLLER_MASS:g} g",
                     f"`{DEFAULT_CONTACT_APPROXIMATION}` approximation by\n  default",
                     f"{1e3 * DEFAULT_PLANT_STEP:g} ms by default",
                     "Coulomb friction 1.5", "1e6 N/m per wheel"))


def test_the_model_page_quotes_the_sampling_and_its_default_implicit_step():
    """"at lambda = h the sampled loop of the linearised point stabilization has an
    eigenvalue at -1, while at 2h both lie well inside the unit circle": near the
    origin the implicit law is linear with gains 1/lambda in each layer, which for one
    axis at theta = 0 gives nu' = -(1 + 1/lambda^2) e - (2/lambda) nu."""
    text = _page("model.md")
    assert f"at a {DEFAULT_PERIOD:g} s zero-order hold" in text
    assert f"defaults to $\\lambda = {DEFAULT_IMPLICIT_STEP_PERIODS:g}h$" in text
    h = DEFAULT_PERIOD

    def sampled_loop(step):
        augmented = np.zeros((3, 3))
        augmented[0, 1] = augmented[1, 2] = 1.0
        held = expm(augmented * h)
        feedback = np.array([[-(1.0 + 1.0 / step**2), -2.0 / step]])
        return np.linalg.eigvals(held[:2, :2] + held[:2, 2:] @ feedback)

    assert np.min(np.abs(sampled_loop(h) + 1.0)) < 1e-9
    assert np.max(np.abs(sampled_loop(DEFAULT_IMPLICIT_STEP_PERIODS * h))) < 0.75


SOURCES = sorted([*(ROOT / "fwmr_drake").rglob("*.py"), *(ROOT / "models").rglob("*.sdf"),
                  *(ROOT / "notebooks").glob("*.ipynb"), *(ROOT / "benchmarks").glob("*.py"),
                  ROOT / "run.py"])


@pytest.mark.parametrize("source", SOURCES, ids=lambda path: str(path.relative_to(ROOT)))
def test_the_sources_stand_on_their_own(source):
    """No code, docstring or model cites a file outside the repository or a tracker
    issue: what a reader needs is in the repository."""
    text = source.read_text()
    assert "DESIGN.md" not in text
    assert not re.search(r"(?i)\bissues? #?\d", text)
