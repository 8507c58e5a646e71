"""The viewer's controls (softxenon.viewer.controls): one test per row of the course
report's control scheme, plus the keys the viewer adds.  Pure Python, no window, no numba."""

import math

import pytest

from softxenon.viewer import controls as c
from softxenon.viewer.controls import ViewerState

DT = 0.2


def close(a, b, tol=1e-9):
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


def hold(state, keys, seconds=DT, steps=1):
    for k in keys:
        c.key_down(state, k)
    for _ in range(steps):
        c.update(state, seconds / steps)
    for k in keys:
        c.key_up(state, k)


def fresh(**kw):
    # looking 30 degrees down at yaw 0 (towards +x), so hfront differs from front
    base = dict(position=(1.0, 2.0, 3.0), yaw=0.0, pitch=-30.0, speed=2.0)
    base.update(kw)
    return ViewerState(**base)


# --- camera movement: along the horizontal front, not the view direction -----------------

@pytest.mark.parametrize("key,expected", [
    ("W", (1.4, 2.0, 3.0)),   # forward: +x at yaw 0, and no descent despite the pitch
    ("S", (0.6, 2.0, 3.0)),   # backward
    ("A", (1.0, 2.0, 2.6)),   # left: -right = -cross(hfront, y) = -z at yaw 0
    ("D", (1.0, 2.0, 3.4)),   # right
    ("E", (1.0, 2.4, 3.0)),   # up: world y
    ("Q", (1.0, 1.6, 3.0)),   # down
])
def test_camera_movement(key, expected):
    s = fresh()
    hold(s, [key])
    assert close(s.position, expected), s.position


def test_forward_follows_yaw_and_ignores_pitch():
    s = fresh(yaw=-90.0, pitch=60.0)  # looking up, towards -z
    hold(s, ["W"])
    assert close(s.position, (1.0, 2.0, 2.6))


def test_hfront_is_normalized_projection_of_front():
    s = fresh(yaw=33.0, pitch=-71.0)
    f, hf = s.front(), s.hfront()
    n = math.hypot(f[0], f[2])
    assert close(hf, (f[0] / n, 0.0, f[2] / n))
    assert close(s.right(), (-hf[2], 0.0, hf[0]))


def test_movement_speed_is_independent_of_frame_rate():
    a, b = fresh(), fresh()
    hold(a, ["W", "D", "E", "I"], seconds=0.4, steps=1)
    hold(b, ["W", "D", "E", "I"], seconds=0.4, steps=40)
    assert close(a.position, b.position) and close(a.light_position, b.light_position)


def test_a_stall_is_clamped():
    s = fresh()
    hold(s, ["E"], seconds=10.0)
    assert close(s.position, (1.0, 2.0 + 2.0 * c.MAX_DT, 3.0))


def test_opposite_keys_cancel():
    s = fresh()
    hold(s, ["W", "S", "A", "D"])
    assert close(s.position, (1.0, 2.0, 3.0))


def test_released_key_stops():
    s = fresh()
    hold(s, ["W"])
    c.update(s, DT)
    assert close(s.position, (1.4, 2.0, 3.0))


# --- zoom --------------------------------------------------------------------------------

def test_scroll_up_zooms_in_and_down_out():
    s = fresh(fov=45.0)
    c.scroll(s, 1)
    assert s.fov == 44.0
    c.scroll(s, -3)
    assert s.fov == 47.0


def test_zoom_is_clamped():
    s = fresh(fov=45.0)
    c.scroll(s, 100)
    assert s.fov == c.FOV_MIN
    c.scroll(s, -500)
    assert s.fov == c.FOV_MAX


# --- the light: relative to the world origin, not the view -------------------------------

@pytest.mark.parametrize("key,delta", [
    ("I", (0, 0, -1)), ("K", (0, 0, 1)),   # forward / backward
    ("J", (-1, 0, 0)), ("L", (1, 0, 0)),   # left / right
    ("O", (0, 1, 0)), ("U", (0, -1, 0)),   # up / down
])
@pytest.mark.parametrize("yaw", [0.0, -90.0, 137.0])
def test_light_movement(key, delta, yaw):
    s = fresh(yaw=yaw, light_position=(1.0, 1.0, 1.0))
    hold(s, [key])
    assert close(s.light_position, tuple(1.0 + 0.4 * d for d in delta))
    assert close(s.position, (1.0, 2.0, 3.0))  # the camera did not move


