"""The browser's keys as the viewer's controls name them: ``KeyboardEvent.code`` (the
physical key, whatever the layout types there) -> the plain key names of
:mod:`softxenon.viewer.controls`, as the GLFW window translates its own key codes.

Every key the window knows is here, so a key the controls module learns (V for the
buffer views, say) works in the browser as soon as it works in the window.  Escape is not: it quits the
window, but one page must not stop a server that others are using (Ctrl+C does).
"""

from __future__ import annotations

CODES = {f"Key{c}": c for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZ"}
CODES.update({f"Digit{i}": str(i) for i in range(10)})
CODES.update({f"Numpad{i}": f"KP_{i}" for i in range(10)})
CODES.update({f"F{i}": f"F{i}" for i in range(1, 13)})
CODES.update({"ArrowUp": "UP", "ArrowDown": "DOWN", "ArrowLeft": "LEFT", "ArrowRight": "RIGHT",
              "Tab": "TAB", "Space": "SPACE", "ShiftLeft": "SHIFT", "ShiftRight": "SHIFT"})

BUTTONS = {0: "LEFT", 1: "MIDDLE", 2: "RIGHT"}  # MouseEvent.button -> the controls' names


def key_name(code: str) -> str | None:
    """The controls' name for a ``KeyboardEvent.code``, or None for a key they never take."""
    return CODES.get(code)


def wheel_notches(delta_y: float, delta_mode: int) -> float:
    """A WheelEvent's deltaY as scroll notches, up positive as GLFW counts them: 100 pixels
    (Chromium's and Firefox's notch), 3 lines, or one page is a notch."""
    per_notch = {0: 100.0, 1: 3.0, 2: 1.0}.get(int(delta_mode), 100.0)
    return -float(delta_y) / per_notch
