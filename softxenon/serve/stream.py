"""The frame loop of ``softxenon serve``: the shared state -> CPU frames -> JPEG or PNG
messages for the pages, as the GLFW viewer's loop turns its state into window frames.

Each turn: :func:`controls.update` with the time since the last (the held keys, per
second), then, if anything a frame depends on changed and some page can take a frame,
:func:`controls.apply_to_scene` and one render and encode, in a worker thread (the
pipeline's kernels release the GIL, so the pages' messages are read meanwhile; encoding
beside the next render was measured not to pay: docs/performance.md, "The browser viewer").
Nothing changes, or every page still has a frame on its way: nothing is rendered.  No
frame waits for numba: until a shading's programs are ready (compiled in worker
processes, softxenon.warmup), the frames keep the shading they have.

A frame message is binary: 4 bytes (big-endian) giving the length of a JSON header, the
header (``{"type": "frame", "frame": n, "format": "jpeg", "width": w, "height": h}``),
then the image file.  A screenshot is the same with ``"type": "screenshot"`` and a PNG.
The readout goes as a text message of its own (``{"type": "status", ...}``), whenever it
changes, and so does a clicked pixel's history (``{"type": "inspection", "pixel": [x, y],
"text": ..., "history": ...}``: softxenon.pixel_history's overlay text and its JSON
object; ``"pixel": null`` when none is shown).

V cycles the buffer views as in the window (softxenon/views.py's ViewerViews: a view
drawn with the debug program is shown once it has compiled, in worker processes).
"""

from __future__ import annotations

import asyncio
import io
import json
import struct
import sys
import time

from softxenon.serve.session import Frame, Session
from softxenon.viewer import controls, overlay
from softxenon.viewer.app import FrameRate, ShadingWait
from softxenon.viewer.inspection import Inspector
from softxenon.viewer.window import rgb_view

IDLE_WAIT = 0.25  # seconds between turns with nothing to do (the readout's refresh)
HELD_WAIT = 0.02  # ... while a key is held that changes nothing (R alone)


def encode(image, lossless: bool = False, quality: int = 90) -> bytes:
    """A top-down (H, W, 3) uint8 image as a JPEG file (or PNG, lossless and fast to write)."""
    from PIL import Image

    return _save(Image.fromarray(image), lossless, quality)


def encode_frame(frame, lossless: bool = False, quality: int = 90) -> bytes:
    """A frame as the window takes it (top-down BGRA rows, C-contiguous) as :func:`encode`
    writes its RGB: Pillow unpacks the BGRX pixels into its image, about twice as fast as
    converting the strided RGB view of them."""
    from PIL import Image

    h, w = frame.shape[:2]
    return _save(Image.frombuffer("RGB", (w, h), frame, "raw", "BGRX", 0, 1), lossless, quality)


def _save(image, lossless, quality) -> bytes:
    buffer = io.BytesIO()
    if lossless:
        image.save(buffer, format="PNG", compress_level=1)
    else:
        image.save(buffer, format="JPEG", quality=quality)
    return buffer.getvalue()


def message(header: dict, data: bytes = b"") -> bytes:
    """A binary message: the header's length, the header as JSON, then ``data``."""
    head = json.dumps(header).encode()
    return struct.pack(">I", len(head)) + head + data


def unpack(payload: bytes) -> tuple[dict, bytes]:
    """The inverse of :func:`message`."""
    (n,) = struct.unpack(">I", payload[:4])
    return json.loads(payload[4:4 + n]), payload[4 + n:]


def screenshot_name() -> str:
    return f"softxenon-{time.strftime('%Y%m%d-%H%M%S')}.png"