# --- lighting keys, colour keys, colour and coefficient values --------------------------

@pytest.mark.parametrize("key,component", [("KP_1", "ambient"), ("KP_2", "diffuse"), ("KP_3", "specular"),
                                           ("1", "ambient"), ("2", "diffuse"), ("3", "specular"),
                                           ("KP_0", "shininess"), ("0", "shininess")])
def test_lighting_keys_select(key, component):
    s = fresh(selected="specular" if component == "ambient" else "ambient")
    c.key_down(s, key)
    assert s.selected == component
    c.key_up(s, key)
    assert s.selected == component  # the selection stays


def tap(state, keys, arrow, times=1, seconds=0.1, steps=3):
    """Hold ``keys``, tap ``arrow`` ``times`` times (each held ``seconds``, over ``steps``
    frames, shorter than the repeat delay), let go of ``keys``."""
    for k in keys:
        c.key_down(state, k)
    for _ in range(times):
        c.key_down(state, arrow)
        for _ in range(steps):
            c.update(state, seconds / steps)
        c.key_up(state, arrow)
        c.update(state, 0.05)  # between taps
    for k in keys:
        c.key_up(state, k)


@pytest.mark.parametrize("lighting_key,component", [("KP_1", "ambient"), ("KP_2", "diffuse"), ("KP_3", "specular")])
@pytest.mark.parametrize("colour_key,channel", [("R", 0), ("G", 1), ("B", 2)])
@pytest.mark.parametrize("arrow,sign", [("UP", 1), ("DOWN", -1)])
def test_colour_values(lighting_key, component, colour_key, channel, arrow, sign):
    """Lighting Key + Color Key + UP/DOWN: that channel of that LIGHT colour, one step a tap."""
    s = fresh(**{f"light_{comp}": (1.0, 1.0, 1.0) for comp in c.COMPONENTS})
    tap(s, [lighting_key, colour_key], arrow)
    expected = [1.0, 1.0, 1.0]
    expected[channel] += sign * 0.05
    assert close(s.light_colour(component), expected)
    for other in c.COMPONENTS:
        if other != component:
            assert s.light_colour(other) == (1.0, 1.0, 1.0)
        assert s.offset(other) == (0.0, 0.0, 0.0)  # the material did not change


@pytest.mark.parametrize("lighting_key,component", [("KP_1", "ambient"), ("KP_2", "diffuse"), ("KP_3", "specular")])
@pytest.mark.parametrize("colour_key,channel", [("R", 0), ("G", 1), ("B", 2)])
@pytest.mark.parametrize("arrow,sign", [("RIGHT", 1), ("LEFT", -1)])
def test_coefficient_values(lighting_key, component, colour_key, channel, arrow, sign):
    """Lighting Key + Color Key + RIGHT/LEFT: that channel of that material COEFFICIENT, one step a tap."""
    s = fresh()
    tap(s, [lighting_key, colour_key], arrow)
    expected = [0.0, 0.0, 0.0]
    expected[channel] = sign * 0.02
    assert close(s.offset(component), expected)
    for other in c.COMPONENTS:
        if other != component:
            assert s.offset(other) == (0.0, 0.0, 0.0)
        assert s.light_colour(other) == (1.0, 1.0, 1.0)  # the light did not change


# --- a tap is a step, a hold moves on (issue 20) ------------------------------------------

def test_five_taps_are_five_steps():
    # the measurement: five taps of KP1 + R + Down from 1.00 (it moved to 0.97)
    s = fresh()
    tap(s, ["KP_1", "R"], "DOWN", times=5)
    assert close(s.light_ambient, (0.75, 1.0, 1.0))
    tap(s, ["KP_2", "B"], "RIGHT", times=5)
    assert close(s.diffuse_offset, (0.0, 0.0, 0.10))
    tap(s, ["KP_0"], "UP", times=5)
    assert s.shininess_factor == pytest.approx(1.25 ** 5, rel=1e-12)
    tap(s, ["KP_0"], "DOWN", times=2)
    assert s.shininess_factor == pytest.approx(1.25 ** 3, rel=1e-12)


