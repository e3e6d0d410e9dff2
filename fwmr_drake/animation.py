"""Runs with Meshcat: simulate while drawing, record, and export standalone HTML.

The drawing itself is :mod:`fwmr_drake.viz.meshcat`; this module joins it to
:func:`fwmr_drake.diagrams.simulate` through the simulator's ``visualize`` hook.
"""

from __future__ import annotations

import logging
from functools import partial
from pathlib import Path

from pydrake.geometry import Meshcat, MeshcatParams

from fwmr_drake.cases import SimulationConfig
from fwmr_drake.diagrams import Result, simulate
from fwmr_drake.viz.meshcat import FRAME_RATE, add_meshcat, frame_camera


def simulate_with_meshcat(config: SimulationConfig, meshcat: Meshcat,
                          realtime_rate: float = 0.0, frame_rate: float = FRAME_RATE,
                          live: bool = True) -> Result:
    """Simulate ``config`` while drawing it on ``meshcat``, record the run at
    ``frame_rate`` and publish the recording, so that a browser can replay it.

    Args:
        config: the run's configuration.
        meshcat: the Meshcat to draw on; its scene and recording are replaced.
        realtime_rate: the Simulator's target real-time rate; 0 runs as fast as it can.
        frame_rate: recording and visualizer rate [frames/s].
        live: send every frame to connected browsers while simulating; ``False`` only
            records, which is cheaper when nobody watches.
    """
    meshcat.Delete()
    meshcat.DeleteRecording()
    frame_camera(meshcat, config)
    meshcat.StartRecording(frame_rate, set_visualizations_while_recording=live)
    result = simulate(config, visualize=partial(add_meshcat, config=config,
                                                meshcat=meshcat, frame_rate=frame_rate),
                      realtime_rate=realtime_rate)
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


def write_html(meshcat: Meshcat, path: Path) -> int:
    """Write ``meshcat``'s scene and published recording as a standalone HTML file that
    plays offline; return its size in bytes."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = meshcat.StaticHtml().encode("utf-8")
    path.write_bytes(data)
    return len(data)
