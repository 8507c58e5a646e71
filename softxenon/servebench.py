"""``softxenon bench --case serve``: the browser viewer's frame rate, for comparison with
the window's (the bench's ``viewer`` case, in the same run).

A fresh ``softxenon serve`` on the bundled Xenon scene at 800x600 with Phong, and a
headless Chromium (Debian's ``chromium`` and ``chromium-driver``, driven by selenium: what
the test command installs) on its page.  The page holds J, so the light moves and every
frame is new; the frames the page has drawn (``window.softxenon.frames``) over a few
seconds give the frame rate.  The server's own line when it stops gives its render and
encode times: the encode's share is what the browser costs beyond the render.  On Linux,
the CPU time the server and each of Chromium's processes (by type: browser, renderer,
gpu-process, utility) spent over those seconds, per frame drawn, says where the two cores
went.
"""

from __future__ import annotations

import contextlib
import os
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


def cpu_seconds(root: int) -> dict:
    """The CPU seconds (user and system) so far of process ``root`` and its descendants,
    summed by Chromium process type (``--type=``; "browser" without one, "server" for
    ``root`` when it is not Chromium): read from /proc, so {} where there is none."""
    parents = {}
    for name in os.listdir("/proc") if os.path.isdir("/proc") else ():
        stat = _stat(name) if name.isdigit() else None
        if stat is not None:
            parents[int(name)] = stat
    seconds, todo = {}, [root]
    while todo:
        pid = todo.pop()
        todo += [p for p, (ppid, _) in parents.items() if ppid == pid]
        if pid in parents:
            kind = _process_type(pid, root)
            seconds[kind] = seconds.get(kind, 0.0) + parents[pid][1]
    return seconds


def _stat(pid: str):
    """(parent pid, CPU seconds) of a process, or None once it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return int(fields[1]), (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _process_type(pid: int, root: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline") as f:
            line = f.read().replace("\0", " ")  # Chromium rewrites its argv as one string
    except OSError:
        line = ""
    kind = re.search(r"--type=(\S+)", line)
    if kind is not None:
        return kind.group(1)
    if "chrom" in line.split(" ", 1)[0]:
        return "browser" if "chromedriver" not in line.split(" ", 1)[0] else "chromedriver"
    return "server" if pid == root else "other"


@contextlib.contextmanager
def _interruptible_children():
    """Children started here take SIGINT (the server's Ctrl+C, its summary line) even where
    this process ignores it, as a shell's background job does: an ignored signal stays
    ignored across exec, a handled one does not."""
    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    if ignored:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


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
        with _interruptible_children():
            server = subprocess.Popen([sys.executable, "-m", "softxenon", "serve", "--port", "0", "--size", SIZE,
                                       "--shading", "phong"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            address = re.search(r"http://\S+", server.stdout.readline() or "")
            if address is None:
                return dict(error="the server printed no address")
            fps, cpu = _page_rate(driver, address.group(0), seconds, server.pid)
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
                encode_ms=encode_ms, encode_share=encode_ms / render_ms, cpu_ms=cpu)


def _page_rate(driver, address, seconds, server):
    """The page's frames per second while it holds J (a str saying what failed instead),
    and the CPU milliseconds per frame drawn of the server and of each of Chromium's
    process types meanwhile."""
    from selenium.webdriver.common.action_chains import ActionChains

    frames = lambda: driver.execute_script("return window.softxenon && window.softxenon.frames") or 0  # noqa: E731
    driver.get(address)
    if not _wait(lambda: frames() >= 1, 180):  # the first frame may compile the programs
        return "no frame reached the page within 180 s", {}
    browser = driver.service.process.pid  # chromedriver, Chromium's parent
    ActionChains(driver).key_down("j").perform()
    try:
        time.sleep(1.0)  # the hold under way
        f0, t0, c0 = frames(), time.perf_counter(), {**cpu_seconds(server), **cpu_seconds(browser)}
        time.sleep(seconds)
        f1, t1, c1 = frames(), time.perf_counter(), {**cpu_seconds(server), **cpu_seconds(browser)}
    finally:
        ActionChains(driver).key_up("j").perform()
    drawn = max(f1 - f0, 1)
    cpu = {kind: 1000 * (c1[kind] - c0.get(kind, 0.0)) / drawn for kind in c1 if kind not in ("chromedriver", "other")}
    return drawn / (t1 - t0), cpu


def format_serve(s: dict, viewer: dict | None) -> str:
    if "skipped" in s or "error" in s:
        return f"browser viewer (softxenon serve): not measured ({s.get('skipped') or s.get('error')})"
    line = (f"browser viewer (softxenon serve, headless Chromium, local): {s['fps']:.1f} fps at {s['size']}, "
            f"{s['shading']}; {s['format'].upper()} encoding {s['encode_ms']:.1f} ms a frame, "
            f"{100 * s['encode_share']:.0f} % of the render ({s['render_ms']:.1f} ms)")
    window = (viewer or {}).get("phong") or {}
    if "fps" in window:
        line += f"; {100 * s['fps'] / window['fps']:.0f} % of the window's {window['fps']:.1f} fps (this run)"
    cpu = {kind: ms for kind, ms in (s.get("cpu_ms") or {}).items() if ms >= 0.05}
    if cpu:  # the server first, then Chromium's busy process types, busiest first
        kinds = sorted(cpu, key=lambda kind: (kind != "server", -cpu[kind]))
        line += "\n  CPU ms per frame drawn: " + ", ".join(f"{kind} {cpu[kind]:.1f}" for kind in kinds)
    return line
