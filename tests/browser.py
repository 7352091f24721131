"""Headless Chromium for the display tests: screenshots of Meshcat pages."""

import shutil
import subprocess
import tempfile
import time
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
    """Renders ``url`` into ``out`` (PNG). Chromium takes the picture once
    the page has loaded (``--timeout`` only bounds the wait), which on a live
    Meshcat page can be before the websocket has delivered the scene: callers
    that wait for content use :func:`screenshot_until`. (Virtual time,
    --virtual-time-budget, never settles on a live Meshcat page, whose
    websocket stays open.)"""
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
             "--timeout=20000", f"--screenshot={out}", url],
            check=True, capture_output=True, timeout=120)
    return out


def screenshot_until(url, out: Path, shows, deadline_s=120.0):
    """Screenshots ``url`` again until ``shows(png)`` is true or the deadline
    passes; returns the last picture (the caller asserts on it)."""
    stop = time.monotonic() + deadline_s
    while True:
        screenshot(url, out)
        if shows(out) or time.monotonic() > stop:
            return out
        time.sleep(1.0)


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
