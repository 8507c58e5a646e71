"""``softxenon view [SCENE]``: the interactive viewer (also what ``softxenon`` alone runs).

The loop: poll events -> :func:`controls.update` with the frame time -> if anything a
frame depends on changed, :func:`controls.apply_to_scene` and one CPU render (one
Renderer and one prepared draw list for the whole session; the frame in the window's
top-down BGRA rows; after V, a buffer view of it: softxenon/views.py) -> the window's
display thread, which draws the readout overlay on a copy and shows it while this thread
goes on to the next frame.  When nothing changes,
nothing is re-rendered (``--continuous`` renders every frame anyway, e.g. to measure the
frame rate).

The window opens at once: the scene's meshes are read in a thread while it shows how
far the load got (on a first run, after a worker process has compiled the OBJ loader).
No frame waits for numba: the shader programs the viewer can switch to are compiled in
worker processes from the start (softxenon.warmup, an empty kernel cache only).  Until a
shading's programs are ready, the frames keep the shading they have, or are a dark frame
before the first, and the readout says "compiling Gouraud... 3 s".

Test hook: with ``SOFTXENON_VIEWER_STATE_FILE=path.json`` in the environment, every
frame shown also writes ``path.frame.png`` (the CPU frame), ``path.shown.png`` (what was
uploaded: the frame plus the overlay), ``path.window.png`` (the window's back buffer,
read with glReadPixels before swapping) and then ``path.json`` (the ViewerState, the
frame number, the shading the frame has and what is compiling, the program drawn, the
readout's text, and the SHA-256 of each image's pixels, so a reader can tell the files
belong together).  With the hook on, any
change of the state (a key let go, too) or of the readout shows and dumps a frame.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from softxenon.commands import save_png
from softxenon.viewer import controls, overlay
from softxenon.viewer.inspection import Inspector
from softxenon.viewer.window import window_pixels, rgb_view  # numpy only: GLFW loads when a Window opens

STATE_FILE_ENV = "SOFTXENON_VIEWER_STATE_FILE"


def configure(parser):
    parser.add_argument("scene", nargs="?", default=None,
                        help="a scene file (.toml) or an OBJ model; default: the bundled Xenon scene")
    parser.add_argument("--size", default=None, metavar="WxH",
                        help="initial window size, e.g. 800x600 (default: the scene's)")
    parser.add_argument("--shading", choices=("phong", "gouraud"), default=None,
                        help="initial lighting model (default: the scene's); F switches")
    parser.add_argument("--speed", type=float, default=None, metavar="UNITS",
                        help="camera and light speed, units per second (default: a quarter of the "
                             "camera's distance to its target)")
    parser.add_argument("--no-overlay", action="store_true", help="hide the readout (H still shows help)")
    parser.add_argument("--continuous", action="store_true",
                        help="render every frame even when nothing changes (to measure the frame rate)")
    parser.add_argument("--frames", type=int, default=None, metavar="N",
                        help="quit after rendering N frames (with --continuous: a benchmark)")
    parser.add_argument("--screenshot-dir", default=".", metavar="DIR",
                        help="where P / F12 saves screenshots (default: the current folder)")
    parser.add_argument("--shader", default=None, metavar="FILE.py:NAME",
                        help="draw the objects with a shader program of your own, compiled in the background")
    parser.add_argument("--watch", action="store_true",
                        help="with --shader: reload the shader each time its file changes")


class _Events:
    """Routes the window's translated events into the state (none while the scene
    loads: there is no state yet, and Escape then only asks to quit)."""

    def __init__(self, state=None):
        self.state = state
        self.quit = False

    def key(self, name, pressed):
        if self.state is None:
            self.quit = self.quit or (pressed and name == "ESCAPE")
            return
        (controls.key_down if pressed else controls.key_up)(self.state, name)

    def scroll(self, dy):
        if self.state is not None:
            controls.scroll(self.state, dy)

    def cursor(self, dx, dy):
        if self.state is not None:
            controls.mouse_move(self.state, dx, dy)

    def button(self, name, pressed):
        if self.state is not None:
            controls.mouse_button(self.state, name, pressed)

    def click(self, x, y):
        if self.state is not None:
            controls.click(self.state, x, y)

    def resize(self, w, h):
        if self.state is not None:
            controls.resize(self.state, w, h)

    def focus(self, focused):
        if not focused and self.state is not None:
            controls.focus_lost(self.state)


class FrameRate:
    """Frames per second over the last second or so of rendered frames (time from one
    rendered frame to the next while rendering continuously; the render time otherwise)."""

    def __init__(self):
        self.times = []  # seconds per frame
        self.frames, self.total_frames, self.total_time = 0, 0, 0.0

    def add(self, seconds):
        self.times.append(seconds)
        self.frames += 1
        if self.frames > 1:  # the first frame loads the compiled shaders: not counted
            self.total_frames += 1
            self.total_time += seconds
        while len(self.times) > 1 and sum(self.times[1:]) > 1.0:
            self.times.pop(0)

    @property
    def fps(self):
        return len(self.times) / sum(self.times) if self.times and sum(self.times) > 0 else None

    @property
    def mean_fps(self):
        return self.total_frames / self.total_time if self.total_time > 0 else None


class ShadingWait:
    """No frame waits for a compile: the shading the frames have (``drawn``: the state's
    once its programs are ready, else the one they had, None before the first) and the
    readout's line saying what compiles meanwhile.  The window's loop and serve's use it."""

    def __init__(self):
        self.drawn = None  # the shading the frames have
        self.since = None  # when the state's shading started to wait for its programs

    def update(self, renderer, state, draws, views, now) -> str | None:
        """After the state changed (or time went by): what the readout says compiles."""
        from softxenon.shaders import BUILTIN
        if renderer.ready(BUILTIN[state.shading], draws):
            self.drawn, self.since = state.shading, None
        else:
            self.since = self.since or now
        compiling = (None if self.since is None else
                     f"compiling {overlay.SHADING_NAMES[state.shading]}... {now - self.since:.0f} s")
        return "\n".join(filter(None, (compiling, views.choose(state.view, now)))) or None


