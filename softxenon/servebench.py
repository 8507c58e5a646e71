"""``softxenon bench --case serve``: the browser viewer's frame rate, for comparison with
the window's (the bench's ``viewer`` case, in the same run).

A fresh ``softxenon serve`` on the bundled Xenon scene at 800x600 with Phong, and a
headless Chromium (Debian's ``chromium`` and ``chromium-driver``, driven by selenium: what
the test command installs) on its page.  The page holds J, so the light moves and every
frame is new; the frames the page has drawn (``window.softxenon.frames``) over a few
seconds give the frame rate.  The server's own line when it stops gives its render and
encode times: the encode's share is what the browser costs beyond the render.
"""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

SIZE, SECONDS = "800x600", 5.0
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1000,800"]
# the line `softxenon serve` prints when it stops (serve/stream.py)
_SUMMARY = re.compile(r"(\d+) frames rendered, ([\d.]+) ms each, (\w+) encoding ([\d.]+) ms more")


def _browser(profile):
    """A headless Chromium, or the reason there is none."""
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver is None:
        return None, "needs Debian's chromium and chromium-driver (scripts/test installs them)"
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        return None, "needs selenium (the test extra)"
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in FLAGS + [f"--user-data-dir={profile}"]:
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(driver), options=options), None


def _wait(condition, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return False


def time_serve(seconds: float = SECONDS) -> dict:
    """Frames per second a local headless Chromium draws from ``softxenon serve`` while a
    key is held, and the server's render and encode times per frame."""
    with tempfile.TemporaryDirectory(prefix="softxenon-bench-chromium-") as profile:
        driver, why = _browser(profile)
        if driver is None:
            return dict(skipped=why)
        server = subprocess.Popen([sys.executable, "-m", "softxenon", "serve", "--port", "0", "--size", SIZE,
                                   "--shading", "phong"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            address = re.search(r"http://\S+", server.stdout.readline() or "")
            if address is None:
                return dict(error="the server printed no address")
            fps = _page_rate(driver, address.group(0), seconds)
        finally:
            driver.quit()
            server.send_signal(signal.SIGINT)
            try:
                _, err = server.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                server.kill()
                _, err = server.communicate()
    if isinstance(fps, str):
        return dict(error=fps)
    summary = _SUMMARY.search(err or "")
    if summary is None:
        return dict(error=(err or "").strip()[-500:] or "no summary from the server")
    render_ms, encode_ms = float(summary.group(2)), float(summary.group(4))
    return dict(fps=fps, size=SIZE, shading="phong", format=summary.group(3).lower(), render_ms=render_ms,
                encode_ms=encode_ms, encode_share=encode_ms / render_ms)


def _page_rate(driver, address, seconds):
    """The page's frames per second while it holds J (a str saying what failed instead)."""
    from selenium.webdriver.common.action_chains import ActionChains

    frames = lambda: driver.execute_script("return window.softxenon && window.softxenon.frames") or 0  # noqa: E731
    driver.get(address)
    if not _wait(lambda: frames() >= 1, 180):  # the first frame may compile the programs
        return "no frame reached the page within 180 s"
    ActionChains(driver).key_down("j").perform()
    try:
        time.sleep(1.0)  # the hold under way
        f0, t0 = frames(), time.perf_counter()
        time.sleep(seconds)
        f1, t1 = frames(), time.perf_counter()
    finally:
        ActionChains(driver).key_up("j").perform()
    return (f1 - f0) / (t1 - t0)


def format_serve(s: dict, viewer: dict | None) -> str:
    if "skipped" in s or "error" in s:
        return f"browser viewer (softxenon serve): not measured ({s.get('skipped') or s.get('error')})"
    line = (f"browser viewer (softxenon serve, headless Chromium, local): {s['fps']:.1f} fps at {s['size']}, "
            f"{s['shading']}; {s['format'].upper()} encoding {s['encode_ms']:.1f} ms a frame, "
            f"{100 * s['encode_share']:.0f} % of the render ({s['render_ms']:.1f} ms)")
    window = (viewer or {}).get("phong") or {}
    if "fps" in window:
        line += f"; {100 * s['fps'] / window['fps']:.0f} % of the window's {window['fps']:.1f} fps (this run)"
    return line
