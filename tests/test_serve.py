"""softxenon serve's server, with aiohttp's test client instead of a browser: frames arrive
and equal a headless render, backpressure drops frames rather than queueing them, the
token, the three paths, and messages that are not a page's; then the command itself."""

import asyncio
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from aiohttp import WSMsgType, WSServerHandshakeError
from aiohttp.test_utils import TestClient, TestServer

import servekit
from conftest import REPO, takes_ctrl_c
from softxenon.serve.command import url
from softxenon.serve.server import COOKIE, is_loopback, make_app
from softxenon.serve.stream import encode, encode_frame, unpack
from softxenon.viewer.window import window_pixels

TOKEN = "0123456789abcdef"


def run(coroutine, timeout=120):
    return asyncio.run(asyncio.wait_for(coroutine, timeout))


class Serving:
    """The app on aiohttp's test server with the frame loop running, for ``async with``."""

    def __init__(self, token=None, **kw):
        self.session, self.stream = servekit.stream(**kw)
        self.client = TestClient(TestServer(make_app(self.session, self.stream, token)))

    async def __aenter__(self):
        await self.client.start_server()
        self._loop = asyncio.create_task(self.stream.run())
        return self

    async def __aexit__(self, *exc):
        self._loop.cancel()
        await self.client.close()

    async def page(self, **kw):
        """A WebSocket as the page opens it, its hello read."""
        ws = await self.client.ws_connect("/frames", **kw)
        hello = json.loads((await ws.receive(timeout=30)).data)
        assert hello["type"] == "hello" and "KeyW" in hello["codes"]
        return ws


async def next_frame(ws, timeout=60):
    """The next binary message's header and payload (status messages skipped)."""
    while True:
        msg = await ws.receive(timeout=timeout)
        assert msg.type in (WSMsgType.TEXT, WSMsgType.BINARY), msg
        if msg.type == WSMsgType.BINARY:
            return unpack(msg.data)[0], msg.data


async def ack(ws, header):
    await ws.send_str(json.dumps({"type": "ack", "frame": header["frame"]}))


async def key(ws, code, down=True):
    await ws.send_str(json.dumps({"type": "key", "code": code, "down": down}))


