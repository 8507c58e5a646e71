"""The GLFW window: turns GLFW events into the plain key names of
:mod:`softxenon.viewer.controls`, and shows the CPU pipeline's frames.

OpenGL only displays here.  Each frame comes as an X11 window holds its pixels, top-down
rows of BGRA8 (an (H, W, 4) uint8 array, what ``Renderer.render_bgra`` returns;
:func:`window_pixels` converts an RGB image).  With those bytes the texture upload
(glTexSubImage2D) is a plain copy, and so is the blit onto the window (glBlitFramebuffer,
1:1, nearest, no sRGB conversion, rows flipped as the window stores them top row first):
Mesa's llvmpipe then copies memory instead of drawing a textured quad.  The window's
pixels equal the CPU image exactly.
Any context that has glBlitFramebuffer (OpenGL 3.0) will do: a 3.3 core one is asked for
first, then whatever the driver gives (Mesa's llvmpipe gives both, with no GPU).
"""

from __future__ import annotations

import os
import sys
import threading

import numpy as np

from softxenon.errors import SoftxenonError

HINT = "to view it in a web browser instead, use `softxenon serve`; to render without a window, `softxenon render -o image.png`"


def window_pixels(image: np.ndarray) -> np.ndarray:
    """A top-down (H, W, 3) RGB image as the window takes frames: top-down BGRA rows."""
    h, w = image.shape[:2]
    out = np.full((h, w, 4), 255, dtype=np.uint8)
    out[..., :3] = image[..., ::-1]
    return out


def rgb_view(frame: np.ndarray) -> np.ndarray:
    """The inverse of window_pixels: a frame's (H, W, 3) RGB view (not a copy)."""
    return frame[..., 2::-1]


class WindowError(SoftxenonError):
    """No display, no GLFW, or no usable OpenGL: the one line says which."""


def _fail(what: str) -> WindowError:
    return WindowError(f"cannot open the viewer window: {what}; {HINT}")


def _import_glfw():
    try:
        import glfw
    except ImportError as exc:  # the package, or its shared library, is missing
        raise _fail(f"GLFW is not available ({exc})") from None
    return glfw


def _key_names(glfw) -> dict:
    names = {}
    for i in range(26):
        names[glfw.KEY_A + i] = chr(ord("A") + i)
    for i in range(10):
        names[glfw.KEY_0 + i] = str(i)
        names[glfw.KEY_KP_0 + i] = f"KP_{i}"
    for i in range(1, 13):
        names[getattr(glfw, f"KEY_F{i}")] = f"F{i}"
    names.update({glfw.KEY_UP: "UP", glfw.KEY_DOWN: "DOWN", glfw.KEY_LEFT: "LEFT", glfw.KEY_RIGHT: "RIGHT",
                  glfw.KEY_ESCAPE: "ESCAPE", glfw.KEY_TAB: "TAB", glfw.KEY_SPACE: "SPACE",
                  glfw.KEY_LEFT_SHIFT: "SHIFT", glfw.KEY_RIGHT_SHIFT: "SHIFT"})
    return names