@pytest.mark.parametrize("frames", [1, 2, 7, 30])
def test_a_tap_is_one_step_at_any_frame_rate(frames):
    # a tap of 0.3 s, shorter than the repeat delay, in any number of frames: one step
    s = fresh()
    tap(s, ["KP_3", "G"], "UP", seconds=0.3, steps=frames)
    assert close(s.light_specular, (1.0, 1.05, 1.0))


def test_a_tap_steps_before_any_frame():
    s = fresh()
    c.key_down(s, "KP_1")
    c.key_down(s, "R")
    c.key_down(s, "UP")  # no update() yet: the step is there at once
    assert close(s.light_ambient, (1.05, 1.0, 1.0))


def test_taps_respect_the_ranges():
    s = fresh(light_ambient=(1.98, 0.03, 1.0), ambient_offset=(0.99, -0.99, 0.0))
    tap(s, ["KP_1", "R"], "UP", times=3)
    tap(s, ["KP_1", "G"], "DOWN", times=3)
    assert close(s.light_ambient, (c.COLOUR_MAX, c.COLOUR_MIN, 1.0))
    tap(s, ["KP_1", "R"], "RIGHT", times=3)
    tap(s, ["KP_1", "G"], "LEFT", times=3)
    assert close(s.ambient_offset, (1.0, -1.0, 0.0))
    s = fresh(shininess_factor=c.SHININESS_MAX / 1.1)
    tap(s, ["KP_0"], "UP", times=2)
    assert s.shininess_factor == c.SHININESS_MAX


def test_a_one_second_hold_moves_continuously():
    # 1 s held, 60 frames: one step at once, nothing more until the repeat delay, then the
    # rate: 1.00 - 0.05 - 0.7 * (1 - 0.35) = 0.495 (the issue measured 0.47 before taps stepped)
    s = fresh()
    for k in ("KP_1", "R", "DOWN"):
        c.key_down(s, k)
    seen = []
    for _ in range(60):
        c.update(s, 1.0 / 60)
        seen.append(s.light_ambient[0])
    assert seen[0] == pytest.approx(0.95) and seen[19] == pytest.approx(0.95)  # within the delay
    assert all(b < a for a, b in zip(seen[21:], seen[22:]))  # then every frame moves it
    assert seen[-1] == pytest.approx(1.0 - c.COLOUR_STEP - c.COLOUR_RATE * (1.0 - c.REPEAT_DELAY), abs=1e-9)
    assert 0.4 < seen[-1] < 0.6  # about where a one-second hold took it before (0.50)


def test_holds_move_as_far_at_any_frame_rate():
    a, b = fresh(), fresh()
    hold(a, ["KP_2", "G", "RIGHT"], seconds=1.0, steps=3)
    hold(b, ["KP_2", "G", "RIGHT"], seconds=1.0, steps=100)
    expected = c.COEFFICIENT_STEP + c.COEFFICIENT_RATE * (1.0 - c.REPEAT_DELAY)  # 0.5075
    assert close(a.diffuse_offset, (0.0, expected, 0.0)) and close(b.diffuse_offset, (0.0, expected, 0.0))


def test_selection_persists_between_chords():
    s = fresh()
    c.key_down(s, "KP_2")
    c.key_up(s, "KP_2")
    tap(s, ["G"], "UP")
    assert close(s.light_diffuse, (1.0, 1.05, 1.0))


def test_arrows_without_colour_key_do_nothing():
    s = fresh()
    before = s.to_dict()
    hold(s, ["KP_1", "UP", "RIGHT"], seconds=1.0, steps=5)
    after = s.to_dict()
    assert {k: v for k, v in after.items() if k != "selected"} == {k: v for k, v in before.items() if k != "selected"}


def test_two_colour_keys_change_both_channels():
    s = fresh()
    tap(s, ["KP_3", "R", "B"], "DOWN")
    assert close(s.light_specular, (0.95, 1.0, 0.95))


