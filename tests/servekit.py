"""softxenon serve inside a test: the bundled scene at a small size behind a Stream and the
aiohttp application, in this process, so that a test can read the shared state and render
it headless to compare with what a page got."""

from __future__ import annotations

import asyncio
import io
import socket
import threading

import numpy as np
from PIL import Image

from softxenon.render import Renderer
from softxenon.scene import DEFAULT_SCENE, load_scene, prepare
from softxenon.serve.server import make_app
from softxenon.serve.session import Session
from softxenon.serve.stream import Stream, unpack
from softxenon.shaders import BUILTIN
from softxenon.viewer import controls

SIZE = (96, 72)
RENDERER = Renderer()  # one for every test's server: its kernels load once


class Loaded:
    """A scene load that is over (softxenon.viewer.loading.SceneLoad's interface)."""
    loading = False

    def __init__(self, scene, draws):
        self._result = scene, draws

    def text(self):
        return ""

    def stop_listening(self):
        pass

    def result(self):
        return self._result


def stream(size=SIZE, lossless=True, quality=90, speed=None):
    scene = load_scene(DEFAULT_SCENE).with_options(size=size)
    session = Session()
    return session, Stream(session, RENDERER, Loaded(scene, prepare(scene, RENDERER.resources)),
                           speed=speed, lossless=lossless, quality=quality)


def headless(state: controls.ViewerState, size=SIZE, view=None) -> np.ndarray:
    """What ``softxenon render`` (``--view VIEW``) draws for this state: a fresh scene,
    draws and renderer."""
    from softxenon.views import render_view

    scene = load_scene(DEFAULT_SCENE).with_options(size=size)
    draws = prepare(scene)
    controls.apply_to_scene(state, scene, draws)
    if view is not None:
        return render_view(scene, view, Renderer(), draws=draws).image
    return Renderer().render(scene, program=BUILTIN[state.shading], draws=draws)


def decode(payload: bytes) -> tuple[dict, np.ndarray]:
    """A frame message's header and its pixels (top-down RGB)."""
    header, data = unpack(payload)
    return header, np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Threaded:
    """The server on a real port of 127.0.0.1, its event loop in a thread of its own (for
    a browser).  ``snapshot()`` is the shared state, read on that loop."""

    def __init__(self, token=None, **kw):
        from aiohttp import web

        self.session, self.stream = stream(**kw)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/" + (f"?token={token}" if token else "")
        self.loop = asyncio.new_event_loop()
        self._started = threading.Event()
        self._runner = web.AppRunner(make_app(self.session, self.stream, token), access_log=None,
                                     handle_signals=False, shutdown_timeout=1.0)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not self._started.wait(60):
            raise RuntimeError("the test server did not start")

    def _run(self):
        from aiohttp import web

        async def main():
            await self._runner.setup()
            await web.TCPSite(self._runner, "127.0.0.1", self.port).start()
            self._task = asyncio.current_task()
            self._started.set()
            try:
                await self.stream.run()
            finally:
                await self._runner.cleanup()

        try:
            self.loop.run_until_complete(main())
        except asyncio.CancelledError:
            pass

    def call(self, function):
        """``function()`` run on the server's loop, between two of its steps."""
        async def call():
            return function()
        return asyncio.run_coroutine_threadsafe(call(), self.loop).result(30)

    def snapshot(self) -> controls.ViewerState:
        return self.call(lambda: controls.ViewerState.from_dict(self.session.state.to_dict()))

    def stop(self):
        self.loop.call_soon_threadsafe(self._task.cancel)
        self._thread.join(30)