class Window:
    """A resizable window with an OpenGL context that shows frames (top-down BGRA rows).

    The context lives on a display thread of its own (:class:`_DisplayThread`): upload,
    blit and swap wait on llvmpipe and the X server, and :meth:`present` lets the next
    frame render meanwhile.  GLFW's events and
    window calls stay on the main thread, as GLFW requires.

    ``handler`` receives the translated events: ``key(name, pressed)``,
    ``scroll(dy)``, ``cursor(dx, dy)``, ``button(name, pressed)``, ``click(x, y)`` (a left
    button press, at the frame pixel under the cursor, from the top-left), ``resize(w, h)``
    (the framebuffer's size, in pixels) and ``focus(focused)``.
    """

    def __init__(self, width: int, height: int, title: str, handler):
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise _fail("no display (DISPLAY is not set)")
        glfw = self.glfw = _import_glfw()
        errors = []
        glfw.set_error_callback(lambda code, message: errors.append(
            message.decode(errors="replace") if isinstance(message, bytes) else str(message)))
        if not glfw.init():
            raise _fail(f"no usable display ({errors[-1] if errors else 'glfwInit failed'})")
        self.handle = None
        attempts = [
            {glfw.CONTEXT_VERSION_MAJOR: 3, glfw.CONTEXT_VERSION_MINOR: 3,
             glfw.OPENGL_PROFILE: glfw.OPENGL_CORE_PROFILE, glfw.OPENGL_FORWARD_COMPAT: True},
            {},  # whatever the driver gives
        ]
        for hints in attempts:
            glfw.default_window_hints()
            glfw.window_hint(glfw.RESIZABLE, True)
            glfw.window_hint(glfw.SRGB_CAPABLE, False)
            glfw.window_hint(glfw.DOUBLEBUFFER, True)
            for k, v in hints.items():
                glfw.window_hint(k, v)
            self.handle = glfw.create_window(int(width), int(height), title, None, None)
            if self.handle:
                break
        if not self.handle:
            glfw.terminate()
            raise _fail(f"no usable OpenGL ({errors[-1] if errors else 'no context'})")
        self._title = title
        glfw.make_context_current(self.handle)
        try:
            self._init_gl()
        except WindowError:
            self.close()
            raise
        self.handler = handler
        self._keys = _key_names(glfw)
        self._last_cursor = None
        self._captured = False
        glfw.set_key_callback(self.handle, self._on_key)
        glfw.set_scroll_callback(self.handle, lambda w, dx, dy: handler.scroll(dy))
        glfw.set_cursor_pos_callback(self.handle, self._on_cursor)
        glfw.set_mouse_button_callback(self.handle, self._on_button)
        self._size = tuple(glfw.get_framebuffer_size(self.handle))
        glfw.set_framebuffer_size_callback(self.handle, self._on_resize)
        glfw.set_window_focus_callback(self.handle, lambda w, focused: handler.focus(bool(focused)))
        glfw.set_window_refresh_callback(self.handle, lambda w: self.redraw())
        glfw.make_context_current(None)  # from here on the context is the display thread's
        self._display = _DisplayThread(self)

    # -- OpenGL ----------------------------------------------------------------------
    def _init_gl(self):
        try:
            from OpenGL import GL
        except ImportError as exc:
            raise _fail(f"PyOpenGL is not available ({exc})") from None
        self.GL = GL
        try:
            version = GL.glGetString(GL.GL_VERSION)
            renderer = GL.glGetString(GL.GL_RENDERER)
        except Exception as exc:  # noqa: BLE001 - any failure here means no usable GL
            raise _fail(f"no usable OpenGL ({exc})") from None
        self.gl_version = (version or b"?").decode(errors="replace")
        self.gl_renderer = (renderer or b"?").decode(errors="replace")
        if not bool(GL.glBlitFramebuffer):
            raise _fail(f"OpenGL {self.gl_version} has no glBlitFramebuffer (3.0 or newer is needed)")
        self.texture = GL.glGenTextures(1)
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.texture)
        for p in (GL.GL_TEXTURE_MIN_FILTER, GL.GL_TEXTURE_MAG_FILTER):
            GL.glTexParameteri(GL.GL_TEXTURE_2D, p, GL.GL_NEAREST)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAX_LEVEL, 0)
        self.fbo = GL.glGenFramebuffers(1)
        self.tex_size = None
        self.frame = None
        GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        GL.glDisable(GL.GL_FRAMEBUFFER_SRGB)
        GL.glDisable(GL.GL_DITHER)

    def framebuffer_size(self) -> tuple:
        """The framebuffer's size in pixels, as the last resize event gave it (asking the
        X server each frame would be a round trip per frame)."""
        return self._size

    def _on_resize(self, window, fw, fh):
        self._size = (fw, fh)
        self.handler.resize(fw, fh)

    # these two run on the display thread, the context's thread
    def _upload(self, frame: np.ndarray) -> None:
        """Put a frame (top-down BGRA rows, (H, W, 4) uint8) into the texture as it is: the
        unsized GL_RGBA with BGRA bytes gives a BGRA8 texture, the window's own format."""
        GL = self.GL
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        h, w = frame.shape[:2]
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.texture)
        if self.tex_size != (w, h):
            GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA, w, h, 0, GL.GL_BGRA, GL.GL_UNSIGNED_BYTE, None)
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
            GL.glFramebufferTexture2D(GL.GL_READ_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D,
                                      self.texture, 0)
            status = GL.glCheckFramebufferStatus(GL.GL_READ_FRAMEBUFFER)
            if status != GL.GL_FRAMEBUFFER_COMPLETE:
                raise SoftxenonError(f"viewer: the frame texture is unusable (framebuffer status {status:#x})")
            self.tex_size = (w, h)
        GL.glTexSubImage2D(GL.GL_TEXTURE_2D, 0, 0, 0, w, h, GL.GL_BGRA, GL.GL_UNSIGNED_BYTE, frame)
        self.frame = (w, h)

    def _redraw(self, readback: bool = False):
        """Blit the last uploaded frame to the back buffer (top-left anchored, 1:1) and
        swap.  With ``readback``, return the back buffer's pixels (top-down uint8 RGB)
        read before swapping, as the window shows them."""
        GL = self.GL
        fw, fh = self.framebuffer_size()
        if fw <= 0 or fh <= 0:
            return None
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, 0)
        GL.glViewport(0, 0, fw, fh)
        w, h = self.frame if self.frame is not None else (0, 0)
        if w < fw or h < fh:  # black around a frame smaller than the window (a resize
            # in flight); a frame that covers it needs no clear
            GL.glClearColor(0.0, 0.0, 0.0, 1.0)
            GL.glClear(GL.GL_COLOR_BUFFER_BIT)
        if self.frame is not None:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
            # the texture's row 0 is the frame's top row: flipped onto the window's top row,
            # which is also the first row the window stores, so nothing moves but memory
            GL.glBlitFramebuffer(0, 0, w, h, 0, fh, w, fh - h, GL.GL_COLOR_BUFFER_BIT, GL.GL_NEAREST)
        pixels = None
        if readback:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, 0)
            GL.glReadBuffer(GL.GL_BACK)
            data = GL.glReadPixels(0, 0, fw, fh, GL.GL_RGB, GL.GL_UNSIGNED_BYTE)
            pixels = np.frombuffer(data, dtype=np.uint8).reshape(fh, fw, 3)[::-1].copy()
        self.glfw.swap_buffers(self.handle)
        return pixels

    def _show_now(self, frame, readback, prepare=None):
        if frame is not None:
            self._upload(frame if prepare is None else prepare(frame))
        return self._redraw(readback)

    def show(self, frame: np.ndarray, readback: bool = False):
        """Show a frame and wait until it is on screen; with ``readback``, return what the
        window shows (see _redraw)."""
        return self._display.run(frame, readback, wait=True)

    def present(self, frame: np.ndarray, prepare=None) -> None:
        """Show a frame without waiting for it: the display thread uploads, blits and
        swaps while the caller renders the next one.  Waits only for the frame before it
        (one frame in flight), so every frame presented is shown.  ``frame`` must not be
        changed afterwards.  ``prepare(frame)``, if given, runs on the display thread
        first and returns what to upload (the viewer's overlay, drawn on a copy)."""
        self._display.run(frame, False, wait=False, prepare=prepare)

    def redraw(self) -> None:
        """Show the last frame again (the window was exposed)."""
        if getattr(self, "_display", None) is not None:
            self._display.run(None, False, wait=False)

    # -- events ----------------------------------------------------------------------
    def _on_key(self, window, key, scancode, action, mods):
        name = self._keys.get(key)
        if name is None or action == self.glfw.REPEAT:
            return
        self.handler.key(name, action == self.glfw.PRESS)

    def _on_cursor(self, window, x, y):
        last, self._last_cursor = self._last_cursor, (x, y)
        if last is not None:
            self.handler.cursor(x - last[0], y - last[1])

    def _on_button(self, window, button, action, mods):
        name = {self.glfw.MOUSE_BUTTON_RIGHT: "RIGHT", self.glfw.MOUSE_BUTTON_LEFT: "LEFT",
                self.glfw.MOUSE_BUTTON_MIDDLE: "MIDDLE"}.get(button)
        if name:
            self.handler.button(name, action == self.glfw.PRESS)
        if name == "LEFT" and action == self.glfw.PRESS:
            self.handler.click(*self._cursor_pixel())

    def _cursor_pixel(self) -> tuple:
        """The framebuffer pixel under the cursor, from the top-left (the frame is shown 1:1
        from there; window and framebuffer sizes differ on a high-DPI screen)."""
        x, y = self.glfw.get_cursor_pos(self.handle)
        ww, wh = self.glfw.get_window_size(self.handle)
        fw, fh = self._size
        return int(x * fw / max(ww, 1)), int(y * fh / max(wh, 1))

    def capture_cursor(self, on: bool) -> None:
        """Hide and lock the cursor while mouse look is on (so it can turn forever)."""
        if on == self._captured:
            return
        self._captured = on
        self.glfw.set_input_mode(self.handle, self.glfw.CURSOR,
                                 self.glfw.CURSOR_DISABLED if on else self.glfw.CURSOR_NORMAL)
        self._last_cursor = None  # the mode switch moves the cursor: no jump

    def poll(self, timeout: float | None = None) -> None:
        if timeout:
            self.glfw.wait_events_timeout(timeout)
        else:
            self.glfw.poll_events()

    def should_close(self) -> bool:
        return bool(self.glfw.window_should_close(self.handle))

    def set_title(self, title: str) -> None:
        """Set the window's title; a title it already has costs nothing (setting it is a
        round trip to the X server, and the viewer asks once a frame)."""
        if title != self._title:
            self.glfw.set_window_title(self.handle, title)
            self._title = title

    def close(self) -> None:
        if getattr(self, "_display", None) is not None:
            self._display.stop()  # it releases the context: GLFW destroys it on this thread
            self._display = None
        if self.handle:
            self.glfw.destroy_window(self.handle)
            self.handle = None
        self.glfw.terminate()