def _sha(image) -> str:
    return hashlib.sha256(image.tobytes()).hexdigest()


def _rgb(frame) -> np.ndarray:
    """A frame (top-down BGRA rows) as the RGB image a PNG holds."""
    return np.ascontiguousarray(rgb_view(frame))


def _dump(path: Path, state, frame, shown, window, number, fps, scene, shading, compiling, extra=None):
    frame, shown = _rgb(frame), _rgb(shown)
    stem = str(path.with_suffix(""))
    save_png(frame, stem + ".frame.png")
    save_png(shown, stem + ".shown.png")
    if window is not None:
        save_png(window, stem + ".window.png")
    d = {"frame": number, "fps": fps, "state": state.to_dict() if state is not None else None,
         "scene": str(scene.path) if scene is not None and scene.path else None,
         "shading": shading, "compiling": compiling,  # the frame's shading (None: none ready yet)
         "loading": None,  # while the scene loads (no state yet): what the window says
         "view": "shaded",  # the buffer view the frame shows (softxenon/views.py)
         "sha256": {"frame": _sha(frame), "shown": _sha(shown), "window": _sha(window) if window is not None else None}}
    d.update(extra or {})
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(d))
    os.replace(tmp, path)


def _screenshot(frame, directory) -> Path:
    frame = _rgb(frame)
    directory = Path(directory)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = directory / f"softxenon-{stamp}.png"
    n = 1
    while path.exists():
        n += 1
        path = directory / f"softxenon-{stamp}-{n}.png"
    return save_png(frame, path)


