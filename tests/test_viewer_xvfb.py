"""The viewer end to end: a real window under Xvfb, real key events from xdotool.

The viewer runs as a subprocess with SOFTXENON_VIEWER_STATE_FILE set, so every frame it
shows it writes its state (JSON), the CPU frame, the uploaded frame (with the overlay) and
the window's back buffer (glReadPixels before the swap).  The test checks that the keys
changed the state as the course report's control scheme says, that the window shows the
uploaded frame exactly, and that the CPU frame equals a headless render of that state.

Seen under Xvfb without a window manager: the window has focus at once; ``xdotool key
KP_1`` with NumLock off adds Num_Lock events, so keypad keys are sent as keycodes (87 is
KP_1); scroll reaches the window only with the pointer over it; glReadPixels of GL_FRONT
reads zeros, hence GL_BACK before swapping.
"""

import hashlib
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from softxenon import bench
from conftest import REPO as ROOT, write_flat_shader

KEYCODE_KP_1 = "87"


def _env_without_display():
    env = dict(os.environ)
    for k in ("DISPLAY", "WAYLAND_DISPLAY"):
        env.pop(k, None)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_no_display_is_one_clear_line():
    env = _env_without_display()
    for argv in (["view"], []):
        p = subprocess.run([sys.executable, "-m", "softxenon", *argv], env=env, capture_output=True,
                           text=True, timeout=60, cwd=ROOT)
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1, p.stderr
        assert "DISPLAY" in lines[0] and "softxenon render" in lines[0]


def test_unreachable_display_is_one_clear_line():
    env = _env_without_display()
    env["DISPLAY"] = ":4093"  # nothing listens there
    p = subprocess.run([sys.executable, "-m", "softxenon", "view"], env=env, capture_output=True,
                       text=True, timeout=60, cwd=ROOT)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "display" in lines[0] and "softxenon render" in lines[0], p.stderr


# --- under Xvfb --------------------------------------------------------------------------

def _start_xvfb(*extra):
    missing = [b for b in ("Xvfb", "xdotool") if shutil.which(b) is None]
    if missing:
        pytest.skip(f"{' and '.join(missing)} not installed (apt-get install xvfb xdotool)")
    display, proc = bench.start_xvfb(*extra)
    if display is None:
        pytest.fail(proc)
    return proc, display


_stop = bench.stop_xvfb


@pytest.fixture
def xvfb():
    proc, display = _start_xvfb()
    try:
        yield display
    finally:
        _stop(proc)


@pytest.mark.xvfb
def test_no_opengl_is_one_clear_line():
    proc, display = _start_xvfb("-extension", "GLX")  # a display without OpenGL
    try:
        env = _env_without_display()
        env["DISPLAY"] = display
        p = subprocess.run([sys.executable, "-m", "softxenon", "view"], env=env, capture_output=True,
                           text=True, timeout=60, cwd=ROOT)
    finally:
        _stop(proc)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "OpenGL" in lines[0] and "softxenon render" in lines[0], p.stderr


