"""Meshcat: the planar robot's geometry, the drawn paths, the HTML export in a browser."""

import colorsys
import ipaddress
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from pydrake.math import RotationMatrix

from fwmr_drake.app import cli
from fwmr_drake.app.animation import (exposure_warning, live_meshcat, offline_meshcat,
                                      simulate_with_meshcat, write_html)
from fwmr_drake.app.cli import main
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.drake.multibody.models import WHEEL_PREFIXES
from fwmr_drake.viz.browser import find_chromium, screenshot
from fwmr_drake.viz.meshcat import TRAIL_PERIOD, PlanarRobotView, wheel_angles

WHEEL_RADIUS = 0.05


@pytest.fixture(scope="module")
def meshcat():
    return offline_meshcat()


@pytest.fixture(scope="module")
def robot_view(meshcat):
    return PlanarRobotView(meshcat, WHEEL_RADIUS)


def _pose(view, body_name):
    query = view.scene_graph.get_query_output_port().Eval(
        view.scene_graph.GetMyContextFromRoot(view.context))
    return query.GetPoseInWorld(view.plant.GetBodyFrameIdOrThrow(
        view.plant.GetBodyByName(body_name).index()))


def test_the_robot_view_poses_chassis_and_each_wheel(robot_view):
    eta, angles = np.array([1.0, -2.0, 0.7]), np.array([0.2, 0.4, 0.6, 0.8])
    robot_view.publish(0.0, eta, angles)
    chassis = _pose(robot_view, "chassis")
    np.testing.assert_allclose(chassis.translation(), [eta[0], eta[1], WHEEL_RADIUS],
                               atol=1e-12)
    np.testing.assert_allclose(chassis.rotation().matrix(),
                               RotationMatrix.MakeZRotation(eta[2]).matrix(), atol=1e-12)
    for wheel, angle in zip(WHEEL_PREFIXES, angles):
        relative = chassis.inverse() @ _pose(robot_view, f"{wheel}_wheel")
        axis_angle = relative.rotation().ToAngleAxis()
        assert axis_angle.angle() == pytest.approx(angle, abs=1e-9), wheel
        assert abs(axis_angle.axis()[1]) == pytest.approx(1.0, abs=1e-9), wheel


def test_wheel_angles_integrate_the_wheel_speeds():
    params = RobotParameters()
    t = np.linspace(0.0, 2.0, 201)
    nu = np.outer(1.0 + t, [0.3, -0.1, 0.2])        # linear in t: trapezoids are exact
    expected = np.outer(t + 0.5 * t**2, MecanumDynamics(params).wheel_speeds([0.3, -0.1, 0.2]))
    np.testing.assert_allclose(wheel_angles(t, nu, params), expected, atol=1e-12)


def chassis_rgb(view) -> np.ndarray:
    """The chassis body's diffuse colour, as the SDFormat model gives it."""
    plant, inspector = view.plant, view.scene_graph.model_inspector()
    (body,) = [g for g in plant.GetVisualGeometriesForBody(plant.GetBodyByName("chassis"))
               if inspector.GetName(g).endswith("::body")]
    return inspector.GetIllustrationProperties(body).GetProperty("phong", "diffuse").rgba[:3]


def test_a_run_draws_reference_goal_trail_and_keeps_the_results(meshcat):
    config = case_config("case2", duration=1.0)
    result = simulate_with_meshcat(config, meshcat, live=False)
    for path in ("paths/reference_path", "paths/goal", "paths/reference_pose",
                 "visualizer/mecanum_robot/chassis", "visualizer/mecanum_robot/fr_wheel"):
        assert meshcat.HasPath(f"/drake/{path}"), path
    segments = round(config.duration / TRAIL_PERIOD)
    assert meshcat.HasPath(f"/drake/paths/trail/{segments - 1:05d}")
    assert not meshcat.HasPath(f"/drake/paths/trail/{segments:05d}")
    # Drawn after the run, so the run is exactly the one without Meshcat.
    np.testing.assert_array_equal(result.eta, simulate(config).eta)


def test_multibody_run_draws_terrain_hump_and_robot_and_keeps_the_results(meshcat):
    config = case_config("case3", duration=0.2)
    result = simulate_with_meshcat(config, meshcat, live=False)
    for path in ("visualizer/ground", "visualizer/hump_visual",
                 "visualizer/mecanum_robot/chassis", "paths/reference_path", "paths/trail"):
        assert meshcat.HasPath(f"/drake/{path}"), path
    np.testing.assert_array_equal(result.eta, simulate(config).eta)


def _mask_of_hue(png, rgb, hue_tolerance=0.035):
    """The saturated, not dark pixels whose hue is within ``hue_tolerance`` of rgb's."""
    hsv = np.asarray(Image.open(png).convert("RGB").convert("HSV"), dtype=float) / 255.0
    hue = colorsys.rgb_to_hsv(*rgb)[0]
    distance = np.abs((hsv[..., 0] - hue + 0.5) % 1.0 - 0.5)
    return (distance < hue_tolerance) & (hsv[..., 1] > 0.45) & (hsv[..., 2] > 0.25)


def _pixels_of_hue(png, rgb):
    return int(np.count_nonzero(_mask_of_hue(png, rgb)))