def _splash(width, height, text):
    frame = np.zeros((max(height, 1), max(width, 1), 3), np.uint8)
    overlay.blend(frame, overlay.text_patch(text), 6, 6)
    return frame


@lru_cache(maxsize=1)
def _dark(height, width):
    """The frame shown until the first program is ready: black, at the window's size."""
    return window_pixels(np.zeros((max(height, 1), max(width, 1), 3), np.uint8))


def run(args) -> int:
    from softxenon.errors import SoftxenonError
    from softxenon.render import Renderer, switchable_programs
    from softxenon.scene import planned_draws, scene_outline
    from softxenon.viewer.window import Window

    if args.watch and not args.shader:
        raise SoftxenonError("--watch needs --shader FILE.py:NAME (the file to watch)")
    if args.shader:
        from softxenon import shaderfile
        shaderfile.check(args.shader)  # before the window opens: a missing file is one line
    outline = scene_outline(args.scene).with_options(size=args.size, shading=args.shading)
    if args.frames is not None and args.frames < 1:
        raise SoftxenonError("--frames must be at least 1")
    if not Path(args.screenshot_dir).is_dir():
        raise SoftxenonError(f"--screenshot-dir {args.screenshot_dir}: not a folder")
    hook = os.environ.get(STATE_FILE_ENV)
    hook = Path(hook) if hook else None

    events = _Events()
    window = Window(*outline.size, "softxenon", events)
    # its display thread shows a frame while the next one's stages 1-3 run: the other
    # core is taken then (docs/performance.md, "Stages 1-3 beside the other threads' bands")
    renderer = Renderer(overlap_geometry=False)
    shader = None
    try:
        print(f"softxenon: viewer on {window.gl_renderer} (OpenGL {window.gl_version}); press H for help",
              file=sys.stderr, flush=True)
        # compiled in the background (softxenon.warmup): the OBJ loader, the first frame's
        # programs, then the other shading's, so that F finds it ready or nearly
        plans = planned_draws(outline)
        renderer.warm_up(switchable_programs(outline.shading, plans), plans, loader=True)
        loaded = _load(args, renderer, window, events, hook)
        if loaded is None:
            return 0  # closed while loading
        scene, draws = loaded
        state = events.state = controls.from_scene(scene, speed=args.speed)
        controls.resize(state, *window.framebuffer_size())
        if args.shader:  # the user's program: compiled in the background too (softxenon.reload)
            from softxenon.reload import ShaderReloader
            shader = ShaderReloader(args.shader, draws, watch=args.watch)
        return _frames(args, scene, state, window, hook, renderer, draws, shader)
    finally:
        for w in renderer.warmups:
            w.close()  # quitting early: stop compiling
        if shader is not None:
            shader.close()
        window.close()


def _load(args, renderer, window, events, hook):
    """(scene, draws): the scene's meshes and textures read in a thread (loading.SceneLoad)
    while this thread keeps the window responsive and shows how far the load got; None
    if the window is closed first."""
    from softxenon.viewer.loading import SceneLoad

    load, shown = SceneLoad(renderer, args.scene, args.size, args.shading), None
    try:
        while load.loading:
            if window.should_close() or events.quit:
                return None
            text = load.text()
            picture = (text, window.framebuffer_size())
            if picture != shown:
                frame = window_pixels(_splash(*picture[1], text))
                pixels = window.show(frame, readback=hook is not None)
                if hook is not None:
                    _dump(hook, None, frame, frame, pixels, 0, None, None, None, None, {"loading": text})
                shown = picture
            window.poll(0.05)
    finally:
        load.stop_listening()
    return load.result()


