"""The GLFW window: turns GLFW events into the plain key names of
:mod:`softxenon.viewer.controls`, and shows the CPU pipeline's frames.

OpenGL only displays here.  Each frame (a top-down (H, W, 3) uint8 image) goes into a
texture with glTexSubImage2D and onto the window with glBlitFramebuffer, 1:1 with nearest
filtering and no sRGB conversion, so the window's pixels equal the CPU image exactly.
Any context that has glBlitFramebuffer (OpenGL 3.0) will do: a 3.3 core one is asked for
first, then whatever the driver gives (Mesa's llvmpipe gives both, with no GPU).
"""

from __future__ import annotations

import os
import sys

import numpy as np

from softxenon.errors import SoftxenonError

HINT = "to render without a window, use `softxenon render -o image.png`"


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
    """A resizable window with an OpenGL context that shows uint8 RGB frames.

    ``handler`` receives the translated events: ``key(name, pressed)``,
    ``scroll(dy)``, ``cursor(dx, dy)``, ``button(name, pressed)``, ``resize(w, h)`` (the
    framebuffer's size, in pixels) and ``focus(focused)``.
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
        glfw.make_context_current(self.handle)
        glfw.swap_interval(0)  # the CPU pipeline sets the pace, not the display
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
        glfw.set_framebuffer_size_callback(self.handle, lambda w, fw, fh: handler.resize(fw, fh))
        glfw.set_window_focus_callback(self.handle, lambda w, focused: handler.focus(bool(focused)))
        glfw.set_window_refresh_callback(self.handle, lambda w: self.redraw())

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
        return tuple(self.glfw.get_framebuffer_size(self.handle))

    def upload(self, image: np.ndarray) -> None:
        """Put a top-down uint8 RGB frame into the texture (row 0, the image's top, goes
        to texture row 0; the blit flips it)."""
        GL = self.GL
        image = np.ascontiguousarray(image, dtype=np.uint8)
        h, w = image.shape[:2]
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.texture)
        if self.tex_size != (w, h):
            GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGB8, w, h, 0, GL.GL_RGB, GL.GL_UNSIGNED_BYTE, None)
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
            GL.glFramebufferTexture2D(GL.GL_READ_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D,
                                      self.texture, 0)
            status = GL.glCheckFramebufferStatus(GL.GL_READ_FRAMEBUFFER)
            if status != GL.GL_FRAMEBUFFER_COMPLETE:
                raise SoftxenonError(f"viewer: the frame texture is unusable (framebuffer status {status:#x})")
            self.tex_size = (w, h)
        GL.glTexSubImage2D(GL.GL_TEXTURE_2D, 0, 0, 0, w, h, GL.GL_RGB, GL.GL_UNSIGNED_BYTE, image)
        self.frame = (w, h)

    def redraw(self, readback: bool = False):
        """Blit the last uploaded frame to the back buffer (top-left anchored, 1:1) and
        swap.  With ``readback``, return the back buffer's pixels (top-down uint8 RGB)
        read before swapping, as the window shows them."""
        GL = self.GL
        fw, fh = self.framebuffer_size()
        if fw <= 0 or fh <= 0:
            return None
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, 0)
        GL.glViewport(0, 0, fw, fh)
        GL.glClearColor(0.0, 0.0, 0.0, 1.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT)
        if self.frame is not None:
            w, h = self.frame
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
            GL.glBlitFramebuffer(0, 0, w, h, 0, fh, w, fh - h, GL.GL_COLOR_BUFFER_BIT, GL.GL_NEAREST)
        pixels = None
        if readback:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, 0)
            GL.glReadBuffer(GL.GL_BACK)
            data = GL.glReadPixels(0, 0, fw, fh, GL.GL_RGB, GL.GL_UNSIGNED_BYTE)
            pixels = np.frombuffer(data, dtype=np.uint8).reshape(fh, fw, 3)[::-1].copy()
        self.glfw.swap_buffers(self.handle)
        return pixels

    def show(self, image: np.ndarray, readback: bool = False):
        self.upload(image)
        return self.redraw(readback)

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
        self.glfw.set_window_title(self.handle, title)

    def close(self) -> None:
        if self.handle:
            self.glfw.destroy_window(self.handle)
            self.handle = None
        self.glfw.terminate()
