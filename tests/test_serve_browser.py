"""softxenon serve in a real browser: Debian's Chromium, headless, driven by selenium with
real key and wheel events.  The server runs in this process (tests/servekit.py) so the
test can read its state and render that state headless; the canvas, read back with
toDataURL, must equal that render exactly (--lossless frames).

Chromium runs as the workplace's notes say it must here, as root: --no-sandbox, and no
background networking (the network is closed).  Skipped only where the chromium or
chromedriver binary is missing (scripts/test installs both)."""

import base64
import io
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import servekit
from softxenon.viewer import controls

pytestmark = [pytest.mark.browser, pytest.mark.slow]

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
if CHROMIUM is None or DRIVER is None:
    pytest.skip("needs Debian's chromium and chromium-driver (scripts/test installs them)", allow_module_level=True)

from selenium import webdriver  # noqa: E402 - after the skip: only where a browser is
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.actions.wheel_input import ScrollOrigin  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1000,800"]
HOLD = 0.4  # seconds a key is held


@pytest.fixture(scope="module")
def profile():
    with tempfile.TemporaryDirectory(prefix="softxenon-chromium-") as d:
        yield Path(d)


@pytest.fixture
def browser(profile, tmp_path):
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tempfile.mkdtemp(dir=profile)}")  # a fresh one each time
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    driver.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(tmp_path)})
    try:
        yield driver
    finally:
        driver.quit()


@pytest.fixture
def server():
    s = servekit.Threaded(size=(160, 120), lossless=True)
    try:
        yield s
    finally:
        s.stop()


