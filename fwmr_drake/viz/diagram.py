"""Drake diagrams rendered by Graphviz (the ``dot`` program)."""

from __future__ import annotations

import shutil
import subprocess


def render_graphviz(dot_source: str, fmt: str = "svg") -> bytes:
    """Render Graphviz ``dot_source`` (for example ``diagram.GetGraphvizString()``) with
    the ``dot`` program to ``fmt`` (``svg``, ``png``, ...).

    Raises:
        FileNotFoundError: Graphviz is not installed.
    """
    dot = shutil.which("dot")
    if dot is None:
        raise FileNotFoundError("Graphviz's dot program is not on PATH "
                                "(Debian: apt-get install graphviz)")
    completed = subprocess.run([dot, f"-T{fmt}"], input=dot_source.encode(),
                               capture_output=True, check=True, timeout=60)
    return completed.stdout


def diagram_svg(diagram, max_depth: int = 1) -> str:
    """The SVG of a Drake ``diagram``, its subsystems drawn to ``max_depth`` levels."""
    return render_graphviz(diagram.GetGraphvizString(max_depth=max_depth)).decode()
