"""Helpers shared by the command-line commands."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from softxenon.errors import SoftxenonError


def add_scene_arguments(parser, output_default="softxenon.png"):
    """The arguments ``render``, ``reference`` and ``stages`` share."""
    parser.add_argument("scene", nargs="?", default=None,
                        help="a scene file (.toml) or an OBJ model; default: the bundled Xenon scene")
    parser.add_argument("-o", "--output", default=output_default, help=f"output PNG (default: {output_default})")
    parser.add_argument("--size", default=None, metavar="WxH", help="image size, e.g. 800x600 (default: the scene's)")
    parser.add_argument("--shading", choices=("phong", "gouraud"), default=None,
                        help="lighting model (default: the scene's)")


def add_render_flags(parser):
    """The flags ``render`` and ``reference`` share besides the scene arguments."""
    parser.add_argument("--cull", action="store_true", help="cull back faces (off by default, as in the seed)")
    parser.add_argument("--quiet", "-q", action="store_true", help="print nothing on success")


def scene_from_args(args):
    """The scene the command line names; a long load says how far it got (unless -q)."""
    from softxenon import progress
    from softxenon.scene import load_scene_or_obj
    progress.show_on_terminal(not getattr(args, "quiet", False))
    scene = load_scene_or_obj(args.scene)
    return scene.with_options(size=args.size, shading=args.shading)


def save_png(image: np.ndarray, path) -> Path:
    """Write a PNG atomically (see :func:`write_file`)."""
    from PIL import Image

    return write_file(path, lambda f: Image.fromarray(image).save(f, format="PNG"), "the image")


def write_file(path, write, what="the file") -> Path:
    """Write ``path`` atomically: ``write(f)`` fills a temporary file beside it (binary), which
    then replaces it, so a failed or interrupted run never leaves a truncated file behind."""
    path = Path(path)
    if path.is_dir():
        raise SoftxenonError(f"{path}: is a folder; give {what} a file name")
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise SoftxenonError(f"{path}: the folder {directory} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise SoftxenonError(f"{path}: cannot write here ({exc.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        umask = os.umask(0)  # mkstemp makes the file 0600; give it the usual permissions
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise SoftxenonError(f"{path}: cannot write {what} ({exc})") from None
        raise
    return path
