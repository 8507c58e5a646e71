"""Shaders that reload: ``--shader FILE.py:NAME --watch`` on ``view`` and ``render``.

:class:`Watcher` looks at the shader file a few times a second and says when its
contents have changed and settled (the same on two looks in a row, so a save caught
half-written waits for the rest).

In the viewer, :class:`ShaderReloader` keeps the newest program that compiled, on a
thread of its own, while the frames go on with the program they have: the file is run
and linked here (quick; a syntax error shows at once), its kernels are compiled by a
worker process (softxenon.warmup's, kept for the session), which fills the disk cache,
and are then loaded here from there.  Not compiled on the thread: numba's compiler holds
the GIL and would freeze the frames.  An edited file gives a new program, never a stale
one: its source is hashed into the linked module's name, which keys the kernel cache
(softxenon.raster.program.link).  An error (syntax, typing, numba) is one line in the
readout, with the file and the line, and the program that was drawing stays.

``softxenon render --watch`` (:func:`render_on_change`) renders again on each change,
compiling where it runs: it has no frames to keep going.
"""

from __future__ import annotations

import hashlib
import sys
import threading
import time
from pathlib import Path

from softxenon import shaderfile, warmup
from softxenon.errors import SoftxenonError
from softxenon.raster import program as programs

POLL = 0.25       # seconds between looks at the file
LIVE_NOTE = 4.0   # seconds the readout says a new program is live


class Watcher:
    """Whether a file's contents changed since the last change it reported (or since
    :meth:`mark`), once they have stayed the same for one more look."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.reported = self.seen = self.contents()

    def contents(self) -> str | None:
        """The SHA-256 of the file's bytes, or None while there is no file to read."""
        try:
            return hashlib.sha256(self.path.read_bytes()).hexdigest()
        except OSError:
            return None

    def mark(self) -> None:
        """What the file holds now counts as seen and reported (it is about to be loaded)."""
        self.reported = self.seen = self.contents()

    def poll(self) -> bool:
        now = self.contents()
        settled, self.seen = now == self.seen, now
        if settled and now != self.reported:
            self.reported = now
            return True
        return False


class ShaderReloader:
    """A user's shader program for the viewer's frames: :attr:`program` is the newest one
    that compiled (None before the first), :meth:`note` the readout's line about it.  It
    loads the file once, and with ``watch`` again on each change, in the background."""

    def __init__(self, spec: str, draws, watch: bool):
        self.path = shaderfile.check(spec)
        self.name = spec.rpartition(":")[2]
        self.spec = f"{self.path}:{self.name}"  # absolute: the worker may run elsewhere
        self.program = None
        self.draws, self.watch = draws, watch
        self._note = ("compiling", f"compiling {self.name}...", time.monotonic())  # kind, text, since
        self._worker = None
        self._closing = threading.Event()
        self._watcher = Watcher(self.path)
        self._thread = threading.Thread(target=self._run, name="softxenon-reload", daemon=True)
        self._thread.start()

    def note(self) -> str | None:
        """"compiling flat... 3 s", "shader reloaded: flat" for a few seconds, or the
        last error ("shader error: flat.py:12: ...") until a newer program compiles."""
        kind, text, since = self._note
        age = time.monotonic() - since
        if kind == "compiling":
            return f"{text} {age:.0f} s"
        return text if kind == "error" or age < LIVE_NOTE else None

    def close(self) -> None:
        """Stop watching, and stop the worker if it is compiling."""
        self._closing.set()
        if self._worker is not None and self._worker.poll() is None:
            self._worker.kill()
            self._worker.wait()
        self._thread.join(timeout=10)

    def _run(self):
        self._build()
        while self.watch and not self._closing.wait(POLL):
            if self._watcher.poll():
                self._build()

    def _build(self, tries=3):
        started = time.monotonic()
        self._note = ("compiling", f"compiling {self.name}...", started)
        try:
            for _ in range(tries):  # again if the file changed while the worker compiled it
                self._watcher.mark()
                program = shaderfile.load(self.spec)
                if self._compile(program):
                    break
            else:
                raise shaderfile.ShaderError(f"{self.path.name}: it changed each time it compiled")
        except Exception as exc:  # noqa: BLE001 - the user's shader: said, and the old program stays
            if not self._closing.is_set():
                why = exc if isinstance(exc, SoftxenonError) else shaderfile.describe(exc, self.path)
                self._note = ("error", f"shader error: {why}", time.monotonic())
                print(f"softxenon: shader error: {why}", file=sys.stderr, flush=True)
            return
        verb = "reloaded" if self.program is not None else "live"
        self.program = program
        self._note = ("live", f"shader {verb}: {self.name}", time.monotonic())
        print(f"softxenon: shader {verb}: {self.name} ({time.monotonic() - started:.1f} s)",
              file=sys.stderr, flush=True)

    def _compile(self, program) -> bool:
        """The program's kernels, compiled by the worker unless the disk cache has them,
        then loaded here from the cache (tens of milliseconds).  False if the worker
        compiled another text: the file changed after it was loaded here."""
        if not programs.JIT_ENABLED:
            return True
        filters = warmup.filters_of(program, self.draws)
        for f in filters:
            if not warmup.cached(program, f):
                self._ask_worker(f"{self.spec} {f}")
        if not all(warmup.cached(program, f) for f in filters):
            return False
        for f in filters:
            warmup.compile_program(program, f)
        return True

    def _ask_worker(self, job):
        if self._worker is None or self._worker.poll() is not None:
            self._worker = warmup.start_worker()
        try:
            self._worker.stdin.write(job + "\n")
            self._worker.stdin.flush()
            reply = self._worker.stdout.readline().strip()
        except (OSError, ValueError):  # the worker is gone (killed by close())
            reply = ""
        if reply != "done":
            raise shaderfile.ShaderError(reply.removeprefix("error: ") or "the compiling process stopped")


def render_on_change(spec: str, render, quiet: bool = False) -> int:
    """``softxenon render --shader FILE.py:NAME --watch``: ``render(program)`` now and after
    each change of the file, one line each (``render`` prints its own), an error in the
    shader as one line instead; Ctrl+C ends it with status 130."""
    path = shaderfile.check(spec)
    watcher = Watcher(path)
    if not quiet:
        print(f"softxenon: watching {path} (Ctrl+C to stop)", file=sys.stderr, flush=True)
    try:
        while True:
            watcher.mark()
            try:
                program = shaderfile.load(spec)
                render(program)
            except shaderfile.ShaderError as exc:
                print(f"softxenon: shader error: {exc}", file=sys.stderr, flush=True)
            except SoftxenonError:
                raise  # not the shader's: the output or the scene
            except Exception as exc:  # noqa: BLE001 - numba on the user's code
                print(f"softxenon: shader error: {shaderfile.describe(exc, path)}", file=sys.stderr, flush=True)
            while not watcher.poll():
                time.sleep(POLL)
    except KeyboardInterrupt:
        return 130
