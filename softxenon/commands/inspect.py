"""``softxenon inspect``: the history of one pixel, every fragment that covered it in draw
order with its depth test, and how the winner got its colour (softxenon.pixel_history)."""

from __future__ import annotations

from softxenon.errors import SoftxenonError


def configure(parser):
    parser.add_argument("scene", nargs="?", default=None,
                        help="a scene file (.toml) or an OBJ model; default: the bundled Xenon scene")
    parser.add_argument("--pixel", required=True, metavar="X,Y",
                        help="the pixel, from the image's top-left corner, as in the PNG")
    parser.add_argument("--size", default=None, metavar="WxH", help="image size, e.g. 800x600 (default: the scene's)")
    parser.add_argument("--shading", choices=("phong", "gouraud"), default=None,
                        help="lighting model (default: the scene's)")
    parser.add_argument("--cull", action="store_true", help="cull back faces, as render --cull")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.add_argument("--no-reference", action="store_true",
                        help="leave out the OpenGL reference's colour (it costs a GL render)")


def parse_pixel(text: str) -> tuple:
    """'X,Y' -> (x, y)."""
    parts = text.split(",")
    try:
        x, y = (int(p) for p in parts)
    except ValueError:
        raise SoftxenonError(f"--pixel must be two whole numbers X,Y (e.g. 400,300), not {text!r}") from None
    return x, y


def run(args) -> int:
    from softxenon.commands import scene_from_args
    from softxenon.pixel_history import history_text, pixel_history

    x, y = parse_pixel(args.pixel)
    args.quiet = args.json  # progress lines go to stderr; quiet anyway for scripts
    scene = scene_from_args(args)
    history = pixel_history(scene, x, y, cull_back=args.cull, reference=not args.no_reference)
    print(history.to_json() if args.json else history_text(history))
    return 0
