"""A one-line progress indicator on stderr, for work that takes more than about a second.

Long work runs in ``with task("loading big.obj") as tell:`` and calls ``tell(fraction)``
now and then.  Nothing is printed unless a command asked for it
(:func:`show_on_terminal`, which the commands call unless ``-q``) and stderr is a
terminal, and nothing before the task has run for :data:`DELAY` seconds; the line is
rewritten in place and erased when the task ends, so the command's own output follows
as if it had not been there.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

DELAY = 1.0  # seconds before a task's line first appears
_stream = None  # where lines go: set by show_on_terminal, None to print nothing
_listener = None  # told of every tell as well: set by listen


def listen(callback=None):
    """From now on, also call ``callback(label, fraction)`` at every tell, at once and
    from the thread doing the work (the viewer shows it in its window); None stops."""
    global _listener
    _listener = callback


def show_on_terminal(enabled: bool = True, stream=None):
    """Show tasks' progress from now on (on ``stream``, default stderr) if it is a
    terminal; ``enabled`` False (``-q``) shows nothing."""
    global _stream
    stream = stream if stream is not None else sys.stderr
    _stream = stream if enabled and stream.isatty() else None


@contextmanager
def task(label: str):
    """Yield ``tell(fraction)`` for the work in the with-block (fraction 0 to 1)."""
    stream, listener, start, shown = _stream, _listener, time.perf_counter(), [0]

    def tell(fraction: float):
        if listener is not None:
            listener(label, fraction)
        if stream is None or time.perf_counter() - start < DELAY:
            return
        line = f"softxenon: {label}: {100 * min(max(fraction, 0.0), 1.0):3.0f}%"
        stream.write("\r" + line.ljust(shown[0]))
        stream.flush()
        shown[0] = max(shown[0], len(line))

    try:
        yield tell
    finally:
        if shown[0]:
            stream.write("\r" + " " * shown[0] + "\r")
            stream.flush()
