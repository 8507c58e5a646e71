"""The command: its arguments, what it writes, and the picture makers in pipeline order."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from softxenon.errors import SoftxenonError
from softxenon.stages import geometry, pixels
from softxenon.stages.context import Context, StageImage
from softxenon.stages.page import stage_html


def configure(parser):
    """The arguments of ``render`` with a folder for -o, and --quiet."""
    from softxenon.commands import add_scene_arguments

    add_scene_arguments(parser, output_default="stages")
    for action in parser._actions:  # the shared -o help says "PNG"; here it is a folder
        if action.dest == "output":
            action.metavar = "DIR"
            action.help = "the folder to write the pictures and index.html into (default: stages)"
    parser.add_argument("--quiet", "-q", action="store_true", help="print nothing on success")


def run(args) -> int:
    """Write the pictures and the page; one line on stderr unless --quiet."""
    from softxenon.commands import scene_from_args

    scene = scene_from_args(args)
    start = time.perf_counter()
    paths = write_stages(scene, args.output)
    if not args.quiet:
        w, h = scene.size
        print(f"wrote {len(paths) - 1} stage pictures and {paths[-1]} ({w}x{h}, "
              f"{time.perf_counter() - start:.1f} s)", file=sys.stderr)
    return 0


def write_stages(scene, directory) -> list[Path]:
    """Write every stage picture and ``index.html`` into ``directory`` (created if its
    parent exists).  Returns the paths written, index.html last."""
    from softxenon.commands import save_png, write_file

    directory = Path(directory)
    if not directory.is_dir():
        parent = directory.parent if str(directory.parent) else Path(".")
        if not parent.is_dir():
            raise SoftxenonError(f"{directory}: the folder {parent} does not exist")
        try:
            directory.mkdir()
        except OSError as exc:
            raise SoftxenonError(f"{directory}: cannot create the folder ({exc.strerror})") from None
    stages = make_stage_images(scene)
    paths = [save_png(s.image, directory / s.filename) for s in stages]
    page = stage_html(stages, scene).encode("utf-8")
    paths.append(write_file(directory / "index.html", lambda f: f.write(page), "the page"))
    return paths


# the picture makers, in the order the data flows; each returns a StageImage or a list of them
MAKERS = [geometry.model_space, geometry.world_space, geometry.view_space, geometry.clip_space,
          geometry.screen_triangles, pixels.depth_buffer, pixels.perspective_vs_affine, pixels.normals,
          pixels.texture_alone, pixels.mip_levels, pixels.ambient, pixels.diffuse, pixels.specular,
          pixels.gouraud_vs_phong, pixels.final, pixels.buffer_views]


def make_stage_images(scene) -> list[StageImage]:
    """Every stage picture of ``scene`` (a Scene, at its size and shading), in pipeline order."""
    ctx = Context(scene)
    out = []
    shared = {}  # what a maker leaves for a later one: the final frame, the frustum's depth
    for maker in MAKERS:
        result = maker(ctx, shared)
        out.extend(result if isinstance(result, list) else [result])
    for i, s in enumerate(out, 1):
        s.filename = f"{i:02d}_{s.filename}"
    return out

