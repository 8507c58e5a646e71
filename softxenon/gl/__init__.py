"""The OpenGL reference: the CPU pipeline's draw list rendered by Mesa (llvmpipe) through
moderngl, headless on EGL or OSMesa, to judge the CPU pipeline against.

    from softxenon.gl import render_reference, GLRenderer
    image = render_reference(scene, backend="egl")   # (H, W, 3) uint8, top-down

moderngl is imported only when a renderer is made, so importing this package is cheap.
"""

from softxenon.gl.context import BACKENDS, PACKAGES, GLUnavailable, available, create_context

__all__ = ["BACKENDS", "PACKAGES", "GLUnavailable", "GLRenderer", "available", "create_context",
           "render_reference"]


def __getattr__(name):
    if name in ("GLRenderer", "render_reference"):
        from softxenon.gl import renderer
        return getattr(renderer, name)
    raise AttributeError(name)
