"""``softxenon reference``: render a scene or an OBJ through real OpenGL (Mesa llvmpipe,
headless) to a PNG: the image the CPU pipeline is judged against.

Same arguments as ``softxenon render``, plus ``--backend egl|osmesa``.  Without a GL
stack it fails with one line naming the Debian packages to install (exit status 2).
"""

from __future__ import annotations

import sys
import time

from softxenon.commands import add_render_flags, add_scene_arguments, save_png, scene_from_args
from softxenon.gl.context import BACKENDS


def configure(parser):
    add_scene_arguments(parser, output_default="reference.png")
    parser.add_argument("--backend", choices=BACKENDS, default="egl",
                        help="how to reach Mesa: egl (default) or osmesa")
    add_render_flags(parser)


def run(args) -> int:
    from softxenon.gl.renderer import GLRenderer

    scene = scene_from_args(args)
    renderer = GLRenderer(args.backend)
    try:
        start = time.perf_counter()
        image = renderer.render(scene, cull_back=args.cull)
        elapsed = time.perf_counter() - start
        renderer_name = renderer.info.get("GL_RENDERER", "?")
    finally:
        renderer.release()
    path = save_png(image, args.output)
    if not args.quiet:
        w, h = scene.size
        print(f"wrote {path} ({w}x{h}, {scene.shading}, OpenGL {args.backend}: {renderer_name}, {elapsed:.2f} s)",
              file=sys.stderr)
    return 0
