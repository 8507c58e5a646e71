"""The state every page drives, and the messages the pages send: no networking here.

One :class:`~softxenon.viewer.controls.ViewerState` for the whole server, changed only
through the controls module, as the GLFW window changes its own.  Each connected page is
a :class:`Client`, which remembers what it holds down, so that one page letting go of a
key (or losing focus, or going away) releases what that page held and nothing else.

A page's messages are small JSON objects, one per event (``KeyboardEvent.code`` as it
is, and the wheel's raw delta: :mod:`softxenon.serve.keys` translates them)::

    {"type": "key", "code": "KeyW", "down": true}       key down (repeats are not sent) / up
    {"type": "wheel", "deltaY": -100, "deltaMode": 0}   the mouse wheel over the picture
    {"type": "button", "button": 2, "down": true}       a mouse button (2: the right one)
    {"type": "move", "dx": 4, "dy": -1}                 the mouse moved (while looking)
    {"type": "click", "x": 40, "y": 12}                 a left click on the frame's pixel (40, 12),
                                                        from its top-left: its history, or none
    {"type": "blur"}                                    the page lost focus
    {"type": "ack", "frame": 12}                        frame 12 has come

Frames go out with backpressure (:meth:`Client.next_frame`): a page has at most one
frame on its way; any frame made meanwhile is not sent to it, only the newest once it
acknowledges, so a slow link lowers that page's frame rate and nothing piles up.  The
loop renders at most one frame ahead of a page (:meth:`Session.anyone_ready`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

from softxenon.serve import keys
from softxenon.viewer import controls

MAX_MESSAGE = 1024  # characters: a page's messages are a few dozen
MAX_MOVE = 10000.0  # pixels: a mouse move or a wheel delta beyond this is not a real one


class MessageError(ValueError):
    """A message that is not one of the page's: dropped (with one log line)."""


@dataclass
class Frame:
    """A frame as it goes to the pages: its number and the bytes of its message."""
    number: int
    payload: bytes


@dataclass(eq=False)  # each page is itself, whatever it holds
class Client:
    """One connected page."""
    name: str                                  # for log lines: its address and a number
    held: set = field(default_factory=set)     # the controls' key names it holds down
    buttons: set = field(default_factory=set)  # the mouse buttons it holds ("RIGHT": looking)
    sent: int = 0                              # the number of the last frame sent to it
    in_flight: bool = False                    # that frame is not acknowledged yet
    requests: list = field(default_factory=list)  # one-shot actions it asked for: "screenshot"
    outbox: list = field(default_factory=list)    # messages for it alone (a screenshot), in order

    def next_frame(self, latest: Frame | None) -> Frame | None:
        """The frame to send now, if any: the newest, when the page has taken the last
        one it was sent (never two on their way at once, never an older one)."""
        if latest is None or self.in_flight or latest.number <= self.sent:
            return None
        self.sent, self.in_flight = latest.number, True
        return latest

    def ack(self, number: int) -> None:
        if number == self.sent:
            self.in_flight = False


