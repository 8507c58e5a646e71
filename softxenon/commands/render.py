"""``softxenon render``: render a scene or an OBJ headless to a PNG on the CPU."""

from __future__ import annotations

import sys
import time

from softxenon.commands import add_render_flags, add_scene_arguments, save_png, scene_from_args
from softxenon.errors import SoftxenonError


def configure(parser):
    add_scene_arguments(parser)
    parser.add_argument("--shader", default=None, metavar="MODULE:NAME",
                        help="a custom shader program, e.g. examples/toon.py:toon (see the README)")
    parser.add_argument("--watch", action="store_true",
                        help="with --shader FILE.py:NAME: render again each time the file changes (Ctrl+C ends)")
    add_render_flags(parser)


def run(args) -> int:
    from softxenon import shaderfile
    from softxenon.render import Renderer

    if args.watch and not args.shader:
        raise SoftxenonError("--watch needs --shader FILE.py:NAME (the file to watch)")
    if args.watch:
        shaderfile.check(args.shader)  # before the scene loads: a missing file is one line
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
    """One image to ``args.output``, and the line that says so (unless --quiet)."""
    start = time.perf_counter()
    image = renderer.render(scene, program=program, cull_back=args.cull)
    elapsed = time.perf_counter() - start
    path = save_png(image, args.output)
    if not args.quiet:
        for mesh in renderer.resources.meshes.values():  # what the loader skipped or doubted
            for warning in mesh.warnings:
                print(f"softxenon: warning: {warning}", file=sys.stderr)
        w, h = scene.size
        name = program.name if program else scene.shading
        print(f"wrote {path} ({w}x{h}, {name}, {elapsed:.2f} s)", file=sys.stderr, flush=True)
