"""Screenshots of exported Meshcat HTML in headless Chromium (software WebGL)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    """The path of a Chromium executable on ``PATH``, or ``None``."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(html: Path, png: Path, size: tuple[int, int] = (800, 600),
               chromium: str | None = None, virtual_time_ms: int = 15000,
               timeout: float = 120.0) -> Path:
    """Open ``html`` in headless Chromium, let it load and play for ``virtual_time_ms`` of
    virtual time, and save a screenshot to ``png``.

    WebGL runs on SwiftShader (no GPU needed), and every call uses a fresh profile
    directory, so runs do not share state.

    Args:
        html: the HTML file to open.
        png: where to write the screenshot.
        size: window size (width, height) in pixels.
        chromium: the browser executable; found on ``PATH`` by default.
        virtual_time_ms: virtual time Chromium grants the page before the screenshot.
        timeout: wall-clock limit for the browser [s].

    Raises:
        FileNotFoundError: no Chromium is installed.
        RuntimeError: Chromium failed or wrote no screenshot.
    """
    chromium = chromium or find_chromium()
    if chromium is None:
        raise FileNotFoundError(f"no Chromium found (tried {', '.join(CHROMIUM_NAMES)})")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        command = [chromium, "--headless", "--no-sandbox", "--disable-gpu",
                   "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                   "--disable-background-networking", "--disable-component-update",
                   "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
                   f"--window-size={size[0]},{size[1]}",
                   f"--virtual-time-budget={virtual_time_ms}", f"--screenshot={png}",
                   Path(html).resolve().as_uri()]
        completed = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    if completed.returncode != 0 or not png.exists():
        raise RuntimeError(f"Chromium failed (exit {completed.returncode}): "
                           f"{completed.stderr[-2000:]}")
    return png