def _frames(args, scene, state, window, hook, renderer, draws, shader=None) -> int:
    from softxenon.shaders import BUILTIN
    from softxenon.views import ViewerViews

    rate = FrameRate()
    views = ViewerViews(renderer, draws)  # V: the buffer views
    inspector = Inspector()
    frame = None
    drawn, wait = None, ShadingWait()  # the shading the frames have
    last_key = last_text = last_dumped = None
    last_render_end = None
    frames = 0
    fps, fps_at = None, 0.0
    previous = time.perf_counter()
    while True:
        window.poll()
        now = time.perf_counter()
        controls.update(state, now - previous)
        previous = now
        if not state.running or window.should_close():
            break
        window.capture_cursor(state.mouse_look)
        for request in controls.take_requests(state):
            if request == "screenshot" and frame is not None:
                path = _screenshot(frame, args.screenshot_dir)
                print(f"softxenon: screenshot saved to {path.resolve()}", flush=True)
        if state.paused:  # minimised or zero-sized: nothing to draw until it comes back
            last_render_end = None
            window.poll(0.1)
            previous = time.perf_counter()
            continue

        # until the state's shading is ready, frames keep the one they have (before the
        # first: the dark frame), saying what compiles
        compiling = wait.update(renderer, state, draws, views, now)
        drawn = wait.drawn

        # --shader: the user's program once it has compiled (until then, the shading's)
        user = shader.program if shader is not None else None
        program = user if user is not None and renderer.ready(user, draws) else BUILTIN.get(drawn)
        key = (controls.render_key(state), program, views.shown)
        rendered = False
        if program is not None and (frame is None or key != last_key or args.continuous):
            start = time.perf_counter()
            controls.apply_to_scene(state, scene, draws)
            # top-down BGRA: uploaded as it is
            frame = views.frame_bgra(scene, program)
            end = time.perf_counter()
            # continuous rendering: frame-to-frame time; otherwise the time this frame took
            rate.add(end - last_render_end if last_render_end is not None and args.continuous else end - start)
            last_render_end = end
            last_key = key
            rendered = True
            frames += 1

        if rate.fps is None or fps is None or now - fps_at >= 0.25:
            fps, fps_at = rate.fps, now  # the readout's figure, updated 4 times a second:
            # a new text each frame would cost 3-4 ms of drawing it (the patches are cached)
        notes = "\n".join(n for n in (compiling, shader and shader.note()) if n) or None
        shown_name = program.name if program is not None else drawn
        readout = None if args.no_overlay else overlay.readout_text(state, fps, shown_name, notes, views.shown)
        inspection = inspector.overlay(state, scene, renderer, draws, None if frame is None else rgb_view(frame),
                                       last_key, program, shaded=views.shown == "shaded")
        text = (readout, state.help_visible, inspection)
        dumped = (state.to_dict(), drawn, compiling) if hook is not None else None  # the hook also reports key-ups
        if rendered or text != last_text or dumped != last_dumped:
            picture = frame if frame is not None else _dark(state.height, state.width)
            if hook is None:
                # to the display thread, which draws the overlay and shows the frame while
                # this thread renders the next one
                window.present(picture, prepare=lambda f, text=text: overlay.overlaid(f, *text))
                pixels = None
            else:
                shown = overlay.overlaid(picture, *text)
                pixels = window.show(shown, readback=True)
            last_text, last_dumped = text, dumped
            if fps and rendered:
                window.set_title(f"softxenon - {fps:.1f} fps - {shown_name}")
            if hook is not None:
                _dump(hook, state, picture, shown, pixels, frames, fps, scene, drawn, compiling,
                      {"program": program.name if program is not None else None, "readout": readout,
                       "view": views.shown})
        if args.frames is not None and frames >= args.frames:
            break
        if not rendered and (not args.continuous or drawn is None):
            window.poll(0.02)  # idle (or waiting for a compile): wait for an event instead of spinning

    if rate.mean_fps:
        w, h = scene.size
        print(f"softxenon: {rate.frames} frames rendered, {rate.mean_fps:.1f} fps "
              f"({1000.0 / rate.mean_fps:.0f} ms per frame, last size {w}x{h}, {drawn})",
              file=sys.stderr, flush=True)
    return 0
