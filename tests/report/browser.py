"""Open an HTML file in a real headless Chromium (Debian's package) and read back what it saw."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--hide-scrollbars", "--virtual-time-budget=8000",
]


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def open_in_browser(html: Path, screenshot: Path | None = None, width: int = 1280, height: int = 2400) -> dict:
    """Load ``html``; return the image counts the page's own script recorded after ``load``."""
    exe = chromium()
    if exe is None:
        raise RuntimeError("no chromium on PATH")
    url = Path(html).resolve().as_uri()
    with tempfile.TemporaryDirectory() as profile:
        base = [exe, *FLAGS, f"--user-data-dir={profile}"]
        dom = subprocess.run([*base, "--dump-dom", url], capture_output=True, text=True, timeout=120).stdout
        if screenshot is not None:
            subprocess.run([*base, f"--window-size={width},{height}", f"--screenshot={screenshot}", url],
                           capture_output=True, timeout=120, check=True)
    body = re.search(r"<body([^>]*)>", dom)
    attrs = dict(re.findall(r'(data-[a-z-]+)="([^"]*)"', body.group(1))) if body else {}
    return {
        "images": int(attrs.get("data-images", -1)),
        "broken_images": int(attrs.get("data-broken-images", -1)),
        "title": (re.search(r"<title>(.*?)</title>", dom) or [None, None])[1],
        "dom": dom,
    }
