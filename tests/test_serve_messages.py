"""softxenon serve without a network or a browser: the browser's key codes as the controls
name them, the pages' messages through the controls module, and the backpressure rule.
Pure Python, no numba."""

import json

import pytest

from softxenon.serve import keys
from softxenon.serve.session import MAX_MESSAGE, Frame, MessageError, Session, parse
from softxenon.viewer import controls
from softxenon.viewer.controls import ViewerState


def msg(**fields) -> str:
    return json.dumps(fields)


def key(code, down=True) -> str:
    return msg(type="key", code=code, down=down)


def session_with(n=1, **state):
    s = Session(ViewerState(**state))
    return (s, *[s.connect(f"127.0.0.1:{i}") for i in range(n)])


# --- the browser's keys: every row of the control scheme, by KeyboardEvent.code ------------

@pytest.mark.parametrize("code,name", [
    ("KeyW", "W"), ("KeyA", "A"), ("KeyS", "S"), ("KeyD", "D"), ("KeyE", "E"), ("KeyQ", "Q"),  # camera
    ("KeyI", "I"), ("KeyJ", "J"), ("KeyK", "K"), ("KeyL", "L"), ("KeyO", "O"), ("KeyU", "U"),  # light
    ("Numpad1", "KP_1"), ("Numpad2", "KP_2"), ("Numpad3", "KP_3"), ("Numpad0", "KP_0"),      # lighting
    ("Digit1", "1"), ("Digit2", "2"), ("Digit3", "3"), ("Digit0", "0"),
    ("KeyR", "R"), ("KeyG", "G"), ("KeyB", "B"),
    ("ArrowUp", "UP"), ("ArrowDown", "DOWN"), ("ArrowLeft", "LEFT"), ("ArrowRight", "RIGHT"),
    ("KeyM", "M"), ("KeyF", "F"), ("KeyH", "H"), ("F1", "F1"), ("KeyP", "P"), ("F12", "F12"),
])
def test_every_key_of_the_control_scheme_has_its_code(code, name):
    assert keys.key_name(code) == name


def test_every_key_the_window_knows_but_escape_comes_from_the_browser():
    """So a key the controls learn later works in the page as soon as in the window."""
    import glfw

    from softxenon.viewer.window import _key_names

    window = set(_key_names(glfw).values())
    assert window - set(keys.CODES.values()) == {"ESCAPE"}


def test_escape_and_unknown_codes_map_to_nothing():
    for code in ("Escape", "IntlBackslash", "", "keyw", "Key W"):
        assert keys.key_name(code) is None


@pytest.mark.parametrize("delta_y,mode,notches", [
    (-100, 0, 1.0),   # Chromium: one notch up is deltaY -100 pixels, and zooms in
    (200, 0, -2.0),
    (-3, 1, 1.0),     # Firefox: 3 lines a notch
    (1, 2, -1.0),     # a page
    (-50, 0, 0.5),    # a touchpad's half notch
])
def test_wheel_deltas_are_notches_up_positive(delta_y, mode, notches):
    assert keys.wheel_notches(delta_y, mode) == notches


# --- the messages, through the controls module --------------------------------------------

def test_a_held_key_moves_the_camera_when_the_frame_loop_updates():
    s, page = session_with(position=(0.0, 1.0, 6.0), yaw=-90.0, speed=2.5)
    s.handle(page, key("KeyW"))
    assert s.state.held == {"W"}
    controls.update(s.state, 0.5)
    assert s.state.position == pytest.approx((0.0, 1.0, 6.0 - 1.25))  # along hfront = -z
    s.handle(page, key("KeyW", down=False))
    controls.update(s.state, 0.5)
    assert s.state.held == set() and s.state.position == pytest.approx((0.0, 1.0, 4.75))


def test_the_report_chord_numpad1_r_down_lowers_the_ambient_red_one_step_a_tap():
    s, page = session_with()
    for code in ("Numpad1", "KeyR", "ArrowDown"):
        s.handle(page, key(code))
    assert s.state.selected == "ambient"
    assert s.state.light_ambient == pytest.approx((1.0 - controls.COLOUR_STEP, 1.0, 1.0))  # at once
    controls.update(s.state, 0.2)  # shorter than the repeat delay: still the one step
    assert s.state.light_ambient == pytest.approx((0.95, 1.0, 1.0))
    s.handle(page, key("ArrowDown", down=False))
    s.handle(page, key("ArrowDown"))  # a second tap, a second step
    assert s.state.light_ambient == pytest.approx((0.90, 1.0, 1.0))