def test_colour_and_coefficient_ranges():
    s = fresh()
    hold(s, ["KP_1", "R", "UP"], seconds=20.0, steps=100)
    assert s.light_ambient[0] == c.COLOUR_MAX
    hold(s, ["KP_1", "R", "DOWN"], seconds=20.0, steps=100)
    assert s.light_ambient[0] == c.COLOUR_MIN
    hold(s, ["KP_1", "R", "RIGHT"], seconds=20.0, steps=100)
    assert s.ambient_offset[0] == 1.0
    hold(s, ["KP_1", "R", "LEFT"], seconds=20.0, steps=100)
    assert s.ambient_offset[0] == -1.0
    assert c.edited_coefficient((0.5, 0.5, 0.5), s.ambient_offset) == (0.0, 0.5, 0.5)
    assert c.edited_coefficient((0.5, 0.5, 0.5), (0.9, 0.0, -0.2)) == (1.0, 0.5, 0.3)


# --- shininess ---------------------------------------------------------------------------

@pytest.mark.parametrize("key", ["KP_0", "0"])
def test_shininess_up_and_down(key):
    # held: one step (x1.25) at once, then SHININESS_DOUBLINGS per second past the delay
    s = fresh()
    hold(s, [key, "UP"], seconds=1.0, steps=4)
    up = 1.25 * 2.0 ** (c.SHININESS_DOUBLINGS * (1.0 - c.REPEAT_DELAY))  # 1.96
    assert s.shininess_factor == pytest.approx(up)
    hold(s, [key, "DOWN"], seconds=2.0, steps=7)
    assert s.shininess_factor == pytest.approx(up / 1.25 * 2.0 ** -(c.SHININESS_DOUBLINGS * (2.0 - c.REPEAT_DELAY)))
    assert s.light_ambient == (1.0, 1.0, 1.0) and s.ambient_offset == (0.0, 0.0, 0.0)


def test_shininess_range():
    s = fresh()
    hold(s, ["KP_0", "UP"], seconds=100.0, steps=400)
    assert c.edited_shininess(32.0, s.shininess_factor) == c.SHININESS_MAX
    hold(s, ["KP_0", "DOWN"], seconds=100.0, steps=400)
    assert c.edited_shininess(32.0, s.shininess_factor) == c.SHININESS_MIN
    assert c.edited_shininess(0.0, 1.0) == 0.0  # unedited: the object's own value, as is


def test_shininess_ignores_colour_keys():
    s = fresh()
    hold(s, ["KP_0", "R", "UP"])
    assert s.light_ambient == (1.0, 1.0, 1.0) and s.shininess_factor > 1.0


# --- keys the report does not name -------------------------------------------------------

def test_shading_switch():
    s = fresh(shading="phong")
    c.key_down(s, "F")
    assert s.shading == "gouraud"
    c.key_up(s, "F")
    c.key_down(s, "F")
    assert s.shading == "phong"


def test_v_goes_round_the_buffer_views_and_back_to_shaded():
    s = fresh()
    assert s.view == "shaded"
    seen = []
    for _ in range(8):
        c.key_down(s, "V")
        c.key_up(s, "V")
        seen.append(s.view)
    assert seen == ["depth", "normals", "uv", "mip", "overdraw", "triangles", "wireframe", "shaded"]
    assert c.ViewerState.from_dict(fresh(view="mip").to_dict()).view == "mip"


def test_the_readout_names_the_view():
    from softxenon.viewer import overlay
    s = fresh()
    assert "view" not in overlay.readout_text(s, 30.0)  # the shaded image: nothing to say
    lines = overlay.readout_text(s, 30.0, "phong", "compiling the uv view... 2 s", "depth").splitlines()
    assert lines[1:3] == ["view: depth [V]", "compiling the uv view... 2 s"]


def test_help_screenshot_quit():
    s = fresh()
    for k in ("H", "F1"):
        c.key_down(s, k)
        assert s.help_visible
        c.key_down(s, k)
        assert not s.help_visible
    c.key_down(s, "P")
    c.key_down(s, "F12")
    assert c.take_requests(s) == ["screenshot", "screenshot"] and c.take_requests(s) == []
    c.key_down(s, "ESCAPE")
    assert not s.running