class Viewer:
    def __init__(self, display, tmp_path, *args, hook=True, env=None):
        self.display = display
        self.state_file = tmp_path / "state.json"
        env = dict(_env_without_display(), **(env or {}))
        env.update(DISPLAY=display)
        if hook:
            env.update(SOFTXENON_VIEWER_STATE_FILE=str(self.state_file))
        self.out, self.err = open(tmp_path / "out.txt", "w+"), open(tmp_path / "err.txt", "w+")
        self.proc = subprocess.Popen([sys.executable, "-m", "softxenon", "view", *args], env=env, cwd=tmp_path,
                                     stdout=self.out, stderr=self.err)
        self.window = None

    def xdotool(self, *args):
        env = dict(os.environ, DISPLAY=self.display)
        return subprocess.run(["xdotool", *args], env=env, check=True, capture_output=True, text=True,
                              timeout=20).stdout

    def read(self):
        """The last dump, if its files belong together (else None)."""
        from PIL import Image
        try:
            d = json.loads(self.state_file.read_text())
            stem = str(self.state_file.with_suffix(""))
            images = {k: np.asarray(Image.open(f"{stem}.{k}.png").convert("RGB")) for k in ("frame", "shown", "window")}
        except (OSError, ValueError):
            return None
        if any(hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest() != d["sha256"][k]
               for k, v in images.items()):
            return None
        d["number"] = d["frame"]  # the frame number; "frame" becomes the image
        d.update(images)
        return d

    def wait(self, predicate=lambda d: True, timeout=30.0, settle=0.4):
        """The dump once ``predicate`` holds and no new frame came for ``settle`` s (the
        frames of the scene: not those shown while it loads)."""
        deadline = time.monotonic() + timeout
        last, since = None, time.monotonic()
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"viewer exited: {self.stderr()}"
            d = self.read()
            if d is not None and d["loading"] is None:
                if last is None or d["number"] != last["number"]:
                    last, since = d, time.monotonic()
                elif predicate(d) and time.monotonic() - since >= settle:
                    return d
            time.sleep(0.05)
        raise AssertionError(f"timed out; last state: {last and last['state']}; stderr: {self.stderr()}")

    def watch(self, predicate, timeout):
        """Every dump seen (each frame number, shading and readout once) until one for
        which ``predicate`` holds, the last; for a viewer that does not settle."""
        deadline = time.monotonic() + timeout
        seen = []
        brief = lambda d: {k: d[k] for k in ("number", "shading", "compiling")}  # noqa: E731
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"viewer exited: {self.stderr()}"
            d = self.read()
            if d is not None and (not seen or brief(seen[-1]) != brief(d) or seen[-1]["loading"] != d["loading"]):
                seen.append(d)
                if predicate(d):
                    return seen
            time.sleep(0.03)
        raise AssertionError(f"timed out; last: {seen and brief(seen[-1])}; stderr: {self.stderr()}")

    def stderr(self):
        self.err.flush()
        return Path(self.err.name).read_text()

    def stdout(self):
        self.out.flush()
        return Path(self.out.name).read_text()

    def hold(self, keys, seconds):
        for k in keys:
            self.xdotool("keydown", k)
        time.sleep(seconds)
        for k in reversed(keys):
            self.xdotool("keyup", k)

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)
        self.out.close()
        self.err.close()


def headless(state_dict):
    """What the CPU pipeline renders for this state, without any window."""
    from softxenon.render import Renderer
    from softxenon.scene import load_scene_or_obj, prepare
    from softxenon.viewer import controls

    state = controls.ViewerState.from_dict(state_dict)
    scene = load_scene_or_obj(None)
    renderer = Renderer()
    draws = prepare(scene, renderer.resources)
    controls.apply_to_scene(state, scene, draws)
    return renderer.render(scene, draws=draws)


def check_frame(d):
    assert d["window"].shape == d["shown"].shape == d["frame"].shape
    assert np.array_equal(d["window"], d["shown"]), "the window does not show the uploaded frame exactly"
    assert not np.array_equal(d["shown"], d["frame"]), "no overlay drawn"
    assert np.array_equal(d["frame"], headless(d["state"])), "the CPU frame differs from a headless render"