def _centre_of_hue(png, rgb):
    rows, columns = np.nonzero(_mask_of_hue(png, rgb))
    return np.array([columns.mean(), rows.mean()])


@pytest.mark.skipif(find_chromium() is None, reason="Chromium is not installed")
@pytest.mark.slow
def test_exported_html_shows_the_robot_in_chromium(meshcat, robot_view, tmp_path):
    """The exported HTML, opened offline in headless Chromium, draws a scene with the
    robot's chassis colour in it, and plays: early in the recording the robot is
    elsewhere. With the robot hidden, its colour is gone."""
    rgb = chassis_rgb(robot_view)
    config = case_config("case1", initial_error=(0.8, -0.5, 0.6), duration=2.0)
    simulate_with_meshcat(config, meshcat, live=False)
    size = write_html(meshcat, tmp_path / "run.html")
    assert size > 100_000
    shown = screenshot(tmp_path / "run.html", tmp_path / "run.png")
    pixels = np.asarray(Image.open(shown).convert("RGB"), dtype=float)
    not_white = np.count_nonzero(pixels.min(axis=-1) < 230)
    assert not_white > 0.02 * pixels.shape[0] * pixels.shape[1], "blank screenshot"
    robot_pixels = _pixels_of_hue(shown, rgb)
    assert robot_pixels > 500, f"only {robot_pixels} pixels of the chassis colour"
    early = screenshot(tmp_path / "run.html", tmp_path / "early.png", virtual_time_ms=300)
    moved = np.linalg.norm(_centre_of_hue(early, rgb) - _centre_of_hue(shown, rgb))
    assert moved > 50, f"the robot moved {moved:.0f} pixels during the replay"

    meshcat.SetProperty("visualizer", "visible", False)
    write_html(meshcat, tmp_path / "hidden.html")
    hidden = screenshot(tmp_path / "hidden.html", tmp_path / "hidden.png")
    assert _pixels_of_hue(hidden, rgb) < 0.02 * robot_pixels


@pytest.mark.slow
def test_cli_writes_the_animation_by_default_where_asked_or_not_at_all(tmp_path, capsys):
    run = ["case1", "--duration", "1"]
    assert main([*run, "--out", str(tmp_path / "default")]) == 0
    assert (tmp_path / "default" / "animation.html").stat().st_size > 100_000
    assert main([*run, "--out", str(tmp_path / "moved"), "--html",
                 str(tmp_path / "here.html")]) == 0
    assert (tmp_path / "here.html").exists()
    assert not (tmp_path / "moved" / "animation.html").exists()
    assert main([*run, "--out", str(tmp_path / "none"), "--no-animation"]) == 0
    assert (tmp_path / "none" / "metrics.json").exists()
    assert not (tmp_path / "none" / "animation.html").exists()
    assert "animation: " in capsys.readouterr().out


def _listening_addresses(port: int) -> list[str]:
    """The local addresses on which this process listens on TCP ``port``, from
    /proc/net/tcp{,6} and this process's socket inodes."""
    inodes = set()
    for fd in Path("/proc/self/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    addresses = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, local_port = fields[1].split(":")
            if fields[3] == "0A" and int(local_port, 16) == port and fields[9] in inodes:
                raw = bytes.fromhex(address)   # 32-bit words in host (little-endian) order
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
                addresses.append(str(ipaddress.ip_address(words)))
    return addresses


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc")
def test_live_meshcat_listens_on_loopback_only(tmp_path, monkeypatch, capsys):
    """``case1 --meshcat`` (the issue's command, shortened) binds no other interface."""
    started = []

    def recording(host):
        started.append(live_meshcat(host))
        return started[-1]

    monkeypatch.setattr(cli, "live_meshcat", recording)
    assert main(["case1", "--meshcat", "--realtime", "--duration", "0.2", "--no-animation",
                 "--out", str(tmp_path)]) == 0
    meshcat, = started
    addresses = _listening_addresses(meshcat.port())
    assert addresses and all(ipaddress.ip_address(a).is_loopback for a in addresses)
    assert f"Meshcat: http://localhost:{meshcat.port()}" in capsys.readouterr().out


@pytest.mark.parametrize("host, warned", [("localhost", False), ("127.0.0.1", False),
                                          ("::1", False), ("0.0.0.0", True), ("*", True),
                                          ("192.168.1.5", True)])
def test_a_meshcat_host_off_loopback_is_warned_about(host, warned):
    warning = exposure_warning(host)
    assert (warning is not None) == warned
    if warned:
        assert "unauthenticated" in warning


@pytest.mark.parametrize("arguments, message", [
    (["--realtime"], "--realtime needs --meshcat"),
    (["--meshcat-host", "0.0.0.0"], "--meshcat-host needs --meshcat"),
    (["--html", "x.html", "--no-animation"], "--html and --no-animation conflict"),
])
def test_flags_that_would_be_ignored_exit_2(arguments, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["case1", *arguments, "--out", str(tmp_path)])
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and message in error[0]
    assert not list(tmp_path.iterdir())


def test_no_animation_before_the_command_is_kept(tmp_path):
    assert main(["--no-animation", "case1", "--duration", "0.2", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "metrics.json").is_file()
    assert not (tmp_path / "animation.html").exists()
