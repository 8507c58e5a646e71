"""Linking a shader program (glLinkProgram, on the CPU).

:func:`link` writes one module per shader program: kernel_template.py's code, after the
template's parameters bound for this program (its two shaders, and its varyings' accessors
generated from their names and widths), and imports it; numba compiles it with its on-disk
cache.  So the shaders are compiled into the loops (no indirect call per fragment), and a
second run of softxenon loads the machine code from disk instead of compiling again.
Print the module of a program with

    python -m softxenon.raster.program phong          (or gouraud, unlit, file.py:NAME)

The module's file name holds a hash of the pipeline's and the shaders' source, so any
edit to either makes a new module: numba's cache only looks at the one file's
timestamp, so it would otherwise serve stale code.  The modules live in
``$SOFTXENON_CACHE_DIR`` (default ``~/.cache/softxenon/kernels``), one folder per compile
target (jit.TARGET).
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

from softxenon.raster.jit import JIT_ENABLED, TARGET, cache_base  # noqa: F401


TEMPLATE = Path(__file__).with_name("kernel_template.py")  # not imported: included per program
_linked = {}


def cache_dir() -> Path:
    """Where linked programs and their machine code live: one folder per compile target
    (jit.TARGET.tag), so kernels built for AVX2 never serve an AVX-512 run or back."""
    d = cache_base() / TARGET.tag
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError:  # read-only home: a private temp dir still works, only uncached
        d = Path(tempfile.gettempdir()) / f"softxenon-kernels-{os.getuid()}" / TARGET.tag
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
    """The linked module of ``program``: the template's parameters, then the template."""
    (vmod, vname), (fmod, fname) = _ref(program.vertex), _ref(program.fragment)
    template = TEMPLATE.read_text()
    return f'''"""Shader program {program.name!r}: softxenon/raster/kernel_template.py with its parameters
bound.  Written by softxenon.raster.program.link; do not edit."""
from collections import namedtuple

from softxenon.raster.jit import SHADER_OPTIONS, njit, njit_noalias
from {vmod} import {vname} as _vertex_source
from {fmod} import {fname} as _fragment_source

# --- the template's parameters, for this program ------------------------------------------

# the shaders, compiled into the same machine code as the loops; the fragment shader
# inlined by LLVM (forceinline) so shade_batch's loop can run it on 8 fragments at a time
vertex_shader = njit(inline="always")(getattr(_vertex_source, "py_func", _vertex_source))
fragment_shader = njit(**SHADER_OPTIONS)(getattr(_fragment_source, "py_func", _fragment_source))

{varying_accessors(program)}


# --- softxenon/raster/kernel_template.py ----------------------------------------------------

{template}'''


def varying_accessors(program) -> str:
    """The template's three varying parameters for ``program``, as source: each varying
    has its columns in the rasterizer's per-vertex rows (ShaderProgram.layout)."""
    names = list(program.varyings._fields)
    order = {name: k for k, name in enumerate(names)}  # where the vertex shader returns it
    where = ", ".join(f"{name} {at}-{at + width - 1}" if width > 1 else f"{name} {at}"
                      for name, at, width in program.layout)
    stores = "\n".join(f"    out[{at + c}, i] = v[{order[name]}][{c}]"
                       for name, at, width in program.layout for c in range(width))
    column = {name: (at, width) for name, at, width in program.layout}
    def field(name):  # a tuple of the varying's columns
        at, width = column[name]
        return "(" + ", ".join(f"frag[{at + c}, i]" for c in range(width)) + ("," if width == 1 else "") + ")"
    fields = ", ".join(map(field, names))
    n = program.floats
    loads = "\n".join(f"    a{k}, b{k}, c{k} = varyings[i0, {k}], varyings[i1, {k}], varyings[i2, {k}]"
                      for k in range(n))
    lerps = "\n".join(f"        frag[{k}, i] = w0 * a{k} + w1 * b{k} + w2 * c{k}" for k in range(n))
    return f'''Varyings = namedtuple("Varyings", {names!r})  # columns: {where}


@njit(cache=True, **SHADER_OPTIONS)
def store_varyings(out, i, v):
    """Vertex i's varyings, as its vertex shader returned them, into column i of out."""
{stores}


@njit(cache=True, **SHADER_OPTIONS)
def varyings_of(frag, i):
    """Fragment i's varyings, by name, as the fragment shader reads them."""
    return Varyings({fields})


# noalias: the weights, the varyings and the queue are separate arrays
@njit_noalias(cache=True, **SHADER_OPTIONS)
def interpolate_varyings(weights, varyings, i0, i1, i2, frag, lo, hi):
    """frag[k, i] = the weights of fragment i (lo <= i < hi) applied to float k of the
    triangle's vertices i0, i1, i2: all {n} floats in one loop, 16 fragments at a time."""
{loads}
    for i in range(lo, hi):
        w0, w1, w2 = weights[0, i], weights[1, i], weights[2, i]
{lerps}'''


def link(program):
    """The compiled module of a :class:`softxenon.shaders.ShaderProgram`: it has
    ``run_vertex_shader`` and ``draw_triangles`` compiled with the program's shaders."""
    key = (program.name, program.vertex, program.fragment, program.varyings)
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


def main(argv=None) -> int:
    """``python -m softxenon.raster.program NAME``: print the module linked for a program."""
    import argparse

    from softxenon.errors import SoftxenonError
    from softxenon.shaders import UNLIT, load_program

    parser = argparse.ArgumentParser(prog="python -m softxenon.raster.program", description=main.__doc__)
    parser.add_argument("program", help="phong, gouraud, unlit, or module:NAME / file.py:NAME")
    args = parser.parse_args(argv)
    try:
        program = UNLIT if args.program == "unlit" else load_program(args.program)
    except SoftxenonError as exc:
        print(f"softxenon: error: {exc}", file=sys.stderr)
        return 2
    print(module_source(program), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
