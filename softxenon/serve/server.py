"""The HTTP and WebSocket side of ``softxenon serve`` (aiohttp): three paths and nothing else.

    GET /            the page (page.html, shipped in the package)
    GET /viewer.js   its script
    GET /frames      the WebSocket: frames, the readout and the pixel history out, the page's events in

Safety: bound beyond loopback, every request must carry the token printed with the URL
(``?token=...``; the page's answer sets it as a cookie, which its script and WebSocket
then send); bound to loopback, a request must name a loopback host (no DNS rebinding).
A WebSocket must come from the page itself (its Origin is this server), so that another
site open in the same browser cannot drive the viewer.  A message that is not one of the
page's is dropped with one log line and the connection stays up.
"""

from __future__ import annotations

import asyncio
import hmac
import weakref
import ipaddress
import json
import sys
from importlib import resources

from aiohttp import WSMsgType, web

from softxenon.serve import keys
from softxenon.serve.session import MessageError, Session
from softxenon.viewer import controls

PAGE, SCRIPT, FRAMES = "/", "/viewer.js", "/frames"
COOKIE = "softxenon-token"
MAX_WS_MESSAGE = 1 << 20  # bytes: aiohttp closes a connection past this (memory stays bounded)
HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "Content-Security-Policy": "default-src 'self'; img-src 'self' blob: data:; "
                               "style-src 'self' 'unsafe-inline'; connect-src 'self' ws: wss:; frame-ancestors 'none'",
}


def log(text: str) -> None:
    print(f"softxenon: serve: {text}", file=sys.stderr, flush=True)


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address, without a port) is this machine only."""
    host = host.strip("[]")
    if host.lower() in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _host_of(header: str) -> str:
    """The host of a Host header, without its port."""
    if header.startswith("["):
        return header[1:header.find("]")] if "]" in header else header
    return header.rsplit(":", 1)[0] if header.count(":") == 1 else header


def hello() -> str:
    """The first message on a connection: which codes to send, and the help's rows."""
    rows = [list(row) if row[0] != "left click" else [row[0], "pixel history (again or its x: hide)"]
            for row in controls.HELP if row[0] != "Esc"]  # Escape stays in the browser
    return json.dumps({"type": "hello", "codes": sorted(keys.CODES), "help": rows})


def make_app(session: Session, stream, token: str | None = None) -> web.Application:
    """The application: ``token`` None serves loopback clients only, without a token."""
    page = resources.files("softxenon.serve").joinpath("page.html").read_bytes()
    script = resources.files("softxenon.serve").joinpath("viewer.js").read_bytes()

    @web.middleware
    async def guard(request, handler):
        refusal = _refusal(request, token)
        if refusal is not None:
            log(f"refused {request.method} {request.path} from {request.remote}: {refusal}")
            raise web.HTTPForbidden(text=f"softxenon serve: {refusal}\n")
        response = await handler(request)
        if response.prepared:  # the WebSocket, done
            return response
        response.headers.update(HEADERS)
        if token is not None and request.path == PAGE:
            response.set_cookie(COOKIE, token, httponly=True, samesite="Strict")
        return response

    async def serve_page(request):
        return web.Response(body=page, content_type="text/html", charset="utf-8")

    async def serve_script(request):
        return web.Response(body=script, content_type="text/javascript", charset="utf-8")

    sockets = weakref.WeakSet()

    async def serve_frames(request):
        return await _connection(request, session, stream, sockets)

    async def close_all(app):  # the server stops: every page is told at once
        for ws in list(sockets):
            await ws.close(code=1001, message=b"the server stopped")

    app = web.Application(middlewares=[guard], client_max_size=4096)
    app.on_shutdown.append(close_all)
    app.router.add_get(PAGE, serve_page)
    app.router.add_get(SCRIPT, serve_script)
    app.router.add_get(FRAMES, serve_frames)
    return app


def _refusal(request, token) -> str | None:
    """Why ``request`` is refused, or None."""
    if token is not None:
        given = request.query.get("token") or request.cookies.get(COOKIE) or ""
        if not hmac.compare_digest(given.encode(), token.encode()):
            return "no token or a wrong one (open the URL the server printed, with its ?token=)"
    elif not is_loopback(_host_of(request.host)):
        return f"host {request.host!r} is not this machine's loopback name"
    origin = request.headers.get("Origin")
    if request.path == FRAMES and origin is not None and origin not in (f"http://{request.host}",
                                                                         f"https://{request.host}"):
        return f"a WebSocket from another site ({origin})"
    return None


async def _connection(request, session: Session, stream, sockets):
    """One page's WebSocket: its events in, a sender task's frames out, until it closes."""
    ws = web.WebSocketResponse(compress=False, max_msg_size=MAX_WS_MESSAGE, heartbeat=30.0)
    await ws.prepare(request)
    sockets.add(ws)
    client = session.connect(request.remote or "?")
    wake = stream.listen(client)
    sender = asyncio.create_task(_send(ws, client, stream, wake))
    try:
        await ws.send_str(hello())
        async for msg in ws:
            if msg.type == WSMsgType.TEXT:
                try:
                    session.handle(client, msg.data)
                except MessageError as exc:
                    log(f"dropped a message from {client.name}: {exc}")
                else:
                    wake.set()  # an ack frees it for the newest frame
                    stream.wake()
            elif msg.type == WSMsgType.BINARY:
                log(f"dropped a message from {client.name}: binary, {len(msg.data)} bytes")
            elif msg.type == WSMsgType.ERROR:
                log(f"closed the connection of {client.name}: {ws.exception()}")
    except (ConnectionError, asyncio.CancelledError):
        pass  # the link broke, or the server stops: what the page held is let go below
    finally:
        sender.cancel()
        stream.forget(client)
        session.disconnect(client)
        stream.wake()
    return ws


async def _send(ws, client, stream, wake):
    """What ``client`` is to get, newest first, never queued: the readout and the pixel
    history when they changed, its screenshots, and the newest frame once it has taken the
    last (Client.next_frame)."""
    status = inspection = None
    try:
        while not ws.closed:
            await wake.wait()
            wake.clear()
            if stream.status != status:
                status = stream.status
                await ws.send_str(status)
            if stream.inspection != inspection:
                inspection = stream.inspection
                await ws.send_str(inspection)
            while client.outbox:
                await ws.send_bytes(client.outbox.pop(0))
            frame = client.next_frame(stream.latest)
            if frame is not None:
                await ws.send_bytes(frame.payload)
    except (ConnectionError, RuntimeError):
        pass  # closed mid-send: the connection's handler cleans up
