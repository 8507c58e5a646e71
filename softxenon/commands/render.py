"""``softxenon render``: render a scene or an OBJ headless to a PNG on the CPU."""

from __future__ import annotations

import sys
import time

from softxenon.commands import add_render_flags, add_scene_arguments, save_png, scene_from_args, write_file
from softxenon.errors import SoftxenonError

DEFAULT_OUTPUT = "softxenon.png"


def configure(parser):
    from softxenon.views import NAMES

    add_scene_arguments(parser, output_default=DEFAULT_OUTPUT)
    parser.set_defaults(output=None)  # None: softxenon.png, unless --raw is all that is asked for
    parser.add_argument("--shader", default=None, metavar="MODULE:NAME",
                        help="a custom shader program, e.g. examples/toon.py:toon (see the README)")
    parser.add_argument("--watch", action="store_true",
                        help="with --shader FILE.py:NAME: render again each time the file changes (Ctrl+C ends)")
    parser.add_argument("--view", choices=NAMES, default=None,
                        help="a buffer view instead of the shaded image (docs/pipeline.md, 'Buffer views')")
    parser.add_argument("--raw", default=None, metavar="FILE.npy",
                        help="with --view: write the view's values as a numpy array (a PNG only with -o)")
    add_render_flags(parser)


def run(args) -> int:
    from softxenon import shaderfile
    from softxenon.render import Renderer

    if args.watch and not args.shader:
        raise SoftxenonError("--watch needs --shader FILE.py:NAME (the file to watch)")
    if args.watch:
        shaderfile.check(args.shader)  # before the scene loads: a missing file is one line
    if args.raw and not args.view:
        raise SoftxenonError("--raw needs --view NAME: it writes a buffer view's values")
    scene = scene_from_args(args)
    renderer = Renderer()
    if args.watch:
        from softxenon.reload import render_on_change
        # a Renderer per program (the meshes shared): each compiles its program afresh
        return render_on_change(args.shader, lambda program: _render(args, scene, Renderer(renderer.resources),
                                                                      program), quiet=args.quiet)
    program = shaderfile.load(args.shader) if args.shader else None
    _render(args, scene, renderer, program)
    return 0


def _render(args, scene, renderer, program):
    """One image to the output (and with --raw the view's values), and the line that says
    so (unless --quiet)."""
    output = args.output or (None if args.raw else DEFAULT_OUTPUT)
    start = time.perf_counter()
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
        print(f"wrote {' and '.join(map(str, paths))} ({w}x{h}, {what}{name}, {elapsed:.2f} s)", file=sys.stderr,
              flush=True)