class Stream:
    """The frame loop for one :class:`Session`: :meth:`run` until cancelled.  ``load`` is
    a softxenon.viewer.loading.SceneLoad (or anything with ``loading``, ``text()`` and
    ``result()``); its scene is shown at its own size."""

    def __init__(self, session: Session, renderer, load, speed=None, lossless=False, quality=90):
        self.session, self.renderer, self.load = session, renderer, load
        self.speed, self.lossless, self.quality = speed, lossless, quality
        self.format = "png" if lossless else "jpeg"
        self.latest: Frame | None = None  # the newest frame, what a page that is free gets
        self.image = None                  # its pixels (top-down RGB), for screenshots
        self.status = json.dumps({"type": "status", "readout": None, "loading": "starting"})
        self.inspection = json.dumps({"type": "inspection", "pixel": None})
        self.listeners = {}                # Client -> asyncio.Event: something new for it
        self.scene = self.draws = None
        self.frames, self.render_time, self.encode_time = 0, 0.0, 0.0
        self._wake = asyncio.Event()

    # --- for the server's connections --------------------------------------------------
    def wake(self) -> None:
        """A page's message came: look at the state now rather than after IDLE_WAIT."""
        self._wake.set()

    def listen(self, client) -> asyncio.Event:
        self.listeners[client] = event = asyncio.Event()
        event.set()  # the status and the newest frame, at once
        return event

    def forget(self, client) -> None:
        self.listeners.pop(client, None)

    def _notify(self, clients=None) -> None:
        for client, event in self.listeners.items():
            if clients is None or client in clients:
                event.set()

    def _set_status(self, **status) -> None:
        text = json.dumps({"type": "status", **status})
        if text != self.status:
            self.status = text
            self._notify()

    async def _sleep(self, seconds) -> None:
        try:
            await asyncio.wait_for(self._wake.wait(), seconds)
        except asyncio.TimeoutError:
            pass
        self._wake.clear()

    # --- the loop ---------------------------------------------------------------------
    async def run(self) -> None:
        while self.load.loading:
            self._set_status(readout=None, loading=self.load.text())
            await self._sleep(0.1)
        self.load.stop_listening()
        self.scene, self.draws = self.load.result()
        self.session.state = controls.from_scene(self.scene, speed=self.speed)
        await self._frames(self.session.state)

    async def _frames(self, state) -> None:
        from softxenon.shaders import BUILTIN
        from softxenon.views import ViewerViews

        rate = FrameRate()
        views = ViewerViews(self.renderer, self.draws)  # V: the buffer views
        inspector = Inspector()
        wait, last_key = ShadingWait(), None
        fps, fps_at = None, 0.0
        previous = time.perf_counter()
        while True:
            now = time.perf_counter()
            controls.update(state, now - previous)
            previous = now
            await self._screenshots()
            # until the state's shading is ready, frames keep the one they have (before the
            # first: none, and the readout says why)
            compiling = wait.update(self.renderer, state, self.draws, views, now)
            drawn = wait.drawn
            key = (controls.render_key(state), drawn, views.shown)
            rendered = drawn is not None and key != last_key and self.session.anyone_ready(self.latest)
            if rendered:
                controls.apply_to_scene(state, self.scene, self.draws)
                seconds = await asyncio.to_thread(self._render, views, BUILTIN[drawn])
                rate.add(seconds)
                last_key = key
                self._notify()
            if last_key is not None:  # of the frame the pages have (last_key[2]: its view)
                await self._inspect(inspector, state, last_key, BUILTIN[last_key[1]], last_key[2] == "shaded")
            if rate.fps is None or fps is None or now - fps_at >= 0.25:
                fps, fps_at = rate.fps, now  # the readout's figure, 4 times a second
            self._set_status(readout=overlay.readout_text(state, fps, drawn, compiling, views.shown), loading=None,
                             help=state.help_visible, mouse_look=state.mouse_look, looking=state.looking,
                             clients=len(self.session.clients))
            if not rendered:
                await self._sleep(HELD_WAIT if state.held or compiling else IDLE_WAIT)

    def _render(self, views, program) -> float:
        """One frame of the shown view rendered and encoded (in a worker thread); the
        render's seconds."""
        start = time.perf_counter()
        frame = views.frame_bgra(self.scene, program)
        rendered = time.perf_counter()
        data = encode_frame(frame, self.lossless, self.quality)
        self.frames += 1
        if self.frames > 1:  # the first frame loads the compiled shaders: not counted
            self.render_time += rendered - start
            self.encode_time += time.perf_counter() - rendered
        h, w = frame.shape[:2]
        header = {"type": "frame", "frame": self.frames, "format": self.format, "width": w, "height": h}
        self.image, self.latest = rgb_view(frame), Frame(self.frames, message(header, data))
        return rendered - start

    async def _inspect(self, inspector, state, frame_key, program, shaded) -> None:
        """The clicked pixel's history for the pages, made again (in a worker thread: it
        runs the pipeline's first stages on the frame's draws) when the pixel or the frame
        changed; sent when it differs from what the pages have."""
        if state.inspect is not None and (frame_key, state.inspect) != inspector.made_for:
            await asyncio.to_thread(inspector.overlay, state, self.scene, self.renderer, self.draws,
                                    self.image, frame_key, program, shaded)
        else:  # the same, or nothing to inspect: nothing to compute
            inspector.overlay(state, self.scene, self.renderer, self.draws, self.image, frame_key, program, shaded)
        if inspector.shown is None:
            text = json.dumps({"type": "inspection", "pixel": None})
        else:
            x, y, overlay_text = inspector.shown
            text = json.dumps({"type": "inspection", "pixel": [x, y], "text": overlay_text,
                               "history": inspector.history.to_dict()})
        if text != self.inspection:
            self.inspection = text
            self._notify()

    async def _screenshots(self) -> None:
        """P pressed on a page: that page gets the frame without the readout, as a PNG."""
        for client in list(self.session.clients):
            if "screenshot" in client.requests and self.image is not None:
                data = await asyncio.to_thread(encode, self.image, True)
                client.outbox.append(message({"type": "screenshot", "name": screenshot_name()}, data))
                self._notify([client])
            client.requests.clear()

    def report(self) -> None:
        """On exit: the frames sent and what the encoding added to rendering them."""
        if self.frames > 1 and self.render_time > 0:
            r, e = (1000 * t / (self.frames - 1) for t in (self.render_time, self.encode_time))
            print(f"softxenon: {self.frames} frames rendered, {r:.1f} ms each, {self.format.upper()} "
                  f"encoding {e:.1f} ms more ({100 * e / r:.0f} % of the render)", file=sys.stderr, flush=True)
