"""Inline displays for Jupyter: Drake diagrams as SVG, Meshcat scenes as HTML, and the
paper-versus-ours table of a case as Markdown.

Needs IPython (the ``test`` extra brings it with ipykernel).
"""

from __future__ import annotations

import html

from IPython.display import HTML, SVG, Markdown
from pydrake.geometry import Meshcat

from fwmr_drake.core.cases import CASES
from fwmr_drake.viz.diagram import diagram_svg
from fwmr_drake.viz.tables import (PAPER_COMPARISON_HEADER, markdown_table,
                                   paper_comparison_rows)


def diagram_display(diagram, max_depth: int = 1) -> SVG:
    """The diagram's Graphviz rendering, for ``display``."""
    return SVG(diagram_svg(diagram, max_depth))


def meshcat_display(meshcat: Meshcat, height: int = 480) -> HTML:
    """Meshcat's scene and published recording as a self-contained inline frame that
    plays without the server (the same HTML as ``write_html``)."""
    page = html.escape(meshcat.StaticHtml(), quote=True)
    return HTML(f'<div><iframe srcdoc="{page}" style="width: 100%; height: {height}px; '
                f'border: none"></iframe></div>')


def paper_comparison_display(finite, asymptotic) -> Markdown:
    """A case's finite-time and asymptotic :class:`~fwmr_drake.core.results.Result` beside
    the paper's table, as ``summary.md`` shows them, for ``display``."""
    paper = CASES[finite.config.case].paper
    rows = paper_comparison_rows(finite.metrics, asymptotic.metrics, paper)
    return Markdown("\n".join(markdown_table(PAPER_COMPARISON_HEADER, rows)))
