#!/usr/bin/env python3
"""A screenshot of a mocaptensor HTML report (or view) in headless Chromium, offline.

    python3 scripts/report_screenshot.py report.html docs/report.png [--take K]

Needs Debian's ``chromium`` and ``chromium-driver`` and ``selenium`` (``scripts/setup.sh --test``
installs them). The page is opened from its file with the network disabled, paused at a fixed
time, and the window's visible part is saved as PNG. ``tests/python/test_html_report.py`` drives
the browser with the same functions.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import Any

CHROMIUM = ("chromium", "chromium-browser", "google-chrome")
DRIVER = "chromedriver"


def missing_browser() -> str | None:
    """Why the browser cannot run here, or None."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (scripts/setup.sh --test installs it)"
    if not any(shutil.which(c) for c in CHROMIUM):
        return "no chromium on PATH (Debian: apt-get install chromium; scripts/setup.sh --test)"
    if not shutil.which(DRIVER):
        return "no chromedriver on PATH (Debian: apt-get install chromium-driver)"
    return None


def chromium(width: int = 1280, height: int = 1000) -> Any:
    """A headless Chromium WebDriver with its console log kept and the network disabled: every
    host name fails to resolve and the DevTools protocol emulates an offline network."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = next(shutil.which(c) for c in CHROMIUM if shutil.which(c))
    for arg in (
        "--headless=new",
        "--no-sandbox",  # CI runs as root
        "--disable-dev-shm-usage",
        "--disable-gpu",
        "--hide-scrollbars",
        f"--window-size={width},{height}",
        "--host-resolver-rules=MAP * ~NOTFOUND",
        "--proxy-server=127.0.0.1:9",  # nothing listens there: no request leaves the machine
    ):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(shutil.which(DRIVER)), options=options)
    # the page's viewport exactly width x height (the window's size includes its frame)
    driver.execute_cdp_cmd(
        "Emulation.setDeviceMetricsOverride",
        {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
    )
    driver.execute_cdp_cmd("Network.enable", {})
    driver.execute_cdp_cmd(
        "Network.emulateNetworkConditions",
        {"offline": True, "latency": 0, "downloadThroughput": 0, "uploadThroughput": 0},
    )
    return driver


def open_page(driver: Any, html: str | Path, take: int | None = None) -> None:
    """Open the page from its file (``#take=K`` chooses the take shown) and wait until its
    script has run."""
    from selenium.webdriver.support.ui import WebDriverWait

    url = Path(html).resolve().as_uri() + ("" if take is None else f"#take={take}")
    driver.get(url)
    WebDriverWait(driver, 20).until(
        lambda d: d.execute_script("return document.body.dataset.ready") == "1"
    )


def pause_at(driver: Any, phase: float) -> None:
    """Pause the figures at a fraction of their clips (0..1)."""
    driver.execute_script(
        "const play = document.getElementById('play');"
        "if (play.textContent === 'Pause') play.click();"
        "const s = document.getElementById('frame');"
        "s.value = String(Math.round(1000 * arguments[0]));"
        "s.dispatchEvent(new Event('input'));",
        phase,
    )


def screenshot(
    html: str | Path,
    png: str | Path,
    take: int | None = None,
    width: int = 1280,
    height: int = 1000,
    phase: float = 0.4,
) -> Path:
    """Save a screenshot of the page at `html` (paused at `phase`) to `png`."""
    driver = chromium(width, height)
    try:
        open_page(driver, html, take)
        pause_at(driver, phase)
        Path(png).parent.mkdir(parents=True, exist_ok=True)
        if not driver.save_screenshot(str(png)):
            raise RuntimeError(f"{png}: the browser saved no screenshot")
    finally:
        driver.quit()
    return Path(png)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("html", help="the report or view (mocaptensor evaluate --report, view)")
    p.add_argument("png", help="the PNG file to write")
    p.add_argument("--take", type=int, help="the take to show (default: the first mistake)")
    p.add_argument("--width", type=int, default=1280, help="window width (default 1280)")
    p.add_argument("--height", type=int, default=1000, help="window height (default 1000)")
    args = p.parse_args(argv)
    reason = missing_browser()
    if reason:
        print(f"report_screenshot: {reason}", file=sys.stderr)
        return 1
    if not Path(args.html).is_file():
        print(f"report_screenshot: {args.html}: no such file", file=sys.stderr)
        return 1
    print(f"wrote {screenshot(args.html, args.png, args.take, args.width, args.height)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