@pytest.mark.xvfb
@pytest.mark.slow
def test_viewer_end_to_end(xvfb, tmp_path):
    # compile (or load from the disk cache) every shader program here first, so that the
    # viewer's first Phong and Gouraud frames do not wait on numba
    from softxenon.render import render
    for shading in ("phong", "gouraud"):
        render(None, size=(32, 24), shading=shading)
    v = Viewer(xvfb, tmp_path, "--size", "320x240")
    try:
        first = v.wait(timeout=120)  # the first frame may compile the shaders
        s0 = first["state"]
        assert (s0["width"], s0["height"], s0["shading"], s0["fov"]) == (320, 240, "phong", 45.0)
        check_frame(first)
        v.window = v.xdotool("search", "--sync", "--name", "^softxenon").split()[0]
        v.xdotool("mousemove", "--window", v.window, "160", "120")

        # W: forward along the horizontal front (the bundled camera looks down -z and
        # down at the ship; the camera moves in -z only, its height unchanged)
        v.hold(["w"], 0.6)
        d = v.wait(lambda d: d["state"]["position"] != s0["position"] and not d["state"]["held"])
        p0, p1 = s0["position"], d["state"]["position"]
        assert p1[1] == p0[1] and abs(p1[0] - p0[0]) < 1e-9
        moved = p0[2] - p1[2]
        assert 0.3 * 0.6 * s0["speed"] < moved < 3.0 * 0.6 * s0["speed"], moved

        # KP_1 + R + Up: the ambient light's red channel rises; nothing else
        v.hold([KEYCODE_KP_1, "r", "Up"], 0.5)
        d = v.wait(lambda d: d["state"]["light_ambient"] != s0["light_ambient"] and not d["state"]["held"])
        s = d["state"]
        assert s["selected"] == "ambient"
        assert s["light_ambient"][0] > 1.0 and s["light_ambient"][1:] == [1.0, 1.0]
        assert s["light_diffuse"] == s0["light_diffuse"] and s["ambient_offset"] == [0.0, 0.0, 0.0]

        # scroll up three notches with the pointer over the window: zoom in
        for _ in range(3):
            v.xdotool("click", "4")
        d = v.wait(lambda d: d["state"]["fov"] == 42.0)

        # the shading switch
        v.xdotool("key", "f")
        d = v.wait(lambda d: d["state"]["shading"] == "gouraud" and not d["state"]["held"])
        check_frame(d)

        # a screenshot of the CPU frame, and where it went
        v.xdotool("key", "p")
        deadline = time.monotonic() + 10
        while "screenshot saved to" not in v.stdout() and time.monotonic() < deadline:
            time.sleep(0.05)
        line = [x for x in v.stdout().splitlines() if "screenshot saved to" in x][-1]
        from PIL import Image
        shot = np.asarray(Image.open(line.split("screenshot saved to ", 1)[1].strip()).convert("RGB"))
        assert np.array_equal(shot, d["frame"])

        # resizing: the framebuffer and the frame follow
        v.xdotool("windowsize", v.window, "200", "150")
        d = v.wait(lambda d: (d["state"]["width"], d["state"]["height"]) == (200, 150))
        assert d["frame"].shape == (150, 200, 3)
        check_frame(d)

        v.xdotool("key", "Escape")
        assert v.proc.wait(20) == 0
        assert "fps" in v.stderr()
    finally:
        v.close()


