"""``softxenon render``: render a scene or an OBJ headless to a PNG on the CPU."""

from __future__ import annotations

import sys
import time

from softxenon.commands import add_render_flags, add_scene_arguments, save_png, scene_from_args, write_file

DEFAULT_OUTPUT = "softxenon.png"


def configure(parser):
    from softxenon.views import NAMES

    add_scene_arguments(parser, output_default=DEFAULT_OUTPUT)
    parser.set_defaults(output=None)  # None: softxenon.png, unless --raw is all that is asked for
    parser.add_argument("--shader", default=None, metavar="MODULE:NAME",
                        help="a custom shader program, e.g. examples/toon.py:toon (see the README)")
    parser.add_argument("--view", choices=NAMES, default=None,
                        help="a buffer view instead of the shaded image (docs/pipeline.md, 'Buffer views')")
    parser.add_argument("--raw", default=None, metavar="FILE.npy",
                        help="with --view: write the view's values as a numpy array (a PNG only with -o)")
    add_render_flags(parser)


def run(args) -> int:
    from softxenon.errors import SoftxenonError
    from softxenon.render import Renderer
    from softxenon.shaders import load_program

    if args.raw and not args.view:
        raise SoftxenonError("--raw needs --view NAME: it writes a buffer view's values")
    output = args.output or (None if args.raw else DEFAULT_OUTPUT)
    scene = scene_from_args(args)
    program = load_program(args.shader) if args.shader else None
    start = time.perf_counter()
    renderer = Renderer()
    if args.view:
        from softxenon.views import render_view
        view = render_view(scene, args.view, renderer, program=program, cull_back=args.cull)
        image = view.image
    else:
        image = renderer.render(scene, program=program, cull_back=args.cull)
    elapsed = time.perf_counter() - start
    paths = [save_png(image, output)] if output else []
    if args.raw:
        import numpy as np
        paths.append(write_file(args.raw, lambda f: np.save(f, view.values), "the values"))
    if not args.quiet:
        for mesh in renderer.resources.meshes.values():  # what the loader skipped or doubted
            for warning in mesh.warnings:
                print(f"softxenon: warning: {warning}", file=sys.stderr)
        w, h = scene.size
        name = program.name if program else scene.shading
        what = f"{args.view} view, " if args.view else ""
        print(f"wrote {' and '.join(map(str, paths))} ({w}x{h}, {what}{name}, {elapsed:.2f} s)", file=sys.stderr)
    return 0