def test_mouse_look_only_when_enabled():
    s = fresh(yaw=0.0, pitch=0.0)
    c.mouse_move(s, 100, 50)
    assert (s.yaw, s.pitch) == (0.0, 0.0)
    c.mouse_button(s, "RIGHT", True)
    c.mouse_move(s, 100, 50)  # right and down: yaw up, pitch down
    assert s.yaw == pytest.approx(10.0) and s.pitch == pytest.approx(-5.0)
    c.mouse_button(s, "RIGHT", False)
    c.mouse_move(s, 100, 50)
    assert s.yaw == pytest.approx(10.0)
    c.key_down(s, "M")
    c.mouse_move(s, -100, 0)
    assert s.yaw == pytest.approx(0.0)
    c.key_down(s, "M")
    assert not s.looking


def test_pitch_is_clamped():
    s = fresh(pitch=0.0, mouse_look=True)
    c.mouse_move(s, 0, -100000)
    assert s.pitch == c.PITCH_LIMIT
    c.mouse_move(s, 0, 100000)
    assert s.pitch == -c.PITCH_LIMIT


def test_focus_lost_releases_keys():
    s = fresh()
    c.key_down(s, "W")
    c.mouse_button(s, "RIGHT", True)
    c.focus_lost(s)
    c.update(s, DT)
    assert s.position == (1.0, 2.0, 3.0) and not s.looking


def test_resize_and_pause():
    s = fresh()
    c.resize(s, 320, 240)
    assert (s.width, s.height, s.paused) == (320, 240, False)
    c.resize(s, 0, 0)
    assert s.paused


def test_key_names_are_case_insensitive():
    s = fresh()
    c.key_down(s, "w")
    c.update(s, DT)
    c.key_up(s, "w")
    assert close(s.position, (1.4, 2.0, 3.0)) and not s.held


# --- to and from the scene ---------------------------------------------------------------

def make_scene():
    from softxenon.scene import Camera, Light, Scene
    return Scene(size=(640, 480), shading="phong",
                 camera=Camera(position=(0.0, 4.2, 6.5), target=(0.0, -0.2, -5.0), fov=45.0),
                 light=Light(position=(-3.0, 4.0, -1.0)))


def test_from_scene_reproduces_the_camera():
    from softxenon import transforms
    scene = make_scene()
    s = c.from_scene(scene)
    assert (s.width, s.height, s.shading, s.fov) == (640, 480, "phong", 45.0)
    view = scene.camera.view_matrix()
    c.apply_to_scene(s, scene)
    assert abs(scene.camera.view_matrix() - view).max() < 1e-12
    assert scene.light.position == (-3.0, 4.0, -1.0)
    assert abs(transforms.look_at(s.position, s.target(), (0, 1, 0)) - view).max() < 1e-12


def test_apply_to_scene_updates_draws_in_place():
    import numpy as np
    from softxenon.scene import Draw, MaterialParams

    scene = make_scene()
    s = c.from_scene(scene)
    lit = Draw("ship", None, None, np.eye(4), MaterialParams((0.1, 0.2, 0.3), (0.5,) * 3, (0.9,) * 3, 48.0), None, "nearest")
    marker = Draw("light", None, None, np.eye(4), MaterialParams(), None, "nearest", unlit=True)
    draws = [lit, marker]
    c.apply_to_scene(s, scene, draws)
    assert lit.material == MaterialParams((0.1, 0.2, 0.3), (0.5,) * 3, (0.9,) * 3, 48.0)
    assert close(marker.model[:3, 3], (-3.0, 4.0, -1.0))
    tap(s, ["KP_1", "R"], "RIGHT", times=5)
    tap(s, ["KP_2", "G"], "DOWN", times=2)
    hold(s, ["L"])
    tap(s, ["KP_0"], "UP", times=3)
    c.key_down(s, "F")
    c.resize(s, 100, 50)
    c.apply_to_scene(s, scene, draws)
    assert close(lit.material.ambient, (0.2, 0.2, 0.3))
    assert lit.material.shininess == pytest.approx(48.0 * 1.25 ** 3)  # 93.75
    assert lit.base_material.ambient == (0.1, 0.2, 0.3)
    assert close(marker.model[:3, 3], s.light_position) and s.light_position[0] > -3.0
    edited = lit.material
    c.apply_to_scene(s, scene, draws)  # nothing changed: the same material, not a new one
    assert lit.material is edited
    s.ambient_offset = (0.0, 0.0, 0.0)  # an edit undone: back to the object's own
    c.apply_to_scene(s, scene, draws)
    assert lit.material.ambient == (0.1, 0.2, 0.3) and lit.material.shininess == pytest.approx(93.75)
    assert close(marker.colour, (1.0, 0.9, 1.0)) and scene.light.diffuse == marker.colour
    assert scene.shading == "gouraud" and scene.size == (100, 50)
    c.resize(s, 0, 0)
    c.apply_to_scene(s, scene, draws)
    assert scene.size == (100, 50)  # a minimised window keeps the last size