class Session:
    """The shared state (None until the scene is loaded) and the connected pages."""

    def __init__(self, state: controls.ViewerState | None = None):
        self.state = state
        self.clients: list[Client] = []
        self._count = 0

    def connect(self, address: str) -> Client:
        self._count += 1
        client = Client(f"{address} #{self._count}")
        self.clients.append(client)
        return client

    def disconnect(self, client: Client) -> None:
        """A page went away (closed, or the link broke): what it held is let go."""
        self.release(client)
        if client in self.clients:
            self.clients.remove(client)

    def anyone_ready(self, latest: Frame | None = None) -> bool:
        """Whether rendering a new frame now is of use to some page (else it is wasted):
        one that could take it at once, or one whose frame on its way is ``latest``, the
        newest (then the next renders while that page decodes: one frame ahead, never more)."""
        newest = latest.number if latest is not None else 0
        return any(not c.in_flight or c.sent >= newest for c in self.clients)

    # --- a page's events, through the controls module -------------------------------

    def handle(self, client: Client, text) -> None:
        """One message from ``client``; raises MessageError for anything but a page's
        message (which changes nothing)."""
        message = parse(text)
        self._event(client, message)
        if self.state is not None:  # what the event asked for (P: a screenshot) is this page's
            client.requests += controls.take_requests(self.state)

    def _event(self, client, message):
        kind = message["type"]
        if kind == "ack":
            client.ack(_number(message, "frame", 0, 2 ** 53))
            return
        if kind == "blur":
            self.release(client)
            return
        if kind == "key":
            name, down = keys.key_name(_string(message, "code")), _flag(message, "down")
            if name is not None:
                self._key(client, name, down)
        elif kind == "wheel":
            notches = keys.wheel_notches(_number(message, "deltaY", -MAX_MOVE, MAX_MOVE),
                                         _number(message, "deltaMode", 0, 2))
            if self.state is not None:
                controls.scroll(self.state, notches)
        elif kind == "button":
            button = keys.BUTTONS.get(_number(message, "button", 0, 4))
            self._button(client, button, _flag(message, "down"))
        elif kind == "click":
            size = (self.state.width, self.state.height) if self.state is not None else (MAX_MOVE, MAX_MOVE)
            x, y = (_index(message, k, n) for k, n in zip(("x", "y"), size))
            if self.state is not None:
                controls.click(self.state, x, y)
        elif kind == "move":
            dx, dy = (_number(message, k, -MAX_MOVE, MAX_MOVE) for k in ("dx", "dy"))
            if self.state is not None:
                controls.mouse_move(self.state, dx, dy)
        else:
            raise MessageError(f"unknown type {kind!r}")

    def release(self, client: Client) -> None:
        """Let go of everything ``client`` holds (its page lost focus: the key-ups will
        not come) but not what other pages hold; with no other page holding anything,
        that is controls.focus_lost, as for the window."""
        for name in sorted(client.held):
            self._key(client, name, False)
        for button in sorted(client.buttons):
            self._button(client, button, False)
        if self.state is not None and not any(c.held or c.buttons for c in self.clients if c is not client):
            controls.focus_lost(self.state)

    def _key(self, client, name, down):
        if self.state is None:  # still loading: nothing to drive yet
            return
        if down and name not in client.held:
            client.held.add(name)
            controls.key_down(self.state, name)
        elif not down and name in client.held:
            client.held.discard(name)
            if not any(name in c.held for c in self.clients if c is not client):
                controls.key_up(self.state, name)

    def _button(self, client, button, down):
        if self.state is None or button is None or (button in client.buttons) == down:
            return
        (client.buttons.add if down else client.buttons.discard)(button)
        if down or not any(button in c.buttons for c in self.clients if c is not client):
            controls.mouse_button(self.state, button, down)


# --- checking a message --------------------------------------------------------------------

def parse(text) -> dict:
    """A page's message as a dict with a string "type", or MessageError saying why not."""
    if not isinstance(text, str):
        raise MessageError("not a text message")
    if len(text) > MAX_MESSAGE:
        raise MessageError(f"{len(text)} characters, more than {MAX_MESSAGE}")
    try:
        message = json.loads(text)
    except (ValueError, RecursionError):
        raise MessageError("not JSON") from None
    if not isinstance(message, dict) or not isinstance(message.get("type"), str):
        raise MessageError("not an object with a type")
    return message


def _string(message, key) -> str:
    value = message.get(key)
    if not isinstance(value, str):
        raise MessageError(f"{key} is not a string")
    return value


def _flag(message, key) -> bool:
    value = message.get(key)
    if not isinstance(value, bool):
        raise MessageError(f"{key} is not true or false")
    return value


def _index(message, key, n) -> int:
    """A pixel's coordinate: a whole number from 0 to n - 1."""
    value = message.get(key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise MessageError(f"{key} is not a whole number")
    if not 0 <= value < n:
        raise MessageError(f"{key} {value} is outside the frame (0..{int(n) - 1})")
    return value


def _number(message, key, lo, hi) -> float:
    value = message.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MessageError(f"{key} is not a number")
    if not lo <= value <= hi:
        raise MessageError(f"{key} {value} is outside {lo}..{hi}")
    return value
