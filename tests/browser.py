"""Headless Chromium for the display tests: screenshots of Meshcat pages."""

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu",
    "--disable-background-networking", "--disable-component-update",
    "--no-first-run", "--window-size=1000,800",
]


def chromium():
    """The Chromium binary, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(url, out: Path):
    """Renders ``url`` into ``out`` (PNG) after 20 s of wall time (8 s was
    too little for Drake 1.51's live page on a slow day of a 2-vCPU VM: the
    scene had not arrived). (Virtual
    time, --virtual-time-budget, never settles on a live Meshcat page, whose
    websocket stays open, and now and then hangs on a replay too.)"""
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
             "--timeout=20000", f"--screenshot={out}", url],
            check=True, capture_output=True, timeout=120)
    return out


def arm_blue_pixels(png: Path, region=(0.15, 0.85, 0.15, 0.95)):
    """Counts pixels of the PA10's blue joint housings (rgba 0.10 0.30 0.75,
    shaded) inside the fractional region (x0, x1, y0, y1) of the image."""
    import matplotlib.image
    image = matplotlib.image.imread(str(png))[..., :3]
    h, w, _ = image.shape
    x0, x1, y0, y1 = region
    crop = image[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)]
    r, g, b = crop[..., 0], crop[..., 1], crop[..., 2]
    blue = (b > 0.35) & (b > r + 0.25) & (b > g + 0.15)
    return int(np.count_nonzero(blue))