async def settle(serving, ws, header, timeout=30):
    """Ack frames until the loop has nothing new to render: the last frame's header."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        await ack(ws, header)
        try:
            header, _ = await next_frame(ws, timeout=0.6)
        except asyncio.TimeoutError:
            return header
    raise AssertionError("the frames did not stop")


# --- frames ---------------------------------------------------------------------------------

def test_the_first_frame_is_the_headless_render_exactly_with_lossless():
    async def main():
        async with Serving(lossless=True) as s:
            ws = await s.page()
            header, payload = await next_frame(ws)
            assert header == {"type": "frame", "frame": 1, "format": "png",
                              "width": servekit.SIZE[0], "height": servekit.SIZE[1]}
            _, image = servekit.decode(payload)
            assert np.array_equal(image, servekit.headless(s.session.state))
    run(main())


def test_jpeg_frames_are_the_render_within_jpegs_error():
    async def main():
        async with Serving(lossless=False, quality=90) as s:
            ws = await s.page()
            header, payload = await next_frame(ws)
            assert header["format"] == "jpeg" and unpack(payload)[1][:2] == b"\xff\xd8"  # a JPEG's SOI
            _, image = servekit.decode(payload)
            expected = servekit.headless(s.session.state).astype(float)
            mse = np.mean((image - expected) ** 2)
            # quality 90 with 4:2:0 chroma on a star field at 96x72: 30 dB or better
            assert 10 * np.log10(255 ** 2 / mse) > 30
    run(main())


@pytest.mark.parametrize("lossless", [False, True])
def test_a_frame_encodes_as_its_rgb_image_does(lossless):
    # the window's form (top-down BGRA) read as it is: the same file, byte for byte, as
    # the RGB image; rows and columns all differ, and the alpha is not 255
    rng = np.random.default_rng(21)
    image = rng.integers(0, 256, (37, 53, 3), dtype=np.uint8)
    frame = window_pixels(image)
    frame[..., 3] = rng.integers(0, 256, frame.shape[:2])
    assert encode_frame(frame, lossless) == encode(image, lossless)


def test_a_held_key_streams_frames_and_they_stop_when_it_is_let_go():
    async def main():
        async with Serving() as s:
            ws = await s.page()
            header, _ = await next_frame(ws)
            z = s.session.state.position[2]
            await key(ws, "KeyW")
            numbers = []
            for _ in range(4):
                await ack(ws, header)
                header, _ = await next_frame(ws)
                numbers.append(header["frame"])
            await key(ws, "KeyW", down=False)
            last = await settle(s, ws, header)
            assert numbers == sorted(numbers) and len(set(numbers)) == 4
            assert s.session.state.position[2] < z  # forward is -z in the Xenon scene
            frames = s.stream.frames
            await asyncio.sleep(0.6)
            assert s.stream.frames == frames == last["frame"]  # nothing changes: nothing rendered
    run(main())


def test_backpressure_a_page_that_does_not_ack_gets_no_more_frames_then_the_newest():
    async def main():
        async with Serving() as s:
            slow, fast = await s.page(), await s.page()
            await next_frame(slow)  # frame 1: never acked until the end
            header, _ = await next_frame(fast)
            await key(fast, "KeyW")
            for _ in range(5):
                await ack(fast, header)
                header, _ = await next_frame(fast)
            await key(fast, "KeyW", down=False)
            last = await settle(s, fast, header)
            assert last["frame"] >= 6
            with pytest.raises(asyncio.TimeoutError):
                await next_frame(slow, timeout=0.5)  # frames 2..: dropped for it, not queued
            await ack(slow, {"frame": 1})
            newest, _ = await next_frame(slow)
            assert newest["frame"] == last["frame"]  # the newest, none of those in between
    run(main())


def test_a_second_page_sees_the_same_frame_and_state():
    async def main():
        async with Serving() as s:
            one = await s.page()
            header, _ = await next_frame(one)
            await key(one, "KeyD")
            await asyncio.sleep(0.3)
            await key(one, "KeyD", down=False)
            last = await settle(s, one, header)
            two = await s.page()
            header2, payload2 = await next_frame(two)
            assert header2["frame"] == last["frame"]
            _, image = servekit.decode(payload2)
            assert np.array_equal(image, servekit.headless(s.session.state))
    run(main())


def test_p_sends_that_page_a_png_screenshot_of_the_frame():
    async def main():
        async with Serving(lossless=False) as s:
            ws = await s.page()
            await next_frame(ws)
            await key(ws, "KeyP")
            header, payload = await next_frame(ws)
            assert header["type"] == "screenshot" and header["name"].startswith("softxenon-")
            assert header["name"].endswith(".png")
            _, image = servekit.decode(payload)
            assert np.array_equal(image, servekit.headless(s.session.state))  # no readout on it
    run(main())


def test_the_readout_comes_as_status_messages():
    async def main():
        async with Serving() as s:
            ws = await s.page()
            await key(ws, "KeyH")
            while True:
                msg = await ws.receive(timeout=30)
                if msg.type == WSMsgType.TEXT:
                    status = json.loads(msg.data)
                    if status.get("help"):
                        break
            assert status["type"] == "status" and "Phong [F]" in status["readout"]
            assert "selected: ambient [KP1]" in status["readout"] and status["clients"] == 1
    run(main())


async def next_text(ws, kind, timeout=60, until=lambda message: True):
    """The next text message of type ``kind`` that ``until`` accepts (frames acked on the way)."""
    end = time.monotonic() + timeout
    while True:
        msg = await ws.receive(timeout=max(end - time.monotonic(), 0.01))
        if msg.type == WSMsgType.BINARY:
            header = unpack(msg.data)[0]
            if header["type"] == "frame":
                await ack(ws, header)
            continue
        assert msg.type == WSMsgType.TEXT, msg
        message = json.loads(msg.data)
        if message["type"] == kind and until(message):
            return message


def test_v_shows_the_depth_view_as_softxenon_render_view_depth_draws_it():
    async def main():
        async with Serving(lossless=True) as s:
            ws = await s.page()
            header, _ = await next_frame(ws)
            await key(ws, "KeyV")
            await key(ws, "KeyV", down=False)
            await ack(ws, header)
            header, payload = await next_frame(ws)
            state = s.session.state
            assert state.view == "depth" and header["frame"] == 2
            _, image = servekit.decode(payload)
            assert np.array_equal(image, servekit.headless(state, view="depth"))
            assert not np.array_equal(image, servekit.headless(state))  # not the shaded frame
            status = await next_text(ws, "status", until=lambda m: "view: depth [V]" in (m["readout"] or ""))
            assert "Phong [F]" in status["readout"]
    run(main())


ASTEROID = (24, 39)  # a pixel of the Xenon scene's brown asteroid at 96x72 (one object's fragments)


def test_a_click_shows_the_pixels_history_and_its_colour_is_the_frames():
    async def main():
        async with Serving(lossless=True) as s:
            ws = await s.page()
            header, payload = await next_frame(ws)
            _, frame = servekit.decode(payload)
            x, y = ASTEROID
            await ws.send_str(json.dumps({"type": "click", "x": x, "y": y}))
            shown = await next_text(ws, "inspection", until=lambda m: m["pixel"] is not None)
            history = shown["history"]
            assert shown["pixel"] == [x, y] == history["pixel"] and s.session.state.inspect == (x, y)
            assert shown["text"].startswith(f"pixel {x},{y}: ")
            assert history["winner"]["object"] == "asteroid_big"  # over the star field behind it
            assert history["winner"]["colour"] == history["image_colour"] == frame[y, x].tolist()
            await ws.send_str(json.dumps({"type": "click", "x": x, "y": y}))  # the same pixel: hidden
            hidden = await next_text(ws, "inspection")
            assert hidden == {"type": "inspection", "pixel": None} and s.session.state.inspect is None
    run(main())


def test_a_malformed_click_is_dropped_with_one_log_line(capfd):
    async def main():
        async with Serving() as s:
            ws = await s.page()
            await next_frame(ws)
            capfd.readouterr()
            w, h = servekit.SIZE
            for x, y in ((w, 0), (0, h), (-1, 5), (1.5, 2), ("3", 2), (True, 2), (None, 2)):
                await ws.send_str(json.dumps({"type": "click", "x": x, "y": y}))
            await ws.send_str(json.dumps({"type": "click", "x": w - 1, "y": h - 1}))  # the corner: fine
            shown = await next_text(ws, "inspection", until=lambda m: m["pixel"] is not None)
            assert shown["pixel"] == [w - 1, h - 1]
            return capfd.readouterr().err
    err = run(main())
    lines = [line for line in err.splitlines() if "dropped a message" in line]
    assert len(lines) == 7, err
    assert all("outside the frame" in line for line in lines[:3]), lines
    assert all("x is not a whole number" in line for line in lines[3:]), lines


# --- messages that are not a page's, and pages that go away -------------------------------

def test_a_bad_message_is_dropped_with_one_log_line_and_the_connection_stays(capfd):
    async def main():
        async with Serving() as s:
            ws = await s.page()
            header, _ = await next_frame(ws)
            capfd.readouterr()
            await ws.send_str("garbage")
            await ws.send_str(json.dumps({"type": "key", "code": "KeyW", "down": "yes"}))
            await ws.send_str("x" * 20000)
            await ws.send_bytes(b"\x00" * 100)
            await ack(ws, header)
            await key(ws, "KeyF")
            while s.session.state.shading != "gouraud":
                await asyncio.sleep(0.05)
            return capfd.readouterr().err
    err = run(main())
    lines = [line for line in err.splitlines() if "dropped a message" in line]
    assert len(lines) == 4, err
    assert "not JSON" in lines[0] and "down is not true or false" in lines[1]
    assert "20000 characters" in lines[2] and "binary" in lines[3]


def test_a_page_that_vanishes_mid_frame_costs_nothing_and_lets_go_of_its_keys():
    async def main():
        async with Serving() as s:
            gone = await s.page()
            stays = await s.page()
            header, _ = await next_frame(stays)
            await key(gone, "KeyW")
            await key(gone, "KeyA")
            while "W" not in s.session.state.held:
                await asyncio.sleep(0.01)
            gone._response.connection.transport.abort()  # no close frame: the link just breaks
            while len(s.session.clients) != 1:
                await asyncio.sleep(0.01)
            assert s.session.state.held == set() and set(s.stream.listeners) == set(s.session.clients)
            last = await settle(s, stays, header)
            await key(stays, "KeyD")
            header, _ = await next_frame(stays)
            assert header["frame"] > last["frame"]  # still serving
    run(main())


# --- safety ---------------------------------------------------------------------------------

def test_only_the_page_its_script_and_the_frames_are_served():
    async def main():
        async with Serving() as s:
            c = s.client
            page = await c.get("/")
            assert page.status == 200 and page.content_type == "text/html"
            assert '<script src="viewer.js">' in await page.text()
            assert page.headers["Cache-Control"] == "no-store"
            script = await c.get("/viewer.js")
            assert script.status == 200 and script.content_type == "text/javascript"
            for path in ("/page.html", "/index.html", "/favicon.ico", "/softxenon/serve/page.html",
                         "/../pyproject.toml", "/%2e%2e/pyproject.toml", "/viewer.js/", "/frames/x",
                         "/static/viewer.js", "/session.py"):
                r = await c.get(path)
                assert r.status == 404, path
            assert (await c.post("/", data=b"x")).status == 405
            assert (await c.get("/frames")).status >= 400  # not a WebSocket handshake
    run(main())


def test_the_page_loads_nothing_from_elsewhere():
    """It works offline: no address in the page or its script but the server's own."""
    from importlib import resources

    page, script = (resources.files("softxenon.serve").joinpath(n).read_text() for n in ("page.html", "viewer.js"))
    assert re.findall(r'(?:src|href)="([^"]*)"', page) == ["data:,", "viewer.js"]
    for text in (page, script):
        assert not re.search(r"https?://|@import|url\(", text)
    assert re.findall(r'"(wss?://)"', script) == ["wss://", "ws://"]  # to location.host