def test_state_round_trips_through_json():
    import json
    s = fresh()
    tap(s, ["KP_2", "R"], "UP")
    c.key_down(s, "W")
    c.key_down(s, "UP")  # held: its hold time goes along
    t = ViewerState.from_dict(json.loads(json.dumps(s.to_dict())))
    assert t == s


# --- the overlay (Pillow only) -----------------------------------------------------------

def test_overlay_blend_by_hand():
    import numpy as np
    from softxenon.viewer import overlay

    # (patch * a + frame * (255 - a) + 127) // 255 per channel, cropped at the frame's edge,
    # into a strided view (the viewer blends into rgba[::-1, :, :3])
    rgba = np.full((4, 5, 4), 200, np.uint8)
    patch = np.zeros((2, 3, 4), np.uint8)
    patch[..., :3] = (10, 100, 255)
    patch[..., 3] = [[0, 128, 255], [64, 255, 1]]
    view = rgba[::-1, :, :3]
    overlay.blend(view, patch, 3, 3)  # only the patch's top-left 1x2 lands (row 3, columns 3-4)
    assert view[3, 3].tolist() == [200, 200, 200]  # alpha 0
    assert view[3, 4].tolist() == [(10 * 128 + 200 * 127 + 127) // 255, (100 * 128 + 200 * 127 + 127) // 255,
                                   (255 * 128 + 200 * 127 + 127) // 255]  # [105, 150, 228]
    assert (rgba[1:] == 200).all() and (rgba[0, :3] == 200).all() and (rgba[..., 3] == 200).all()


def test_overlay_readout_and_help():
    import numpy as np
    from softxenon.viewer import overlay
    from softxenon.viewer.window import window_pixels, rgb_view

    frame = window_pixels(np.full((240, 320, 3), 77, np.uint8))  # as the window takes frames
    s = fresh(shading="gouraud")
    text = overlay.readout_text(s, 12.5)
    assert "12.5 fps" in text and "Gouraud" in text and "ambient" in text and "shininess" in text
    # switched to Gouraud while it compiles: the frames, and the readout, are still Phong's
    waiting = overlay.readout_text(s, 12.5, "phong", "compiling Gouraud... 3 s").splitlines()
    assert "Phong [F]" in waiting[0] and waiting[1] == "compiling Gouraud... 3 s"
    out = overlay.overlaid(frame, text, s.help_visible)
    assert out is not frame and (frame[..., :3] == 77).all()  # the CPU frame is untouched
    changed = (rgb_view(out) != rgb_view(frame)).any(axis=2)
    # the readout sits bottom-left, clear of the bundled scene's light marker (top-left)
    assert changed[-20:, :40].any() and not changed[:20, :].any() and not changed[-20:, -40:].any()
    s.help_visible = True
    with_help = overlay.overlaid(frame, text, s.help_visible)
    assert (rgb_view(with_help) != rgb_view(out))[:20, :40].any()  # the help screen, top-left
    assert overlay.overlaid(frame, None, fresh().help_visible) is frame
    for keys, _ in c.HELP:
        assert keys in overlay.help_text()