def test_a_held_arrow_moves_on_past_the_repeat_delay_as_the_frame_loop_updates():
    s, page = session_with()
    for code in ("Numpad1", "KeyR", "ArrowDown"):
        s.handle(page, key(code))
    controls.update(s.state, controls.REPEAT_DELAY + 0.1)  # one step, then 0.1 s of the rate
    expected = 1.0 - controls.COLOUR_STEP - 0.1 * controls.COLOUR_RATE
    assert s.state.light_ambient == pytest.approx((expected, 1.0, 1.0))
    s.handle(page, key("ArrowDown", down=False))
    controls.update(s.state, 0.5)
    assert s.state.light_ambient == pytest.approx((expected, 1.0, 1.0))  # let go: it stays


def test_wheel_zooms_and_f_switches_shading():
    s, page = session_with(fov=45.0)
    s.handle(page, msg(type="wheel", deltaY=-200, deltaMode=0))
    assert s.state.fov == 43.0
    s.handle(page, key("KeyF"))
    s.handle(page, key("KeyF", down=False))
    assert s.state.shading == "gouraud"


def test_mouse_look_with_the_right_button_turns_the_camera():
    s, page = session_with(yaw=-90.0, pitch=0.0)
    s.handle(page, msg(type="move", dx=100, dy=0))
    assert s.state.yaw == -90.0  # not looking: a stray mouse does nothing
    s.handle(page, msg(type="button", button=2, down=True))
    s.handle(page, msg(type="move", dx=100, dy=-50))
    assert (s.state.yaw, s.state.pitch) == pytest.approx((-80.0, 5.0))
    s.handle(page, msg(type="button", button=2, down=False))
    assert not s.state.looking


def test_m_toggles_mouse_look():
    s, page = session_with()
    s.handle(page, key("KeyM"))
    s.handle(page, key("KeyM", down=False))
    assert s.state.mouse_look and s.state.looking


def test_p_asks_for_a_screenshot_for_that_page_only():
    s, one, two = session_with(2)
    s.handle(one, key("KeyP"))
    assert one.requests == ["screenshot"] and two.requests == [] and s.state.requests == []


def test_escape_does_not_stop_the_server():
    s, page = session_with()
    s.handle(page, key("Escape"))
    assert s.state.running and s.state.held == set()


def test_a_key_two_pages_hold_stays_held_until_both_let_go():
    s, one, two = session_with(2)
    s.handle(one, key("KeyW"))
    s.handle(two, key("KeyW"))
    s.handle(one, key("KeyW", down=False))
    assert s.state.held == {"W"}
    s.handle(two, key("KeyW", down=False))
    assert s.state.held == set()


def test_each_press_acts_even_while_another_page_holds_the_key():
    s, one, two = session_with(2)
    s.handle(one, key("KeyF"))
    s.handle(two, key("KeyF"))
    assert s.state.shading == "phong"  # switched twice


def test_focus_loss_lets_go_of_that_pages_keys_only():
    s, one, two = session_with(2)
    for code in ("KeyW", "KeyR", "ArrowUp"):
        s.handle(one, key(code))
    s.handle(two, key("KeyD"))
    s.handle(one, msg(type="button", button=2, down=True))
    s.handle(one, msg(type="blur"))
    assert s.state.held == {"D"} and not s.state.mouse_look_button
    s.handle(two, msg(type="blur"))
    assert s.state.held == set()


def test_a_page_going_away_lets_go_of_what_it_held():
    s, one, two = session_with(2)
    s.handle(one, key("KeyW"))
    s.handle(one, msg(type="button", button=2, down=True))
    s.disconnect(one)
    assert s.state.held == set() and not s.state.looking and s.clients == [two]


def test_v_cycles_the_buffer_views():
    s, page = session_with()
    for view in ("depth", "normals"):
        s.handle(page, key("KeyV"))
        s.handle(page, key("KeyV", down=False))
        assert s.state.view == view


def test_a_click_inspects_a_pixel_and_a_second_on_it_hides_it_not_while_looking():
    s, one, two = session_with(2)
    s.handle(one, msg(type="click", x=799, y=0))
    assert s.state.inspect == (799, 0)  # from the top-left, as in the PNG
    s.handle(two, msg(type="click", x=799, y=0))  # the state is shared: any page hides it
    assert s.state.inspect is None
    s.handle(one, msg(type="button", button=2, down=True))
    s.handle(one, msg(type="click", x=10, y=10))
    assert s.state.inspect is None  # mouse look: the cursor is not on a pixel


def test_a_repeated_down_is_one_press():
    s, page = session_with()
    s.handle(page, key("KeyF"))
    s.handle(page, key("KeyF"))  # the page sends no repeats; one that slips through is ignored
    assert s.state.shading == "gouraud"


