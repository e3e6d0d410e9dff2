"""Draw the README's figures: ``python docs/make_figures.py [--out DIR | --update-docs]``.

By default they go to a new temporary folder (printed), so that a look at them changes
no tracked file; ``--out DIR`` writes them to DIR, ``--update-docs`` over the tracked
ones in ``docs/``:

* ``docs/case1_pose_errors.png``: the pose errors of Case 1, as every run's
  ``pose_errors.png``;
* ``docs/closed_loop.svg``: the Case 1 closed loop, drawn by Graphviz from Drake's
  ``GetGraphvizString`` (needs ``dot``).
* ``docs/meshcat_case2.png``: the Case 2 animation, exported to standalone HTML and
  photographed in headless Chromium (needs ``chromium``).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from fwmr_drake.app.animation import offline_meshcat, simulate_with_meshcat, write_html
from fwmr_drake.app.outputs import save_figure
from fwmr_drake.core.cases import case_config
from fwmr_drake.drake.diagrams import build_closed_loop, simulate
from fwmr_drake.viz.browser import screenshot
from fwmr_drake.viz.diagram import diagram_svg
from fwmr_drake.viz.plots import result_figures

DOCS = Path(__file__).resolve().parent
FIGURES = ("case1_pose_errors.png", "closed_loop.svg", "meshcat_case2.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    target = parser.add_mutually_exclusive_group()
    target.add_argument("--out", type=Path, metavar="DIR", help="write the figures to DIR")
    target.add_argument("--update-docs", action="store_true",
                        help=f"overwrite the tracked figures in {DOCS}")
    args = parser.parse_args()
    out = DOCS if args.update_docs else args.out or Path(tempfile.mkdtemp(prefix="figures-"))
    out.mkdir(parents=True, exist_ok=True)
    save_figure(result_figures(simulate(case_config("case1")))["pose_errors"],
                out / "case1_pose_errors.png")
    diagram = build_closed_loop(case_config("case1")).diagram
    diagram.set_name("closed_loop")
    (out / "closed_loop.svg").write_text(diagram_svg(diagram))
    meshcat = offline_meshcat()
    simulate_with_meshcat(case_config("case2"), meshcat, live=False)
    with tempfile.TemporaryDirectory() as folder:
        html = Path(folder) / "case2.html"
        write_html(meshcat, html)
        screenshot(html, out / "meshcat_case2.png", size=(1000, 560))
    print(f"wrote {', '.join(str(out / name) for name in FIGURES)}")


if __name__ == "__main__":
    main()