class _DisplayThread:
    """The thread that owns the window's OpenGL context and shows frames: one job at a
    time (a frame to upload, or None to show the last one again), handed over by
    :meth:`run`.  An error in a job is raised again on the main thread, by the next run."""

    def __init__(self, window: Window):
        self.window = window
        self._cv = threading.Condition()
        self._job = None        # (frame, readback, prepare) waiting to be taken
        self._busy = False      # a job handed over and not finished
        self._result = self._error = None
        self._stopping = False
        self._thread = threading.Thread(target=self._loop, name="softxenon-display", daemon=True)
        self._thread.start()

    def run(self, frame, readback, wait, prepare=None):
        with self._cv:
            while self._busy:  # one frame in flight: the one before must be on screen first
                self._cv.wait()
            self._raise_error()
            self._job, self._busy = (frame, readback, prepare), True
            self._cv.notify_all()
            if not wait:
                return None
            while self._busy:
                self._cv.wait()
            self._raise_error()
            return self._result

    def _raise_error(self):
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def stop(self):
        with self._cv:
            while self._busy:
                self._cv.wait()
            self._stopping = True
            self._cv.notify_all()
        self._thread.join()

    def _loop(self):
        glfw = self.window.glfw
        glfw.make_context_current(self.window.handle)
        glfw.swap_interval(0)  # the CPU pipeline sets the pace, not the display
        try:
            while True:
                with self._cv:
                    while self._job is None and not self._stopping:
                        self._cv.wait()
                    if self._job is None:
                        return
                    job, self._job = self._job, None
                result = error = None
                try:
                    result = self.window._show_now(*job)
                except BaseException as exc:  # noqa: BLE001 - handed to the main thread
                    error = exc
                with self._cv:
                    self._result, self._error, self._busy = result, error, False
                    self._cv.notify_all()
        finally:
            glfw.make_context_current(None)
