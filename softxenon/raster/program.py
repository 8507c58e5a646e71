"""Linking a shader program (glLinkProgram, on the CPU).

The stages that call shaders, ``vertex.run_vertex_shader`` and ``rasterize.draw_triangles``
(through ``rasterize.shade_batch``), are templates: they call the names ``vertex_shader``
and ``fragment_shader``.  :func:`link` writes a small module that imports the program's
two functions under those names, defines ``varyings_of`` and ``interpolate_varyings``
for the program's number of varyings, carries a copy of the templates, and compiles it
with numba's on-disk cache.
The shaders are compiled with the loops (no indirect call per fragment) and a second
run of softxenon loads the machine code from disk instead of compiling again.

The module's file name holds a hash of the pipeline's and the shaders' source, so any
edit to either makes a new module: numba's cache only looks at the one file's
timestamp, so it would otherwise serve stale code.  The modules live in
``$SOFTXENON_CACHE_DIR`` (default ``~/.cache/softxenon/kernels``).
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import os
import sys
import tempfile
from pathlib import Path

import numba

from softxenon.raster.jit import JIT_ENABLED  # noqa: F401

from softxenon.raster import rasterize, vertex

_linked = {}


def cache_dir() -> Path:
    d = Path(os.environ.get("SOFTXENON_CACHE_DIR") or Path.home() / ".cache" / "softxenon" / "kernels")
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError:  # read-only home: a private temp dir still works, only uncached
        d = Path(tempfile.gettempdir()) / f"softxenon-kernels-{os.getuid()}"
        d.mkdir(parents=True, exist_ok=True)
    return d


def _source_of(fn) -> str:
    fn = getattr(fn, "py_func", fn)
    try:
        return inspect.getsource(inspect.getmodule(fn))
    except (OSError, TypeError):
        return fn.__code__.co_code.hex()


def _ref(fn) -> tuple[str, str]:
    fn = getattr(fn, "py_func", fn)
    return fn.__module__, fn.__name__


def _pipeline_source() -> str:
    here = Path(__file__).resolve().parent
    parts = [p.read_text() for p in sorted(here.glob("*.py"))]
    shaders = here.parent / "shaders"
    parts += [p.read_text() for p in sorted(shaders.glob("*.py"))]
    return "".join(parts)


def module_source(program) -> str:
    (vmod, vname), (fmod, fname) = _ref(program.vertex), _ref(program.fragment)
    # nogil: the pipeline runs them on several threads; shade_batch's buffers are its own,
    # so it may promise LLVM that no two arrays overlap (jit.njit_noalias: SIMD)
    templates = [("njit(cache=True, nogil=True)", vertex.run_vertex_shader),
                 ("njit_noalias(cache=True, nogil=True, **SHADER_OPTIONS)", rasterize.shade_batch),
                 ("njit_noalias(cache=True, nogil=True)", rasterize.draw_triangles)]
    body = "\n\n".join(f"@{deco}\n" + inspect.getsource(t) for deco, t in templates)
    columns = ", ".join(f"frag[{k}, i]" for k in range(program.varyings))
    loads = "\n".join(f"    a{k}, b{k}, c{k} = varyings[i0, {k}], varyings[i1, {k}], varyings[i2, {k}]"
                      for k in range(program.varyings)) or "    pass"
    stores = "\n".join(f"        frag[{k}, i] = w0 * a{k} + w1 * b{k} + w2 * c{k}"
                       for k in range(program.varyings)) or "        pass"
    return f'''"""Shader program {program.name!r}, linked by softxenon.raster.program: do not edit."""
from softxenon.raster.vertex import *  # noqa: F401,F403  the stage modules' helpers
from softxenon.raster.rasterize import *  # noqa: F401,F403
from softxenon.raster.jit import SHADER_OPTIONS, njit, njit_noalias
from {vmod} import {vname} as _vertex_source
from {fmod} import {fname} as _fragment_source

# compiled here, into the same machine code as the loops; the fragment shader inlined
# by LLVM (forceinline) so shade_batch's loop can run it on 8 fragments at a time
vertex_shader = njit(inline="always")(getattr(_vertex_source, "py_func", _vertex_source))
fragment_shader = njit(**SHADER_OPTIONS)(getattr(_fragment_source, "py_func", _fragment_source))


@njit(cache=True, **SHADER_OPTIONS)
def varyings_of(frag, i):
    """Fragment i's {program.varyings} varyings, as the tuple the fragment shader reads."""
    return ({columns},)


