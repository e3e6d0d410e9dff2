"""Runs with Meshcat: simulate, draw, record, and export standalone HTML.

The drawing itself is :mod:`fwmr_drake.viz.meshcat`. A plant with geometry of its own
(the multibody robot) is drawn from inside the closed loop, through the ``visualize``
hook of :func:`fwmr_drake.drake.diagrams.build_closed_loop`; a planar run is simulated
untouched and played back from its logs (the module docstring there says why).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Callable

from pydrake.geometry import Meshcat, MeshcatParams

from fwmr_drake.app.files import write_bytes_atomic
from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.results import Result, initial_state
from fwmr_drake.drake.diagrams import build_closed_loop, run_closed_loop
from fwmr_drake.viz.meshcat import (FRAME_RATE, PlanarRobotView, add_multibody_visualizer,
                                    frame_camera, play_run)


def simulate_with_meshcat(config: SimulationConfig, meshcat: Meshcat,
                          realtime_rate: float = 0.0, live: bool = True,
                          progress: Callable[[float], None] | None = None) -> Result:
    """Simulate ``config`` and draw it on ``meshcat``, recording every frame, then
    publish the recording, so that a browser can replay it.

    Args:
        config: the run's configuration.
        meshcat: the Meshcat to draw on; its scene and recording are replaced.
        realtime_rate: show the run at this multiple of real time (the multibody
            simulation runs at that rate, a planar run is played back at it); 0 draws
            as fast as it can.
        live: send every frame to connected browsers too; ``False`` only records,
            which is cheaper when nobody watches.
        progress: ``progress(t)`` after every simulation step (a progress bar), or
            ``None``.
    """
    meshcat.Delete()
    meshcat.DeleteRecording()
    frame_camera(meshcat, config.trajectory, config.duration, initial_state(config)[0][:2])
    meshcat.StartRecording(FRAME_RATE, set_visualizations_while_recording=live)

    def visualize(builder, ports):
        if ports.scene_graph is not None:
            add_multibody_visualizer(builder, ports, meshcat)

    loop = build_closed_loop(config, visualize=visualize)
    if loop.plant.scene_graph is not None:
        result = run_closed_loop(loop, realtime_rate, progress)
        play_run(meshcat, result)
    else:
        result = run_closed_loop(loop, progress=progress)
        play_run(meshcat, result, PlanarRobotView(meshcat, config.robot.wheel_radius),
                 realtime_rate)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    return result


def offline_meshcat() -> Meshcat:
    """A Meshcat server on localhost and a free port, for recording without a viewer.

    Nobody is meant to connect to it, so its "listening at" message is not logged.
    """
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(max(level, logging.WARNING))
    try:
        return Meshcat(MeshcatParams(host="localhost", port=0))
    finally:
        logger.setLevel(level)


LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")


def live_meshcat(host: str = "localhost") -> Meshcat:
    """A Meshcat server for a browser to watch, on ``host`` and the first free port from
    7000. The default, localhost, is reachable from this machine only; Meshcat has no
    authentication, so any other host (see :func:`exposure_warning`) shows the scene
    and accepts websocket commands from anyone who can reach it."""
    return Meshcat(MeshcatParams(host=host))


def exposure_warning(host: str) -> str | None:
    """The warning for a Meshcat on ``host``, or ``None`` for a loopback host."""
    if host in LOOPBACK_HOSTS or host.startswith("127."):
        return None
    listens = "every interface" if host in ("*", "0.0.0.0", "::", "") else host
    return (f"Meshcat listens on {listens}, unauthenticated: anyone who can reach it "
            "sees the scene and can send it commands")


def write_html(meshcat: Meshcat, path: Path) -> int:
    """Write ``meshcat``'s scene and published recording as a standalone HTML file that
    plays offline, atomically; return its size in bytes."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = meshcat.StaticHtml().encode("utf-8")
    write_bytes_atomic(path, data)
    return len(data)
