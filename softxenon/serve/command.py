"""``softxenon serve [SCENE_OR_OBJ]``: the viewer in a browser, for machines with no display.

The frames are rendered here, on the CPU, and streamed to a web page that takes the
viewer's keys and mouse; through an SSH tunnel (``ssh -L 8080:localhost:8080 host``) a
laptop's browser drives a remote machine.  aiohttp is imported only when it runs.
"""

from __future__ import annotations

import asyncio
import secrets
import socket

from softxenon.errors import SoftxenonError

SHUTDOWN_WAIT = 2.0  # seconds Ctrl+C gives the open connections to close


def configure(parser):
    parser.add_argument("scene", nargs="?", default=None,
                        help="a scene file (.toml) or an OBJ model; default: the bundled Xenon scene")
    parser.add_argument("--port", type=int, default=8080, help="the port to listen on (default: 8080; 0: any free one)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="the address to listen on (default: 127.0.0.1, this machine only; any other "
                             "needs the token the server prints with its URL)")
    frames = parser.add_mutually_exclusive_group()
    frames.add_argument("--quality", type=int, default=90, metavar="Q", help="JPEG quality, 1..95 (default: 90)")
    frames.add_argument("--lossless", action="store_true", help="send PNG frames instead of JPEG (exact pixels)")
    parser.add_argument("--size", default=None, metavar="WxH", help="frame size, e.g. 800x600 (default: the scene's)")
    parser.add_argument("--shading", choices=("phong", "gouraud"), default=None,
                        help="initial lighting model (default: the scene's); F switches")
    parser.add_argument("--speed", type=float, default=None, metavar="UNITS",
                        help="camera and light speed, units per second (default: a quarter of the "
                             "camera's distance to its target)")


def run(args) -> int:
    from softxenon.render import Renderer, switchable_programs
    from softxenon.scene import planned_draws, scene_outline
    from softxenon.serve.server import is_loopback
    from softxenon.viewer.loading import SceneLoad

    if not 0 <= args.port <= 65535:
        raise SoftxenonError(f"--port must be between 0 and 65535, not {args.port}")
    if not 1 <= args.quality <= 95:
        raise SoftxenonError(f"--quality must be between 1 and 95, not {args.quality}")
    outline = scene_outline(args.scene).with_options(size=args.size, shading=args.shading)
    token = None if is_loopback(args.host) else secrets.token_hex(24)
    renderer = Renderer()
    try:
        # compiled in the background (softxenon.warmup), as for the window
        plans = planned_draws(outline)
        renderer.warm_up(switchable_programs(outline.shading, plans), plans, loader=True)
        load = SceneLoad(renderer, args.scene, args.size, args.shading)
        asyncio.run(_serve(args, token, renderer, load))
    finally:
        for w in renderer.warmups:
            w.close()  # stopped early: stop compiling
    return 0


async def _serve(args, token, renderer, load):
    from aiohttp import web

    from softxenon.serve.server import make_app
    from softxenon.serve.session import Session
    from softxenon.serve.stream import Stream

    session = Session()
    stream = Stream(session, renderer, load, speed=args.speed, lossless=args.lossless, quality=args.quality)
    app = make_app(session, stream, token)
    runner = web.AppRunner(app, access_log=None, handle_signals=False, shutdown_timeout=SHUTDOWN_WAIT)
    await runner.setup()
    try:
        site = web.TCPSite(runner, args.host, args.port)
        try:
            await site.start()
        except OSError as exc:
            raise SoftxenonError(f"cannot listen on {args.host}:{args.port} ({exc.strerror or exc})") from None
        port = site._server.sockets[0].getsockname()[1]  # the one chosen, with --port 0
        print(f"softxenon: serving the viewer at {url(args.host, port, token)} (Ctrl+C stops)", flush=True)
        await stream.run()  # until Ctrl+C cancels it
    finally:
        await runner.cleanup()  # closes every page's connection (make_app's on_shutdown)
        stream.report()


def url(host: str, port: int, token: str | None) -> str:
    """The page's address as printed: an any-address bind names this machine."""
    if host in ("", "0.0.0.0", "::"):
        host = socket.gethostname()
    if ":" in host:
        host = f"[{host}]"
    return f"http://{host}:{port}/" + (f"?token={token}" if token else "")
