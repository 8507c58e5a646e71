"""Headless OpenGL contexts for the reference renderer: Mesa's EGL or OSMesa.

Both backends end up in Mesa's llvmpipe (the CPU rasterizer), reached two ways:

``egl``     moderngl's standalone EGL context (glcontext, surfaceless / device platform);
            needs the Debian packages libegl1 libgl1 libgl1-mesa-dri.
``osmesa``  libOSMesa's own context (OSMesaCreateContextAttribs, core profile 3.3),
            made current on a 1x1 buffer we never draw to (we draw into an FBO), and
            handed to moderngl through a loader that resolves GL functions with
            OSMesaGetProcAddress.  Needs libosmesa6.  This needs no PyOpenGL and no
            subprocess: PyOpenGL's once-per-process platform choice does not come in.

GALLIVM_PERF (llvmpipe's sampling shortcuts) is read once per process, when the driver
is first loaded; :func:`configure_llvmpipe` sets the reference's choice before that,
unless the user set the variable already (see reference/README.md for why).

Missing libraries raise :class:`GLUnavailable`, whose one-line message names the
Debian packages to install.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from collections import deque

from softxenon.errors import SoftxenonError

BACKENDS = ("egl", "osmesa")
PACKAGES = {
    "egl": "libegl1 libgl1 libgl1-mesa-dri",
    "osmesa": "libosmesa6 libgl1-mesa-dri",
}
GL_VERSION = 330

# llvmpipe's sampling shortcuts, as the reference runs it.  Mesa 22.3 has brilinear and
# rho_approx off by default (they are opt-in), keeps per-quad LOD (which the CPU does
# too), and samples RGBA8 textures on an 8-bit fixed-point "AoS" path unless told
# no_aos_sampling: that path rounds filter weights to 1/256 and the filtered texel to
# 8 bits, which the CPU (float filtering, as the GL spec describes) does not do.
REFERENCE_GALLIVM_PERF = "no_aos_sampling"


class GLUnavailable(SoftxenonError):
    """No usable OpenGL stack: the message names the Debian packages to install."""


def configure_llvmpipe(gallivm_perf: str | None = REFERENCE_GALLIVM_PERF) -> str:
    """Set GALLIVM_PERF for llvmpipe unless the environment already has it (the driver
    reads it once, when it is loaded; later changes do nothing).  Returns the value in
    effect."""
    if gallivm_perf is not None:
        os.environ.setdefault("GALLIVM_PERF", gallivm_perf)
    return os.environ.get("GALLIVM_PERF", "")


def _missing(backend: str, detail: str) -> GLUnavailable:
    return GLUnavailable(
        f"no OpenGL {backend} stack ({detail}); install the Debian packages: "
        f"apt-get install {PACKAGES[backend]}"
    )


def _import_moderngl(backend):
    try:
        import moderngl
    except ImportError as exc:
        raise GLUnavailable(f"the reference renderer needs moderngl (pip install moderngl): {exc}") from None
    return moderngl


class _OSMesaLoader:
    """What moderngl wants from a context: GL function addresses, and enter/exit."""

    OSMESA_FORMAT, OSMESA_RGBA = 0x22, 0x1908
    OSMESA_DEPTH_BITS, OSMESA_PROFILE, OSMESA_CORE_PROFILE = 0x30, 0x33, 0x34
    OSMESA_CONTEXT_MAJOR_VERSION, OSMESA_CONTEXT_MINOR_VERSION = 0x36, 0x37
    GL_UNSIGNED_BYTE = 0x1401

    def __init__(self):
        lib = None
        for name in ("libOSMesa.so.8", "libOSMesa.so.6", ctypes.util.find_library("OSMesa")):
            if not name:
                continue
            try:
                lib = ctypes.CDLL(name)
                break
            except OSError:
                continue
        if lib is None:
            raise _missing("osmesa", "libOSMesa.so not found")
        self.lib = lib
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
        lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint,
                                          ctypes.c_int, ctypes.c_int]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
        attrs = (ctypes.c_int * 11)(
            self.OSMESA_FORMAT, self.OSMESA_RGBA, self.OSMESA_DEPTH_BITS, 24,
            self.OSMESA_PROFILE, self.OSMESA_CORE_PROFILE,
            self.OSMESA_CONTEXT_MAJOR_VERSION, GL_VERSION // 100,
            self.OSMESA_CONTEXT_MINOR_VERSION, (GL_VERSION // 10) % 10, 0)
        self.handle = lib.OSMesaCreateContextAttribs(attrs, None)
        if not self.handle:
            raise _missing("osmesa", "OSMesaCreateContextAttribs failed for a 3.3 core profile")
        self.buffer = (ctypes.c_ubyte * 4)()  # 1x1 RGBA: the "window"; we draw into FBOs
        self.make_current()

    def make_current(self):
        if not self.lib.OSMesaMakeCurrent(self.handle, self.buffer, self.GL_UNSIGNED_BYTE, 1, 1):
            raise GLUnavailable("OSMesaMakeCurrent failed")

    def load_opengl_function(self, name):
        return self.lib.OSMesaGetProcAddress(name.encode()) or 0

    def __enter__(self):
        self.make_current()

    def __exit__(self, *args):
        pass

    def release(self):
        if self.handle:
            self.lib.OSMesaDestroyContext(self.handle)
            self.handle = None


def _context_from_loader(moderngl, loader):
    """moderngl.init_context without making it the process-wide default context."""
    ctx = moderngl.Context.__new__(moderngl.Context)
    ctx.mglo, ctx.version_code = moderngl.mgl.create_context(glversion=GL_VERSION, mode="attached",
                                                             context=loader)
    ctx._info = None
    ctx._extensions = None
    ctx.extra = None
    ctx._gc_mode = None
    ctx._objects = deque()
    ctx._screen = None
    ctx.fbo = ctx.detect_framebuffer()
    ctx.mglo.fbo = ctx.fbo.mglo
    ctx._softxenon_loader = loader  # keep it alive as long as the context
    return ctx


def create_context(backend: str = "egl", gallivm_perf: str | None = REFERENCE_GALLIVM_PERF):
    """A headless moderngl context (GL 3.3 core or later) on the named backend."""
    if backend not in BACKENDS:
        raise SoftxenonError(f"backend must be one of {', '.join(BACKENDS)}, not {backend!r}")
    configure_llvmpipe(gallivm_perf)
    moderngl = _import_moderngl(backend)
    if backend == "egl":
        if ctypes.util.find_library("EGL") is None:
            raise _missing("egl", "libEGL.so not found")
        try:
            ctx = moderngl.create_standalone_context(require=GL_VERSION, backend="egl")
        except Exception as exc:  # glcontext raises plain Exceptions with EGL's words
            raise _missing("egl", f"{type(exc).__name__}: {exc}".splitlines()[0]) from None
    else:
        loader = _OSMesaLoader()
        try:
            ctx = _context_from_loader(moderngl, loader)
        except Exception as exc:
            loader.release()
            raise _missing("osmesa", f"{type(exc).__name__}: {exc}".splitlines()[0]) from None
    return ctx


def gl_function(ctx, name: str, restype=None, *argtypes):
    """A raw GL entry point of the context's implementation, for the few calls moderngl
    does not wrap (glDisable(GL_DITHER)).  None when it cannot be resolved."""
    loader = getattr(ctx, "_softxenon_loader", None)
    if loader is not None:
        address = loader.load_opengl_function(name)
    else:
        path = ctypes.util.find_library("EGL")
        if path is None:
            return None
        egl = ctypes.CDLL(path)
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        address = egl.eglGetProcAddress(name.encode())
    if not address:
        return None
    return ctypes.CFUNCTYPE(restype, *argtypes)(address)


def available(backend: str = "egl") -> str | None:
    """None when the backend can make a context here, else the reason it cannot."""
    try:
        ctx = create_context(backend)
    except SoftxenonError as exc:
        return str(exc)
    ctx.release()
    return None