def test_while_loading_events_are_ignored_and_acks_still_count():
    s = Session()
    page = s.connect("x")
    s.handle(page, key("KeyW"))
    s.handle(page, msg(type="wheel", deltaY=-100, deltaMode=0))
    s.handle(page, msg(type="button", button=2, down=True))
    assert page.held == set() and page.buttons == set()
    page.next_frame(Frame(1, b""))
    s.handle(page, msg(type="ack", frame=1))
    assert not page.in_flight


# --- what is not a page's message ---------------------------------------------------------

@pytest.mark.parametrize("text,why", [
    ("garbage", "not JSON"),
    ("[1, 2]", "not an object"),
    ('{"code": "KeyW"}', "not an object with a type"),
    ('{"type": 3}', "not an object with a type"),
    (msg(type="warp"), "unknown type"),
    (msg(type="key", code=5, down=True), "code is not a string"),
    (msg(type="key", code="KeyW", down=1), "down is not true or false"),
    (msg(type="key", code="KeyW"), "down is not true or false"),
    (msg(type="wheel", deltaY="up", deltaMode=0), "deltaY is not a number"),
    (msg(type="wheel", deltaY=1e300, deltaMode=0), "outside"),
    (msg(type="wheel", deltaY=-100, deltaMode=7), "outside"),
    ('{"type": "move", "dx": NaN, "dy": 0}', "dx is not a number"),
    ('{"type": "move", "dx": Infinity, "dy": 0}', "dx is not a number"),
    (msg(type="move", dx=True, dy=0), "dx is not a number"),
    (msg(type="ack", frame=-1), "outside"),
    ("[" * 100000, "characters, more than"),
    (msg(type="key", code="K" * MAX_MESSAGE, down=True), "characters, more than"),
    (b'{"type": "blur"}', "not a text message"),
    (msg(type="click", x=800, y=0), "x 800 is outside the frame"),   # the state's 800x600
    (msg(type="click", x=0, y=600), "y 600 is outside the frame"),
    (msg(type="click", x=-1, y=0), "outside the frame"),
    (msg(type="click", x=1.5, y=0), "x is not a whole number"),
    (msg(type="click", x=1, y="2"), "y is not a whole number"),
    (msg(type="click", x=False, y=0), "x is not a whole number"),
    (msg(type="click", y=0), "x is not a whole number"),
])
def test_a_message_that_is_not_a_pages_is_refused_and_changes_nothing(text, why):
    s, page = session_with()
    s.handle(page, key("KeyA"))
    before = s.state.to_dict()
    with pytest.raises(MessageError, match=why):
        s.handle(page, text)
    assert s.state.to_dict() == before and page.held == {"A"}


def test_the_largest_real_message_is_far_below_the_limit():
    longest = msg(type="wheel", deltaY=-9999.999999999, deltaMode=0)
    assert len(longest) < MAX_MESSAGE / 10
    assert parse(longest)["deltaY"] == pytest.approx(-9999.999999999)


def test_a_deeply_nested_message_is_refused_not_a_crash():
    with pytest.raises(MessageError):
        parse("[" * (MAX_MESSAGE // 2 - 1) + "]" * (MAX_MESSAGE // 2 - 1))


# --- backpressure: at most one frame on its way, and then the newest ----------------------

def test_a_page_gets_no_frame_while_one_is_on_its_way_then_the_newest():
    s, page = session_with()
    assert page.next_frame(None) is None
    assert page.next_frame(Frame(1, b"1")).number == 1 and page.in_flight
    assert page.next_frame(Frame(2, b"2")) is None   # dropped: frame 1 is not acked
    assert page.next_frame(Frame(3, b"3")) is None
    page.ack(2)                                      # not the frame it was sent: no effect
    assert page.in_flight
    s.handle(page, msg(type="ack", frame=1))
    assert page.next_frame(Frame(3, b"3")).number == 3  # the newest; 2 was never sent
    page.ack(3)
    assert page.next_frame(Frame(3, b"3")) is None    # nothing newer


def test_the_loop_renders_only_while_some_page_can_take_a_frame():
    s, one, two = session_with(2)
    first, second = Frame(1, b""), Frame(2, b"")
    one.next_frame(first)
    assert s.anyone_ready(first)
    two.next_frame(first)
    assert s.anyone_ready(first)       # both decode the newest: the next renders meanwhile
    assert not s.anyone_ready(second)  # ... and once it is made, nothing more until an ack
    one.ack(1)
    assert s.anyone_ready(second)
    assert not Session(ViewerState()).anyone_ready(first)  # nobody connected: nothing to render