def test_a_token_is_required_when_given():
    async def main():
        async with Serving(token=TOKEN) as s:
            c = s.client
            for path in ("/", "/viewer.js", f"/?token={TOKEN[:-1]}", "/?token="):
                assert (await c.get(path)).status == 403, path
            with pytest.raises(WSServerHandshakeError) as refused:
                await c.ws_connect("/frames")
            assert refused.value.status == 403
            with pytest.raises(WSServerHandshakeError):
                await c.ws_connect("/frames?token=wrong")
            page = await c.get(f"/?token={TOKEN}")
            assert page.status == 200 and page.cookies[COOKIE].value == TOKEN
            assert page.cookies[COOKIE]["httponly"] and page.cookies[COOKIE]["samesite"] == "Strict"
            assert (await c.get("/viewer.js")).status == 200  # the cookie, as the page's script
            ws = await s.page()  # the cookie too
            await next_frame(ws)
            c.session.cookie_jar.clear()
            ws = await s.page(params={"token": TOKEN})  # as viewer.js connects
            await next_frame(ws)
    run(main())


def test_without_a_token_only_loopback_host_names_are_served():
    """Bound to loopback: a page reached under another name (DNS rebinding) is refused."""
    async def main():
        async with Serving() as s:
            for host, status in (("localhost:8080", 200), ("127.0.0.1", 200), ("[::1]:80", 200),
                                 ("evil.example:8080", 403), ("10.0.0.1", 403)):
                r = await s.client.get("/", headers={"Host": host})
                assert r.status == status, host
    run(main())


