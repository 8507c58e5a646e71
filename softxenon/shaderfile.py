"""A shader file of the user's, ``FILE.py:NAME``: loaded from its source as it is now, and
what went wrong in it said in one line, with the file and the line.

:func:`load` runs the file's source itself rather than importing it, so that a second
load after an edit gets the edited code: Python's bytecode cache knows a file by its
size and its mtime in whole seconds, and would hand back the old code after a quick edit
of the same size.  The source that ran is pinned in linecache, so what inspect sees (and
program.link hashes into the linked module's name, which keys the kernel cache) is that
text, never a newer one on disk.  The module is registered under the file's stem, as an
import would, so the linked program can import the shaders from it.
"""

from __future__ import annotations

import linecache
import os
import re
import sys
import traceback
import types
from pathlib import Path

from softxenon.errors import SoftxenonError

REASON_WIDTH = 120  # characters of the reason kept: the readout shows one line


class ShaderError(SoftxenonError):
    """An error in a shader file, as ``file.py:LINE: reason`` (the line when it is known)."""


def split(spec: str) -> tuple[Path, str] | None:
    """``(resolved path, NAME)`` of a ``FILE.py:NAME`` spec; None for any other spec."""
    where, _, name = spec.rpartition(":")
    if not where.endswith(".py") or not name:
        return None
    return Path(where).resolve(), name


def check(spec: str) -> Path:
    """The file of a ``FILE.py:NAME`` spec, there to load and watch, or a one-line error."""
    parts = split(spec)
    if parts is None:
        raise SoftxenonError(f"--shader {spec!r}: give a shader file and a name, FILE.py:NAME")
    if not parts[0].is_file():
        raise ShaderError(f"shader {spec!r}: file not found: {parts[0]}")
    return parts[0]


def load(spec: str):
    """The ShaderProgram of a ``FILE.py:NAME`` spec, from the file's source as it is now
    (any other spec: softxenon.shaders.load_program's import).  Raises ShaderError (or,
    for a bad spec, SoftxenonError) with one line."""
    from softxenon.shaders import load_program

    parts = split(spec)
    if parts is not None:
        path = check(spec)
        run_module(path)
    try:
        return load_program(spec)  # finds the module just run, under its name
    except ShaderError:
        raise
    except SoftxenonError as exc:  # the NAME is not there, or the program is malformed
        if parts is None:
            raise
        where = spec.rpartition(":")[0]
        reason = str(exc).removeprefix(f"shader {spec!r}: ").removeprefix(f"{where} ")
        raise ShaderError(f"{parts[0].name}: {reason}") from None


def run_module(path: Path) -> types.ModuleType:
    """Run a shader file's source as the module named after the file (sys.modules[stem])."""
    stem, filename = path.stem, str(path)
    previous = sys.modules.get(stem)
    if previous is not None and not getattr(previous, "__shader_file__", False):  # imported: not ours to replace
        where = getattr(previous, "__file__", None) or "built in"
        raise ShaderError(f"{path.name}: its name {stem!r} is already a module ({where}); rename the file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ShaderError(f"{path.name}: cannot read it ({exc})") from None
    linecache.cache[filename] = (len(text), None, text.splitlines(True), filename)  # mtime None: kept
    module = types.ModuleType(stem)
    module.__file__ = filename
    module.__shader_file__ = True  # run from its source here (a later load may replace it)
    if str(path.parent) not in sys.path:
        sys.path.insert(0, str(path.parent))  # so that it can import its neighbours
    sys.modules[stem] = module
    try:
        exec(compile(text, filename, "exec"), module.__dict__)
    except Exception as exc:  # noqa: BLE001 - the user's code: any error in it is theirs to see
        if previous is None:
            sys.modules.pop(stem, None)
        else:
            sys.modules[stem] = previous
        raise ShaderError(describe(exc, path)) from None
    return module


# --- saying where an error is -------------------------------------------------------------

_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_LOCATIONS = (re.compile(r'File "([^"]+)", line (\d+)'), re.compile(r" at (\S+) \((\d+)\)"))
_UNDEFINED = re.compile(r"name '(\w+)' is not defined")
_TYPE_DETAILS = re.compile(r"(of type \w+)\(.*")
_NOISE = ("Failed in ", "During:", "File ", "<source elided>", "^", "- Resolution failure", "Note:")


def describe(exc: BaseException, path: Path) -> str:
    """``file.py:LINE: reason`` for an error raised while loading or compiling the shader
    file at ``path``: a syntax error, an exception its code raised, or numba's typing or
    lowering errors (whose first lines name numba's passes, not what is wrong)."""
    if isinstance(exc, SyntaxError) and exc.filename == str(path):
        return _where(path, exc.lineno, f"SyntaxError: {exc.msg}")
    if type(exc).__module__.startswith("numba"):
        text = _ANSI.sub("", str(exc))
        reason = next((ln.strip() for ln in text.splitlines()
                       if ln.strip() and not ln.strip().startswith(_NOISE)), type(exc).__name__)
        reason = _TYPE_DETAILS.sub(r"\1", reason)  # "of type Uniforms(array(float64, ...), ...)"
        return _where(path, _numba_line(text, reason, path), reason)
    line = None
    for frame in traceback.extract_tb(exc.__traceback__):
        if frame.filename == str(path):
            line = frame.lineno  # the innermost frame in the file
    message = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    reason = message if isinstance(exc, SoftxenonError) else f"{type(exc).__name__}: {message}".rstrip(": ")
    return _where(path, line, reason)


def _numba_line(text, reason, path):
    """The line of ``path`` numba's message points at; for a name it cannot find, the first
    line of the file that uses the name."""
    for pattern in _LOCATIONS:
        for where, line in pattern.findall(text):
            if os.path.realpath(where) == str(path):
                return int(line)
    undefined = _UNDEFINED.search(reason)
    if undefined:
        uses = re.compile(rf"\b{undefined.group(1)}\b")
        for number, line in enumerate(linecache.getlines(str(path)), 1):
            if uses.search(line.split("#", 1)[0]):
                return number
    return None


def _where(path, line, reason) -> str:
    if len(reason) > REASON_WIDTH:
        reason = reason[: REASON_WIDTH - 3] + "..."
    return f"{path.name}:{line}: {reason}" if line else f"{path.name}: {reason}"