@pytest.mark.xvfb
@pytest.mark.slow
def test_cold_start_stays_live_while_the_programs_compile(xvfb, tmp_path):
    """From an empty kernel cache (a private one), the programs compile in worker
    processes (softxenon.warmup) while the window stays live: first a frame saying that
    the OBJ loader compiles, then (the scene read) a dark frame saying "compiling
    Phong...", each redrawn as the seconds go by, then Phong as soon as it is ready.  F pressed then, with Gouraud still compiling, keeps Phong frames coming
    (--continuous: the frame numbers go on), saying "compiling Gouraud...", until
    Gouraud is ready and the frames switch to it.  Only generous time-outs: a cold start
    takes 15-40 s here."""
    cache = tmp_path / "cache"
    v = Viewer(xvfb, tmp_path, "--size", "160x120", "--continuous",
               env=dict(SOFTXENON_CACHE_DIR=str(cache / "kernels"), NUMBA_CACHE_DIR=str(cache / "numba")))
    try:
        seen = v.watch(lambda d: d["shading"] == "phong", timeout=300)
        loading = [d for d in seen if d["loading"] is not None]
        assert loading == seen[:len(loading)] and all(d["state"] is None for d in loading)
        compiling_loader = [d["loading"] for d in loading if "compiling the OBJ loader... " in d["loading"]]
        assert len(set(compiling_loader)) >= 2, "the window was not redrawn while the loader compiled"
        waiting, first = seen[len(loading):-1], seen[-1]
        assert waiting and all(d["shading"] is None and d["number"] == 0 for d in waiting)
        assert all(d["compiling"].startswith("compiling Phong... ") for d in waiting)
        assert len({d["compiling"] for d in waiting}) >= 2, "the readout was not redrawn while compiling"
        assert not waiting[-1]["frame"].any() and np.array_equal(waiting[-1]["window"], waiting[-1]["shown"])
        assert first["number"] >= 1 and first["compiling"] is None and first["frame"].any()

        v.xdotool("key", "f")  # Gouraud's jobs come after Phong's and the marker's: still compiling
        seen = v.watch(lambda d: d["shading"] == "gouraud", timeout=300)
        meanwhile, switched = seen[:-1], seen[-1]
        compiling = [d for d in meanwhile if d["state"]["shading"] == "gouraud"]
        assert compiling and all(d["shading"] == "phong" and d["compiling"].startswith("compiling Gouraud... ")
                                 for d in compiling)
        numbers = [d["number"] for d in compiling]
        assert len(set(numbers)) >= 3 and numbers == sorted(numbers), "Phong frames stopped while Gouraud compiled"
        assert switched["compiling"] is None and switched["state"]["shading"] == "gouraud"
        assert np.array_equal(switched["window"], switched["shown"])

        v.xdotool("key", "Escape")
        assert v.proc.wait(20) == 0
        assert "compiling the OBJ loader and the phong, unlit and gouraud shader programs in" in v.stderr()
        assert "compiling the OBJ loader (first run only" not in v.stderr()  # the viewer's own: it waited
    finally:
        v.close()


@pytest.mark.xvfb
@pytest.mark.slow
def test_a_big_model_opens_the_window_first_and_shows_its_loading(xvfb, tmp_path):
    """``softxenon view big.obj`` (250k triangles, 26 MB): the window opens before the
    model is read, says how far the load got ("loading big.obj: 0%", ...), then shows
    the model; the window stays the one it opened with."""
    from softxenon.loadbench import write_sphere_obj
    from softxenon.render import render
    render(None, size=(32, 24))  # the loader and the programs from the disk cache
    path = write_sphere_obj(tmp_path / "big.obj", 500, 250, "triangles")
    v = Viewer(xvfb, tmp_path, str(path), "--size", "160x120")
    try:
        seen = v.watch(lambda d: d["shading"] == "phong", timeout=120)
        loading = [d["loading"] for d in seen if d["loading"] is not None]
        assert any(re.fullmatch(r"softxenon: loading big\.obj: \d+%", text) for text in loading), loading
        assert all(d["window"].shape == (120, 160, 3) for d in seen)
        assert seen[-1]["frame"].any() and seen[-1]["state"]["width"] == 160
        v.xdotool("key", "Escape")
        assert v.proc.wait(20) == 0
    finally:
        v.close()


def share_of(image, rgb):
    return float(np.all(image == rgb, axis=-1).mean())


