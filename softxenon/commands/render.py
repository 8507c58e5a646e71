"""``softxenon render``: render a scene or an OBJ headless to a PNG on the CPU."""

from __future__ import annotations

import sys
import time

from softxenon.commands import add_render_flags, add_scene_arguments, save_png, scene_from_args


def configure(parser):
    add_scene_arguments(parser)
    parser.add_argument("--shader", default=None, metavar="MODULE:NAME",
                        help="a custom shader program, e.g. examples/toon.py:toon (see the README)")
    add_render_flags(parser)


def run(args) -> int:
    from softxenon.render import Renderer
    from softxenon.shaders import load_program

    scene = scene_from_args(args)
    program = load_program(args.shader) if args.shader else None
    start = time.perf_counter()
    renderer = Renderer()
    image = renderer.render(scene, program=program, cull_back=args.cull)
    elapsed = time.perf_counter() - start
    path = save_png(image, args.output)
    if not args.quiet:
        for mesh in renderer.resources.meshes.values():  # what the loader skipped or doubted
            for warning in mesh.warnings:
                print(f"softxenon: warning: {warning}", file=sys.stderr)
        w, h = scene.size
        name = program.name if program else scene.shading
        print(f"wrote {path} ({w}x{h}, {name}, {elapsed:.2f} s)", file=sys.stderr)
    return 0
