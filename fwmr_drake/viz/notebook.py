"""Inline displays for Jupyter: Drake diagrams as SVG and Meshcat scenes as HTML.

Needs IPython (the ``test`` extra brings it with ipykernel).
"""

from __future__ import annotations

import html

from IPython.display import HTML, SVG
from pydrake.geometry import Meshcat

from fwmr_drake.viz.diagram import diagram_svg


def diagram_display(diagram, max_depth: int = 1) -> SVG:
    """The diagram's Graphviz rendering, for ``display``."""
    return SVG(diagram_svg(diagram, max_depth))


def meshcat_display(meshcat: Meshcat, height: int = 480) -> HTML:
    """Meshcat's scene and published recording as a self-contained inline frame that
    plays without the server (the same HTML as ``write_html``)."""
    page = html.escape(meshcat.StaticHtml(), quote=True)
    return HTML(f'<div><iframe srcdoc="{page}" style="width: 100%; height: {height}px; '
                f'border: none"></iframe></div>')
