"""Compiling the shader programs before they are needed, in worker processes.

From an empty kernel cache numba compiles, for each shader program, its kernels once per
texture filter the scene uses (the filter is part of the texture's type:
``raster.texture.filter_of``), seconds each, and the pipeline's own stages once.  Done
where a frame first needs them, that froze the viewer for half a minute.  Here the
compiles run in worker processes, one per core, which write numba's disk cache; the
process that draws then loads the machine code from there.  Not in a thread: numba's
compiler is Python and would hold the GIL most of the time, starving the viewer's loop.

A job is one program and one filter, e.g. ``("phong", "mipmap")``, or :data:`LOADER`, the
OBJ loader's kernels (softxenon.obj.compile_loader), which the viewer puts first so that
its meshes are read while the programs compile; a worker takes the next job as soon as it
has finished one.  The first program job also draws a triangle through the whole
pipeline, so that its own stages (clip, setup, the visibility pass, the read-backs) are
compiled, once; the others compile only their program's kernels (:meth:`Pipeline.compile`).
Once a worker has done a job, the thread here that fed it runs the same job again, which
now loads the machine code from the disk cache (quick, and the viewer's frames go on
meanwhile); then the job counts as finished.  (Not the loader's: the load that waits for
it loads its machine code.)
Only the built-in programs go to a Warmup, whose workers import them by name (the debug
program of the buffer views, softxenon/views.py, among them): any other is compiled where
it is first drawn.  A worker also takes a user's shader file by its
``/path/to/file.py:NAME`` spec, loaded from its source as it is now (softxenon.shaderfile):
the viewer's ``--shader FILE.py:NAME`` compiles it so (softxenon.reload).

A worker on its own (the job lines it reads on stdin; "done" or "error: ..." after each):

    printf 'loader\ndraw phong mipmap\n' | python -m softxenon.warmup
    echo "$PWD/examples/toon.py:toon mipmap" | python -m softxenon.warmup
"""

from __future__ import annotations

import atexit
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np

from softxenon.raster import program as programs
from softxenon.shaders import GOURAUD, PHONG, UNLIT
from softxenon.shaders.debug import DEBUG, debug_uniforms

BUILTIN = {p.name: p for p in (PHONG, GOURAUD, UNLIT, DEBUG)}  # what a worker finds by name
LOADER = ("loader", "")  # the job that compiles the OBJ loader's kernels


def loader_jobs() -> list[tuple[str, str]]:
    """[LOADER] if the disk cache does not hold the loader's machine code, else []."""
    from softxenon.obj import loader_on_disk
    return [] if loader_on_disk() else [LOADER]


def _texture(filter: str):
    """A texture with this filter: its numba type, what the kernels are compiled for, is
    that of every texture with the same filter."""
    from softxenon.raster.texture import build_texture
    from softxenon.textures import WHITE_TEXTURE
    return build_texture(WHITE_TEXTURE, filter)


def filters_of(program, draws) -> list[str]:
    """The texture filters ``program`` draws with in a frame of ``draws``: the unlit
    program draws the light marker, the others the lit draws."""
    return sorted({d.filter for d in draws if d.unlit == (program is UNLIT)})


def needed_jobs(program_list, draws) -> list[tuple[str, str]]:
    """The jobs (program name, filter), in the order of ``program_list``, that drawing
    ``draws`` with these programs needs and the disk cache does not hold; built-in
    programs only."""
    jobs = []
    for p in program_list:
        if BUILTIN.get(p.name) is not p:
            continue
        jobs += [(p.name, f) for f in filters_of(p, draws) if (p.name, f) not in jobs and not cached(p, f)]
    return jobs


def cached(program, filter: str) -> bool:
    """Whether the disk cache holds ``program``'s kernels for textures with ``filter``."""
    return programs.has_disk_cache(programs.link(program), _texture(filter))


def compile_program(program, filter: str, draw: bool = False) -> None:
    """Compile ``program``'s kernels for textures with ``filter``, or load them from the
    disk cache (numba writes what it compiles there); with ``draw``, by drawing a
    triangle with them through the whole pipeline, which compiles its own stages too."""
    from softxenon.raster.pipeline import Pipeline
    from softxenon.scene import Light, MaterialParams
    from softxenon.shaders import make_uniforms

    texture = _texture(filter)
    eye = np.eye(4)
    uniforms = make_uniforms(eye, eye, eye, (0.0, 0.0, 1.0), Light(), MaterialParams())
    if program is DEBUG:  # its uniforms add a mode and a capture array (the buffer views)
        uniforms = debug_uniforms(uniforms, 0)
    pipeline = Pipeline(8, 8, threads=1)
    if not draw:
        pipeline.compile(program, uniforms, texture)
        return
    # a triangle over most of the 8x8 framebuffer: x y z, u v, nx ny nz
    vertices = np.array([[-1, -1, 0, 0, 0, 0, 0, 1], [1, -1, 0, 1, 0, 0, 0, 1], [0, 1, 0, 0.5, 1, 0, 0, 1]],
                        dtype=np.float32)
    indices = np.arange(3, dtype=np.uint32)
    for read_back in (pipeline.image, pipeline.image_bgra):  # softxenon render's, the viewer's
        pipeline.clear()
        pipeline.queue(program, vertices, indices, uniforms, texture)
        read_back()
    pipeline.clear()
    pipeline.image()  # a frame with nothing drawn: the plain clear and read-back