def wait_for(condition, timeout=60, what="the page"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def page_frames(driver) -> dict:
    return driver.execute_script("return window.softxenon")


def canvas_pixels(driver) -> np.ndarray:
    url = driver.execute_script("return document.getElementById('frame').toDataURL('image/png')")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB"))


def settled(driver, server):
    """Until the loop renders no more and the page shows its newest frame: that frame's number."""
    def quiet():
        before = server.call(lambda: server.stream.frames)
        time.sleep(0.4)
        after = server.call(lambda: server.stream.frames)
        return after if before == after and page_frames(driver)["frame"] == after else None
    return wait_for(quiet, what="the frames to settle")


def hold(driver, *keys):
    actions = ActionChains(driver)
    for k in keys:
        actions.key_down(k)
    actions.pause(HOLD)
    for k in reversed(keys):
        actions.key_up(k)
    actions.perform()


def test_the_page_drives_the_viewer_with_real_keys_and_shows_its_frames(browser, server):
    browser.get(server.url)
    wait_for(lambda: page_frames(browser)["frames"] >= 1, what="the first frame")
    first = server.snapshot()
    assert np.array_equal(canvas_pixels(browser), servekit.headless(first, (160, 120)))

    hold(browser, Keys.NUMPAD1, "r", Keys.ARROW_DOWN)           # the report's chord
    hold(browser, "w")
    canvas = browser.find_element(By.ID, "frame")
    ActionChains(browser).scroll_from_origin(ScrollOrigin.from_element(canvas), 0, -200).perform()
    ActionChains(browser).key_down("f").key_up("f").perform()
    wait_for(lambda: server.snapshot().shading == "gouraud", what="F")
    settled(browser, server)
    state = server.snapshot()

    # the keys did what the control scheme says, as the window's (tests/test_controls.py)
    assert state.selected == "ambient" and state.held == set()
    red = state.light_ambient[0]
    assert 1.0 - 1.5 * HOLD * controls.COLOUR_RATE < red < 1.0 and state.light_ambient[1:] == (1.0, 1.0)
    moved = [p - q for p, q in zip(state.position, first.position)]
    forward = first.hfront()
    assert np.dot(moved, forward) > 0.5 * HOLD * first.speed and abs(moved[1]) < 1e-9
    assert state.fov == first.fov - 2.0  # two notches up
    # and the canvas is exactly what softxenon render draws for that state (not the first's)
    final = canvas_pixels(browser)
    assert np.array_equal(final, servekit.headless(state, (160, 120)))
    assert np.any(final != servekit.headless(first, (160, 120)))

    text = browser.find_element(By.ID, "readout").text
    assert "Gouraud [F]" in text and f"light ambient: {red:.2f} 1.00 1.00" in text
    assert "fps" in browser.find_element(By.ID, "link").text


def test_a_jpeg_frame_is_drawn_as_libjpeg_turbo_decodes_it(browser):
    # the canvas against Pillow's decoding of the frame sent (libjpeg-turbo too, its chroma
    # upsampled smoothly): a decoder that upsampled it coarsely would be off by tens of
    # levels at the stars' edges, and by more than a level on average
    s = servekit.Threaded(size=(160, 120), lossless=False)
    try:
        browser.get(s.url)
        wait_for(lambda: page_frames(browser)["frames"] >= 1, what="the first frame")
        shown, sent = canvas_pixels(browser), servekit.decode(s.call(lambda: s.stream.latest.payload))[1]
    finally:
        s.stop()
    diff = np.abs(shown.astype(int) - sent)
    assert diff.mean() < 0.25 and diff.max() <= 8


def test_a_second_page_sees_the_same_frame_and_bad_clients_leave_it_serving(browser, server):
    browser.get(server.url)
    wait_for(lambda: page_frames(browser)["frames"] >= 1, what="the first frame")
    first = browser.current_window_handle
    hold(browser, "d")
    number = settled(browser, server)
    mine = canvas_pixels(browser)

    browser.switch_to.new_window("tab")
    browser.get(server.url)
    wait_for(lambda: page_frames(browser)["frame"] == number, what="the second page's frame")
    assert np.array_equal(canvas_pixels(browser), mine)
    assert server.call(lambda: len(server.session.clients)) == 2

    # a garbage message from a page, then a connection dropped mid-session
    browser.execute_script("""
        const ws = new WebSocket("ws://" + location.host + "/frames");
        ws.onopen = () => { ws.send("garbage"); ws.send(JSON.stringify({type: "key", code: "KeyW", down: true}));
                            setTimeout(() => ws.close(), 50); };""")
    time.sleep(1.0)
    browser.close()  # the second page goes away while holding nothing
    browser.switch_to.window(first)
    wait_for(lambda: server.call(lambda: len(server.session.clients)) == 1, what="the pages to go")
    assert server.snapshot().held == set()  # the W of the dropped connection was let go

    hold(browser, "a")
    later = settled(browser, server)
    assert later > number
    assert np.array_equal(canvas_pixels(browser), servekit.headless(server.snapshot(), (160, 120)))


def test_p_downloads_a_screenshot(browser, server, tmp_path):
    browser.get(server.url)
    wait_for(lambda: page_frames(browser)["frames"] >= 1, what="the first frame")
    ActionChains(browser).key_down("p").key_up("p").perform()
    shot = wait_for(lambda: [p for p in tmp_path.glob("softxenon-*.png")], what="the download")[0]
    time.sleep(0.3)  # the file is renamed into place when complete
    image = np.asarray(Image.open(shot).convert("RGB"))
    assert np.array_equal(image, canvas_pixels(browser))


def test_beyond_loopback_the_page_needs_the_token(browser):
    token = "f00dfeedf00dfeed"
    s = servekit.Threaded(token=token, size=(64, 48))
    try:
        bare = s.url.split("?")[0]
        browser.get(bare)
        assert "no token or a wrong one" in browser.find_element(By.TAG_NAME, "body").text
        assert s.call(lambda: len(s.session.clients)) == 0
        browser.get(s.url)  # the URL the server printed, with ?token=
        wait_for(lambda: page_frames(browser)["frames"] >= 1, what="the first frame")
        browser.delete_all_cookies()
        browser.get(bare)
        assert "no token or a wrong one" in browser.find_element(By.TAG_NAME, "body").text
    finally:
        s.stop()


def test_v_shows_the_depth_view_and_a_click_shows_the_pixels_history(browser, server):
    browser.get(server.url)
    wait_for(lambda: page_frames(browser)["frames"] >= 1, what="the first frame")
    ActionChains(browser).key_down("v").key_up("v").perform()
    wait_for(lambda: server.snapshot().view == "depth", what="V")
    settled(browser, server)
    state = server.snapshot()
    assert np.array_equal(canvas_pixels(browser), servekit.headless(state, (160, 120), view="depth"))
    assert "view: depth [V]" in browser.find_element(By.ID, "readout").text

    # a left click 40 CSS pixels left of the canvas's centre and 5 below (the page shows it
    # unscaled, 160x120): frame pixel (40, 65), on the big asteroid
    canvas = browser.find_element(By.ID, "frame")
    ActionChains(browser).move_to_element_with_offset(canvas, -40, 5).click().perform()
    shown = wait_for(lambda: (page_frames(browser)["inspection"] or {}).get("pixel"), what="the history")
    assert shown == [40, 65] and server.snapshot().inspect == (40, 65)
    history = page_frames(browser)["inspection"]["history"]
    shaded = servekit.headless(state, (160, 120))  # under a view, the shaded image's pixel
    assert history["winner"]["object"] == "asteroid_big"
    assert history["winner"]["colour"] == shaded[65, 40].tolist()
    box = browser.find_element(By.ID, "inspect")
    assert box.is_displayed() and box.text.startswith("x\npixel 40,65: ")
    assert browser.find_element(By.ID, "mark").is_displayed()
    browser.find_element(By.ID, "close").click()
    wait_for(lambda: server.snapshot().inspect is None, what="the close button")
    wait_for(lambda: not box.is_displayed(), what="the history to hide")