@pytest.mark.xvfb
@pytest.mark.slow
def test_an_edited_shader_reloads_and_a_broken_one_keeps_the_last(xvfb, tmp_path):
    """--shader flat.py:flat --watch: a flat red shader, edited to flat green, turns the
    window green within seconds of its compile (the kernels compile in a worker process,
    or come from the disk cache); a syntax error then keeps the green program drawing,
    the window alive, and the error with its file and line in the readout."""
    from softxenon.render import render
    for shading in ("phong", "gouraud"):
        render(None, size=(32, 24), shading=shading)  # the built-in programs: cached, not compiled by the viewer
    red, green = (255, 0, 0), (0, 255, 0)
    shader = tmp_path / "flat.py"
    spec = write_flat_shader(shader, "(1.0, 0.0, 0.0)")
    v = Viewer(xvfb, tmp_path, "--size", "160x120", "--shader", spec, "--watch")
    try:
        # Phong until flat compiles; then flat red on every lit object (all but the light
        # marker, drawn white, and the few pixels the scene leaves black)
        d = v.wait(lambda d: d["program"] == "flat", timeout=180)
        assert share_of(d["frame"], red) > 0.5 and share_of(d["frame"], green) == 0.0
        assert np.array_equal(d["window"], d["shown"])

        write_flat_shader(shader, "(0.0, 1.0, 0.0)")
        edited = time.monotonic()
        d = v.wait(lambda d: share_of(d["frame"], green) > 0.5, timeout=180, settle=0.0)
        assert share_of(d["frame"], red) == 0.0 and d["program"] == "flat"
        assert "shader reloaded: flat" in d["readout"]
        print(f"green {time.monotonic() - edited:.1f} s after the edit")

        shader.write_text(shader.read_text().replace("(0.0, 1.0, 0.0)", "(0.0, 1.0, 0.0"))  # a syntax error
        d = v.wait(lambda d: "shader error" in (d["readout"] or ""), timeout=30, settle=0.0)
        error = [line for line in d["readout"].splitlines() if "shader error" in line][0]
        assert error.startswith("shader error: flat.py:") and "SyntaxError" in error, error
        assert share_of(d["frame"], green) > 0.5  # the last program that compiled still draws
        time.sleep(1.0)
        assert v.proc.poll() is None
        assert "shader error: flat.py:" in v.stderr()

        v.xdotool("key", "Escape")
        assert v.proc.wait(20) == 0
    finally:
        v.close()


def xwd_rgb(display, window):
    """A window's pixels as the X server holds them (an xwd dump of a 24-bit TrueColor
    window, parsed here: 100 header bytes, the name, the colour map, then the rows)."""
    env = dict(os.environ, DISPLAY=display)
    data = subprocess.run(["xwd", "-silent", "-id", window], env=env, check=True, capture_output=True,
                          timeout=20).stdout
    h = struct.unpack(">25I", data[:100])
    header_size, width, height, byte_order, bpp, bytes_per_line, masks, ncolours = (
        h[0], h[4], h[5], h[7], h[11], h[12], h[14:17], h[19])
    assert bpp == 32 and masks == (0xFF0000, 0xFF00, 0xFF), (bpp, masks)
    words = np.frombuffer(data, dtype="<u4" if byte_order == 0 else ">u4", count=bytes_per_line // 4 * height,
                          offset=header_size + 12 * ncolours).reshape(height, -1)[:, :width]
    return np.stack([(words >> s) & 255 for s in (16, 8, 0)], axis=-1).astype(np.uint8)


@pytest.mark.xvfb
@pytest.mark.slow
def test_continuous_viewer_shows_its_frames(xvfb, tmp_path):
    """Without the hook, frames go to the display thread without waiting for it
    (Window.present: it draws the readout and shows the frame while the next one
    renders).  What the X server shows must still be the CPU frame, exactly, outside the
    readout: read back with xwd, compared with a headless render of the same view."""
    if shutil.which("xwd") is None:
        pytest.skip("xwd not installed (apt-get install x11-apps)")
    from softxenon.render import render
    expected = render(None, size=(320, 240), shading="phong")  # also warms the shader cache
    v = Viewer(xvfb, tmp_path, "--size", "320x240", "--continuous", hook=False)
    try:
        # the title shows the frame rate once frames are coming
        window = v.xdotool("search", "--sync", "--name", "fps").split()[0]
        readout = np.zeros(expected.shape[:2], bool)
        readout[-100:, :240] = True  # the readout's box, bottom left (its text changes with the fps)
        for _ in range(20):  # the first frames may still be on their way
            shown = xwd_rgb(v.display, window)
            if shown.shape == expected.shape and np.array_equal(shown[~readout], expected[~readout]):
                break
            time.sleep(0.25)
        assert shown.shape == expected.shape
        differ = (shown != expected).any(-1)
        assert not differ[~readout].any(), f"{np.count_nonzero(differ[~readout])} pixels differ"
        assert differ[readout].mean() > 0.05, "no readout drawn"  # drawn by the display thread
        v.xdotool("key", "Escape")
        assert v.proc.wait(20) == 0
        assert "frames rendered" in v.stderr()
    finally:
        v.close()
