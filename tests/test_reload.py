"""Shaders that reload (softxenon.reload, softxenon.shaderfile): the watcher's change
detection, a shader file loaded afresh after each edit, errors said as file:line: reason,
the viewer's background reloader, and ``softxenon render --watch``.  The viewer's window
turning green after an edit is in test_viewer_xvfb.  One tiny flat-colour shader, red and
green (conftest.FLAT_SHADER): compiled once per machine, then loaded from the disk cache."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from softxenon import reload, shaderfile
from softxenon.errors import SoftxenonError
from softxenon.raster import program as programs
from conftest import REPO as ROOT, takes_ctrl_c, write_flat_shader

RED, GREEN = "(1.0, 0.0, 0.0)", "(0.0, 1.0, 0.0)"  # the same length: an edit keeps the file's size


# --- the watcher --------------------------------------------------------------------------

def test_watcher_reports_a_change_once_it_has_settled(tmp_path):
    f = tmp_path / "flat.py"
    f.write_text("a = 1\n")
    w = reload.Watcher(f)
    assert not w.poll()
    f.write_text("a = 2\n")
    assert not w.poll()  # changed: one more look, to see it settle
    assert w.poll()      # the same twice: reported
    assert not w.poll()  # once
    f.write_text("a = 3\n")
    assert not w.poll()
    f.write_text("a = 4\n")  # still being written
    assert not w.poll()
    assert w.poll() and not w.poll()


def test_watcher_goes_by_the_contents(tmp_path):
    f = tmp_path / "flat.py"
    f.write_text("a = 1\n")
    stamp = f.stat().st_mtime_ns
    w = reload.Watcher(f)
    os.utime(f, ns=(stamp + 10**9, stamp + 10**9))  # touched, the same contents: nothing to reload
    assert not w.poll() and not w.poll()
    f.write_text("a = 2\n")
    os.utime(f, ns=(stamp, stamp))  # another edit of the same size and the same mtime: seen
    assert not w.poll() and w.poll()


def test_watcher_sees_a_file_go_and_come_back(tmp_path):
    f = tmp_path / "flat.py"
    f.write_text("a = 1\n")
    w = reload.Watcher(f)
    f.unlink()  # an editor that saves by renaming a new file over it, caught in between
    assert not w.poll()
    f.write_text("a = 2\n")
    assert not w.poll() and w.poll()
    f.unlink()
    assert not w.poll() and w.poll()  # gone for good: reported (the load then says so)
    f.write_text("a = 3\n")
    w.mark()  # loaded as it is now: not reported again
    assert not w.poll() and not w.poll()


# --- loading a shader file afresh ---------------------------------------------------------

def test_an_edit_of_the_same_size_in_the_same_second_loads_the_new_code(tmp_path):
    f = tmp_path / "flat.py"
    spec = write_flat_shader(f, RED)
    first = shaderfile.load(spec)
    first_module = programs.link(first).__name__  # linked as the viewer does, right after loading
    stamp = f.stat().st_mtime_ns
    write_flat_shader(f, GREEN)
    os.utime(f, ns=(stamp, stamp))  # what Python's bytecode cache would take for the old file
    second = shaderfile.load(spec)
    assert first.fragment(None, None, None, None) == (1.0, 0.0, 0.0)  # plain Python until compiled
    assert second.fragment(None, None, None, None) == (0.0, 1.0, 0.0)
    # a new linked module, so a new entry in the kernel cache: never the red kernels
    assert programs.link(second).__name__ != first_module
    assert programs.link(second).__name__ == programs.link(shaderfile.load(spec)).__name__  # same text, same


@pytest.mark.parametrize("source,expected", [
    ("x = 1\ny = (2,\n", "bad.py:2: SyntaxError: '(' was never closed"),
    ("x = 1\ny = 1 / 0\n", "bad.py:2: ZeroDivisionError: division by zero"),
    ("import no_such_module_here\n", "bad.py:1: ModuleNotFoundError: No module named 'no_such_module_here'"),
    ("x = 1\n", "bad.py: defines neither a ShaderProgram flat nor flat_vertex and flat_fragment"),
])
def test_load_errors_are_one_line_with_the_file_and_line(tmp_path, source, expected):
    f = tmp_path / "bad.py"
    f.write_text(source)
    with pytest.raises(shaderfile.ShaderError) as e:
        shaderfile.load(f"{f}:flat")
    assert str(e.value) == expected
    ran = "bad" in sys.modules
    sys.modules.pop("bad", None)
    assert ran == (source == "x = 1\n")  # a file that failed to run leaves no module behind


def test_a_file_named_like_a_module_in_use_is_refused(tmp_path):
    f = tmp_path / "json.py"
    write_flat_shader(f, RED)
    with pytest.raises(shaderfile.ShaderError, match="json.py: its name 'json' is already a module"):
        shaderfile.load(f"{f}:flat")
    import json
    assert sys.modules["json"] is json and hasattr(json, "dumps")


@pytest.mark.parametrize("body,expected", [
    ("    return x.colr\n", "bad.py:6: Unknown attribute 'colr' of type float64"),
    ("    return undefined_thing(x)\n", "bad.py:6: NameError: name 'undefined_thing' is not defined"),
])
def test_numba_errors_name_the_line_in_the_file(tmp_path, body, expected):
    # numba's messages start with its passes ("Failed in nopython mode pipeline"); the
    # readout wants what is wrong and where: a tiny function, typed at once
    f = tmp_path / "bad.py"
    f.write_text("from numba import njit\n\n\n@njit\ndef f(x):\n" + body)
    module = shaderfile.run_module(f)
    with pytest.raises(Exception) as e:
        module.f(1.0)
    assert type(e.value).__module__.startswith("numba")
    assert shaderfile.describe(e.value, f) == expected
    sys.modules.pop("bad", None)


def test_check_refuses_what_cannot_be_watched(tmp_path):
    with pytest.raises(SoftxenonError, match="file not found"):
        shaderfile.check(f"{tmp_path / 'nope.py'}:flat")
    with pytest.raises(SoftxenonError, match="give a shader file and a name, FILE.py:NAME"):
        shaderfile.check("phong")


# --- the viewer's reloader, without a window ----------------------------------------------

def _until(predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def test_the_reloader_keeps_the_last_program_that_compiled(tmp_path):
    from softxenon.scene import load_scene_or_obj, prepare

    draws = prepare(load_scene_or_obj(None))
    f = tmp_path / "flat.py"
    spec = write_flat_shader(f, RED)
    r = reload.ShaderReloader(spec, draws, watch=True)
    try:
        assert _until(lambda: r.note() == "shader live: flat", 180), r.note()  # compiled in a worker, or cached
        red = r.program
        assert red.fragment(None, None, None, None) == (1.0, 0.0, 0.0)
        f.write_text(f.read_text().replace(RED, RED[:-1]))  # a syntax error
        assert _until(lambda: (r.note() or "").startswith("shader error"), 30)
        assert r.note() == "shader error: flat.py:12: SyntaxError: '(' was never closed"
        time.sleep(2 * reload.POLL)
        assert r.program is red  # the old program stays
        write_flat_shader(f, GREEN)
        assert _until(lambda: r.note() == "shader reloaded: flat", 180), r.note()
        assert r.program is not red and r.program.fragment(None, None, None, None) == (0.0, 1.0, 0.0)
        assert programs.has_disk_cache(programs.link(r.program))  # what the worker compiled, loaded here
    finally:
        r.close()


# --- softxenon render --watch -------------------------------------------------------------

def _softxenon(*args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "softxenon", *args], env=env, text=True, preexec_fn=takes_ctrl_c,
                            **kw)


def test_missing_shader_file_is_one_line_and_status_2(tmp_path):
    for args in (["render", "--shader", "nope.py:flat", "--watch", "-o", "x.png"],
                 ["render", "--shader", "nope.py:flat", "-o", "x.png"],
                 ["view", "--shader", "nope.py:flat", "--watch"],
                 ["render", "--watch", "-o", "x.png"],
                 ["view", "--shader", "phong", "--watch"]):
        p = _softxenon(*args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        out, err = p.communicate(timeout=120)
        assert p.returncode == 2, (args, err)
        assert err.count("\n") == 1 and err.startswith("softxenon: error: "), (args, err)
        assert "nope.py" in err or "--watch" in err or "FILE.py:NAME" in err
    assert not (tmp_path / "x.png").exists()


def test_render_watch_renders_on_each_change_until_ctrl_c(tmp_path):
    from PIL import Image

    f = tmp_path / "flat.py"
    write_flat_shader(f, RED)
    err = tmp_path / "err.txt"
    with open(err, "w") as stderr:
        p = _softxenon("render", "--shader", "flat.py:flat", "--watch", "--size", "32x24", "-o", "out.png",
                       cwd=tmp_path, stderr=stderr)
    lines = lambda: err.read_text().splitlines()  # noqa: E731
    wrote = lambda: [x for x in lines() if x.startswith("wrote ")]  # noqa: E731

    def colour():
        image = np.asarray(Image.open(tmp_path / "out.png").convert("RGB"))
        return image[12, 16].tolist(), float(np.all(image == image[12, 16], axis=-1).mean())

    try:
        assert _until(lambda: len(wrote()) == 1, 180), lines()
        assert colour()[0] == [255, 0, 0] and colour()[1] > 0.5  # the lit objects, all flat red
        write_flat_shader(f, GREEN)
        assert _until(lambda: len(wrote()) == 2, 180), lines()
        assert colour()[0] == [0, 255, 0] and colour()[1] > 0.5
        f.write_text(f.read_text().replace(GREEN, GREEN[:-1]))
        assert _until(lambda: any("shader error" in x for x in lines()), 30), lines()
        assert "softxenon: shader error: flat.py:12: SyntaxError: '(' was never closed" in lines()
        assert len(wrote()) == 2 and colour()[0] == [0, 255, 0]  # the last image stays
        assert p.poll() is None
        p.send_signal(signal.SIGINT)  # Ctrl+C
        assert p.wait(30) == 130
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert "Traceback" not in err.read_text() and lines()[0].startswith("softxenon: watching ")


def test_a_file_that_changed_while_it_compiled_is_loaded_again(tmp_path, monkeypatch):
    # the worker reads the file itself: when it compiled a newer save than the one loaded
    # here, the kernels are not the loaded program's, and the reloader starts over
    compiled = []
    monkeypatch.setattr(reload.ShaderReloader, "_compile", lambda self, p: compiled.append(p) or len(compiled) > 1)
    spec = write_flat_shader(tmp_path / "flat.py", RED)
    r = reload.ShaderReloader(spec, [], watch=False)
    r._thread.join(10)
    assert r.note() == "shader live: flat" and r.program is compiled[1] and len(compiled) == 2
    compiled.clear()
    monkeypatch.setattr(reload.ShaderReloader, "_compile", lambda self, p: compiled.append(p) and False)
    r = reload.ShaderReloader(spec, [], watch=False)
    r._thread.join(10)
    assert r.program is None and len(compiled) == 3
    assert r.note() == "shader error: flat.py: it changed each time it compiled"