# noalias: the weights, the varyings and the queue are separate arrays
@njit_noalias(cache=True, **SHADER_OPTIONS)
def interpolate_varyings(weights, varyings, i0, i1, i2, frag, lo, hi):
    """frag[k, i] = the weights of fragment i (lo <= i < hi) applied to varying k of the
    triangle's vertices i0, i1, i2: one loop with the program's {program.varyings} varyings
    written out in it, run 16 fragments at a time (a loop per varying paid for
    {program.varyings} loop set-ups per triangle, most triangles having 10-30 fragments)."""
{loads}
    for i in range(lo, hi):
        w0, w1, w2 = weights[0, i], weights[1, i], weights[2, i]
{stores}


{body}
'''


def link(program):
    """The compiled module of a :class:`softxenon.shaders.ShaderProgram`: it has
    ``run_vertex_shader`` and ``draw_triangles`` compiled with the program's shaders."""
    key = (program.name, program.vertex, program.fragment)
    if key in _linked:
        return _linked[key]
    source = module_source(program)
    digest = hashlib.sha256(
        (source + _pipeline_source() + _source_of(program.vertex) + _source_of(program.fragment)
         + numba.__version__).encode()
    ).hexdigest()[:16]
    safe = "".join(ch if ch.isalnum() else "_" for ch in program.name)
    name = f"sxprog_{safe}_{digest}"
    directory = cache_dir()
    path = directory / f"{name}.py"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)  # atomic: two processes linking at once both see a whole file
    if str(directory) not in sys.path:
        sys.path.insert(0, str(directory))
    module = importlib.import_module(name)
    _linked[key] = module
    return module


def has_disk_cache(module, texture=None) -> bool:
    """Whether numba's disk cache holds this program's shading kernel compiled for this
    machine (for textures with ``texture``'s filter, if given): then drawing with it loads
    machine code instead of compiling."""
    kernel = module.draw_triangles
    try:  # numba's index of the kernel's cache: {(signature, machine, code hash): data file}
        index = kernel._cache._cache_file._load_index()
        machine = kernel.targetctx.codegen().magic_tuple()
    except (AttributeError, OSError):  # a numba that keeps it otherwise: say no
        return False
    wanted = numba.typeof(texture) if texture is not None else None
    return any(key[1] == machine and (wanted is None or wanted in key[0]) for key in index)


def _lock_cache_updates():
    """numba keeps one index file per function in its disk cache, which a process that
    compiles a new signature reads, extends and writes back: two processes doing that at
    once can lose an entry, or give two signatures the same data file.  The warm-up runs
    several at once (softxenon.warmup), so here each index update, and each read, holds a
    lock on the cache folder (fcntl, between processes)."""
    try:
        import fcntl
        from numba.core.caching import IndexDataCacheFile
    except ImportError:  # not POSIX: numba's own behaviour
        return

    def locked(method, mode):
        def run(self, *args):
            try:
                lock = open(os.path.join(self._cache_path, "softxenon.lock"), "a")
            except OSError:  # no folder yet (nothing to read), or a read-only one
                return method(self, *args)
            with lock:
                fcntl.flock(lock, mode)
                return method(self, *args)
        return run

    if not getattr(IndexDataCacheFile, "_softxenon_locked", False):
        IndexDataCacheFile.save = locked(IndexDataCacheFile.save, fcntl.LOCK_EX)
        IndexDataCacheFile.load = locked(IndexDataCacheFile.load, fcntl.LOCK_SH)
        IndexDataCacheFile._softxenon_locked = True


_lock_cache_updates()