def test_a_websocket_from_another_site_is_refused():
    async def main():
        async with Serving() as s:
            host = f"{s.client.host}:{s.client.port}"
            with pytest.raises(WSServerHandshakeError) as refused:
                await s.client.ws_connect("/frames", origin="http://evil.example")
            assert refused.value.status == 403
            ws = await s.page(origin=f"http://{host}")
            await next_frame(ws)
    run(main())


@pytest.mark.parametrize("host,loopback", [
    ("127.0.0.1", True), ("127.1.2.3", True), ("::1", True), ("[::1]", True), ("localhost", True),
    ("0.0.0.0", False), ("::", False), ("192.168.1.5", False), ("example.com", False), ("", False),
])
def test_which_hosts_count_as_loopback(host, loopback):
    assert is_loopback(host) == loopback


def test_the_printed_url_carries_the_token_and_names_the_machine_for_any_address():
    assert url("127.0.0.1", 8080, None) == "http://127.0.0.1:8080/"
    assert url("::1", 8080, None) == "http://[::1]:8080/"
    assert url("0.0.0.0", 9000, "abc") == f"http://{socket.gethostname()}:9000/?token=abc"


# --- the command ------------------------------------------------------------------------------

def _env():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _softxenon(*args):
    return subprocess.run([sys.executable, "-m", "softxenon", *args], capture_output=True, text=True,
                          timeout=120, env=_env(), cwd=REPO)


@pytest.mark.parametrize("args,says", [
    (["--quality", "0"], "--quality must be between 1 and 95, not 0"),
    (["--quality", "50", "--lossless"], "not allowed with argument"),
    (["--port", "70000"], "--port must be between 0 and 65535"),
    (["no-such-scene.toml"], "no-such-scene.toml"),
])
def test_command_line_mistakes_are_one_line(args, says):
    p = _softxenon("serve", *args)
    assert p.returncode == 2 and says in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_a_port_in_use_is_one_line():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        p = _softxenon("serve", "--port", str(port), "--size", "32x24")
    assert p.returncode == 2, p.stderr
    assert f"cannot listen on 127.0.0.1:{port}" in p.stderr and "Traceback" not in p.stderr


def test_the_viewer_without_a_display_points_to_serve():
    p = _softxenon("view")
    assert p.returncode == 2 and "softxenon serve" in p.stderr and "softxenon render" in p.stderr


@pytest.mark.slow
def test_ctrl_c_stops_the_server_with_130_and_no_traceback():
    proc = subprocess.Popen([sys.executable, "-m", "softxenon", "serve", "--port", "0", "--size", "32x24"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(), cwd=REPO,
                            preexec_fn=takes_ctrl_c)
    try:
        line = proc.stdout.readline()
        assert line.startswith("softxenon: serving the viewer at http://127.0.0.1:"), line
        address = line.split(" at ")[1].split()[0]

        async def connected():  # a page connected and a frame taken: Ctrl+C mid-session
            from aiohttp import ClientSession
            async with ClientSession() as http:
                ws = await http.ws_connect(address + "frames")
                await next_frame(ws)
                await key(ws, "KeyW")
                proc.send_signal(signal.SIGINT)
                while not ws.closed:
                    await ws.receive(timeout=30)
                return ws.close_code
        assert run(connected()) == 1001  # told the server went away
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Error" not in err, err
