"""The pixel history in the viewer: a left click shows it beside the pixel, a click on the
same pixel or Escape hides it (controls, overlay), and, under Xvfb, a real click on a real
window draws the history of that pixel of the frame shown."""

from __future__ import annotations

import numpy as np
import pytest

from softxenon.viewer import controls as c
from softxenon.viewer import overlay
from softxenon.viewer.window import window_pixels, rgb_view


def test_a_click_shows_a_pixel_another_moves_it_the_same_hides_it():
    s = c.ViewerState()
    assert s.inspect is None
    c.click(s, 10, 20)
    assert s.inspect == (10, 20)
    c.click(s, 30.7, 5.2)  # GLFW's cursor positions are floats: the pixel under it
    assert s.inspect == (30, 5)
    c.click(s, 30, 5)
    assert s.inspect is None


def test_escape_hides_the_history_before_it_quits():
    s = c.ViewerState()
    c.click(s, 10, 20)
    c.key_down(s, "ESCAPE")
    assert s.inspect is None and s.running
    c.key_up(s, "ESCAPE")
    c.key_down(s, "ESCAPE")
    assert not s.running


def test_a_click_during_mouse_look_inspects_nothing():
    s = c.ViewerState()
    c.key_down(s, "M")
    c.click(s, 10, 20)
    assert s.inspect is None
    c.key_down(s, "M")
    c.mouse_button(s, "RIGHT", True)
    c.click(s, 10, 20)
    assert s.inspect is None


def test_the_state_round_trips_with_the_pixel():
    s = c.ViewerState()
    c.click(s, 3, 4)
    assert c.ViewerState.from_dict(s.to_dict()).inspect == (3, 4)


def test_the_history_is_drawn_beside_the_pixel_which_is_marked():
    frame = window_pixels(np.full((120, 200, 3), 40, np.uint8))
    text = "pixel 50,30: 1 fragment\nuv\t0.500 0.500"
    shown = rgb_view(overlay.overlaid(frame, None, False, (50, 30, text)))
    patch = overlay.text_patch(text)
    ph, pw = patch.shape[:2]
    # the pixel itself untouched, rings at 2 and 3 pixels round it
    assert (shown[30, 50] == 40).all()
    assert (shown[30, 52] == overlay.MARK[0]).all() and (shown[27, 50] == overlay.MARK[1]).all()
    assert (shown[28:33, 48] == overlay.MARK[0]).all()
    # the patch below and right of the pixel: its box is darker than the frame
    top, left = 30 + overlay.GAP, 50 + overlay.GAP
    assert shown[top + 1, left + 1].max() < 40 and (shown[top - 1, left + pw // 2] == 40).all()
    assert (shown[top + ph, left + 1] == 40).all()
    # near the bottom-right corner it goes above and left of the pixel instead
    assert overlay.beside(patch.shape, 195, 115, (120, 200)) == (195 - overlay.GAP - pw, 115 - overlay.GAP - ph)
    # a ring at the edge is cropped
    rgb_view(overlay.overlaid(frame, None, False, (0, 119, text)))


def test_the_overlay_text_of_a_history(tmp_path):
    from softxenon.pixel_history import overlay_text, pixel_history
    from softxenon.scene import load_scene
    from test_inspect import BACK_TO_FRONT, write_quads

    h = pixel_history(load_scene(write_quads(tmp_path, BACK_TO_FRONT)), 32, 24, reference=False)
    lines = overlay_text(h, most=3).splitlines()
    assert lines[0] == "pixel 32,24: 8 fragments" and lines[1] == "... 5 before"
    z = [f"{f.depth:.6f}" for f in h.fragments]
    assert lines[2:5] == [f"6  quad5 #0\tpass  z {z[5]}", f"7  quad6 #0\tpass  z {z[6]}",
                          f"8  quad7 #0\tpass  z {z[7]}  <- winner"]
    assert lines[-1] == "final\t250, 250, 250  (the image: 250, 250, 250)"


# --- under Xvfb --------------------------------------------------------------------------

@pytest.mark.xvfb
@pytest.mark.slow
def test_a_click_in_the_window_shows_that_pixels_history(tmp_path):
    """The viewer (no readout: the frame and the history alone) clicked at two pixels: the
    window shows, exactly, the frame with the history pixel_history gives for that pixel
    of that frame; a click on the same pixel hides it, Escape hides it, Escape quits."""
    from test_viewer_xvfb import Viewer, _start_xvfb, _stop, headless

    from softxenon.pixel_history import overlay_text, pixel_history
    from softxenon.render import Renderer
    from softxenon.scene import load_scene_or_obj, prepare

    def expected(d):
        x, y = d["state"]["inspect"]
        state = c.ViewerState.from_dict(d["state"])
        scene = load_scene_or_obj(None)
        renderer = Renderer()
        draws = prepare(scene, renderer.resources)
        c.apply_to_scene(state, scene, draws)
        h = pixel_history(scene, x, y, renderer=renderer, draws=draws, reference=False)
        assert h.winner is not None and h.winner.colour == tuple(d["frame"][y, x])
        return rgb_view(overlay.overlaid(window_pixels(d["frame"]), None, False, (x, y, overlay_text(h))))

    proc, display = _start_xvfb()
    v = Viewer(display, tmp_path, "--size", "400x300", "--no-overlay")
    try:
        first = v.wait(timeout=120)
        assert np.array_equal(first["shown"], first["frame"])  # no readout
        v.window = v.xdotool("search", "--sync", "--name", "^softxenon").split()[0]
        for x, y in ((200, 205), (120, 60)):  # the ship, then the star field
            v.xdotool("mousemove", "--window", v.window, str(x), str(y))
            v.xdotool("click", "1")
            d = v.wait(lambda d: d["state"]["inspect"] == [x, y])
            assert np.array_equal(d["window"], d["shown"])
            assert np.array_equal(d["shown"], expected(d)), "the window does not show that pixel's history"
            assert np.array_equal(d["frame"], headless(d["state"]))
        v.xdotool("click", "1")  # the same pixel again: hidden
        d = v.wait(lambda d: d["state"]["inspect"] is None)
        assert np.array_equal(d["shown"], d["frame"])
        v.xdotool("click", "1")
        v.wait(lambda d: d["state"]["inspect"] == [120, 60])
        v.xdotool("key", "Escape")
        d = v.wait(lambda d: d["state"]["inspect"] is None)
        assert v.proc.poll() is None and np.array_equal(d["shown"], d["frame"])
        v.xdotool("key", "Escape")
        assert v.proc.wait(20) == 0
    finally:
        v.close()
        _stop(proc)