def _worker() -> int:
    """Jobs from stdin, one a line ("phong mipmap", "draw phong mipmap", "loader", or a
    shader file's "/path/file.py:NAME mipmap"), until it closes; one line on stdout after
    each: "done", or "error: what went wrong" (for a shader file: "file.py:LINE: reason")."""
    from softxenon import shaderfile

    # Ctrl+C in a terminal reaches the whole process group: the parent stops its workers
    # (Warmup.close), and a worker must not print a traceback meanwhile
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for line in sys.stdin:
        head, _, filter = line.strip().rpartition(" ")
        draw = head.startswith("draw ")
        name = head.removeprefix("draw ")
        try:
            if line.strip() == LOADER[0]:
                from softxenon.obj import compile_loader
                compile_loader()
            else:
                program = shaderfile.load(name) if ":" in name else BUILTIN[name]
                compile_program(program, filter, draw=draw)
            print("done", flush=True)
        except Exception as exc:  # noqa: BLE001 - reported; the parent decides what to do
            path = shaderfile.split(name)
            why = (str(exc) if isinstance(exc, shaderfile.ShaderError) else
                   shaderfile.describe(exc, path[0]) if path else f"{type(exc).__name__}: {exc}")
            print(f"error: {why}".replace("\n", " "), flush=True)
    return 0


def start_worker() -> subprocess.Popen:
    """A worker process (:func:`_worker`), its stdin and stdout text pipes."""
    return subprocess.Popen([sys.executable, "-m", "softxenon.warmup"], env=_worker_env(), text=True,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE)


def _worker_env() -> dict:
    """This process's environment (the cache folders, numba's CPU settings: the workers
    must compile what this process will look up), with this copy of softxenon first on
    the path."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


class Warmup:
    """Jobs compiled by worker processes in the background: as many workers as cores
    (at most one per job), each fed the next job by a thread of this process that waits
    on its pipe.  :meth:`pending` says whether a program's kernels are not all here yet,
    :meth:`wait` waits for them.  A job that fails (or a worker that dies) counts as
    finished: the program is then compiled where it is drawn, with a warning."""

    def __init__(self, jobs: list[tuple[str, str]], workers: int | None = None):
        self.jobs = list(jobs)
        self._todo = list(jobs)
        self._left = {}  # program name -> its jobs not finished
        for name, _ in jobs:
            self._left[name] = self._left.get(name, 0) + 1
        programs_jobs = [job for job in jobs if job != LOADER]
        # the first program job, which also does the pipeline's stages
        self._draw_job = programs_jobs[0] if programs_jobs else None
        self._stages_left = self._draw_job is not None
        self._changed = threading.Condition()
        self._workers, self._feeders = [], []
        self._closing = False
        count = min(workers or os.cpu_count() or 1, len(jobs))
        for _ in range(count):
            proc = start_worker()
            self._workers.append(proc)
            feeder = threading.Thread(target=self._feed, args=(proc,), name="softxenon-warmup", daemon=True)
            feeder.start()
            self._feeders.append(feeder)
        atexit.register(self.close)

    @property
    def workers(self) -> int:
        return len(self._workers)

    def pending(self, name: str) -> bool:
        """Whether program ``name`` has jobs here that are not finished (or the first
        job, which its frames need too, is not)."""
        with self._changed:
            return self._pending(name)

    def _pending(self, name):
        stages = self._stages_left and name != LOADER[0]
        return name in self._left and (self._left[name] > 0 or stages)

    def wait(self, names) -> None:
        """Until none of these programs is pending."""
        with self._changed:
            while any(self._pending(n) for n in names):
                self._changed.wait()

    def close(self) -> None:
        """Stop the workers that are still compiling (at exit, or when the viewer closes
        early; what they had finished stays in the cache), and let the threads that fed
        them finish what they were loading."""
        self._closing = True
        for proc in self._workers:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        for feeder in self._feeders:
            if feeder is not threading.current_thread():
                feeder.join(timeout=10)

    def _feed(self, proc):
        alive = True
        while True:
            with self._changed:
                if not self._todo:
                    break
                name, filter = self._todo.pop(0)
                draw = (name, filter) == self._draw_job
            reply = ""
            if alive:
                try:
                    proc.stdin.write(f"{'draw ' if draw else ''}{name} {filter}".strip() + "\n")
                    proc.stdin.flush()
                    reply = proc.stdout.readline().strip()
                except (OSError, ValueError):  # the worker is gone (killed by close())
                    pass
                alive = bool(reply)
            if reply == "done" and (name, filter) != LOADER:
                try:  # the same calls here load what the worker compiled (tens of ms), off the
                    compile_program(BUILTIN[name], filter, draw)  # caller's thread: frames go on
                except Exception as exc:  # noqa: BLE001 - then the frame that needs it compiles it
                    reply = f"error: {type(exc).__name__}: {exc}"
            if reply != "done" and not self._closing:
                why = reply.removeprefix("error: ") or "the worker stopped"
                what = "the OBJ loader" if (name, filter) == LOADER else f"{name} for {filter} textures"
                print(f"softxenon: warning: compiling {what} in the background failed ({why}); "
                      "it is compiled where first used", file=sys.stderr, flush=True)
            with self._changed:
                self._left[name] -= 1
                self._stages_left = self._stages_left and not draw
                self._changed.notify_all()
        try:
            proc.stdin.close()  # the worker's loop ends
        except OSError:
            pass


if __name__ == "__main__":
    raise SystemExit(_worker())
