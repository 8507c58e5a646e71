"""10,000 random key, scroll, mouse and resize events leave every viewer value finite and
in range (the robustness issue's item 5)."""

import math
import random

import pytest

from softxenon.scene import DEFAULT_SCENE, load_scene, prepare
from softxenon.viewer import controls as c

KEYS = ["W", "A", "S", "D", "E", "Q", "I", "J", "K", "L", "O", "U", "R", "G", "B", "UP", "DOWN",
        "LEFT", "RIGHT", "KP_0", "KP_1", "KP_2", "KP_3", "0", "1", "2", "3", "F", "H", "F1", "M",
        "P", "F12", "TAB", "SPACE", "Z", "KP_9", "ESCAPE"]


def check(state):
    for name in ("yaw", "pitch", "fov", "shininess_factor"):
        assert math.isfinite(getattr(state, name)), name
    assert all(math.isfinite(x) for x in state.position + state.light_position)
    assert c.FOV_MIN <= state.fov <= c.FOV_MAX
    assert -c.PITCH_LIMIT <= state.pitch <= c.PITCH_LIMIT
    assert -180.0 <= state.yaw < 180.0
    for comp in c.COMPONENTS:
        assert all(c.COLOUR_MIN <= x <= c.COLOUR_MAX for x in state.light_colour(comp))
        assert all(-1.0 <= x <= 1.0 for x in state.offset(comp))
    assert c.SHININESS_MIN / c.SHININESS_MAX <= state.shininess_factor <= c.SHININESS_MAX
    assert state.width >= 0 and state.height >= 0
    assert state.shading in c.SHADINGS and state.selected in c.COMPONENTS + ("shininess",)


@pytest.mark.parametrize("seed", [1, 2])
def test_ten_thousand_random_events_keep_the_state_sane(seed):
    rng = random.Random(seed)
    scene = load_scene(DEFAULT_SCENE)
    draws = prepare(scene)
    state = c.from_scene(scene)
    for i in range(5000):
        kind = rng.random()
        if kind < 0.35:
            c.key_down(state, rng.choice(KEYS))
        elif kind < 0.6:
            c.key_up(state, rng.choice(KEYS))
        elif kind < 0.7:
            c.scroll(state, rng.choice([-1, 1, 3, -120, 1e6, -1e6, 0.5]))
        elif kind < 0.8:
            c.mouse_button(state, rng.choice(["RIGHT", "LEFT"]), rng.random() < 0.5)
            c.mouse_move(state, rng.uniform(-5000, 5000), rng.uniform(-5000, 5000))
        elif kind < 0.85:
            c.resize(state, rng.choice([0, 1, 800, 8192, -5]), rng.choice([0, 1, 600, 8192, -5]))
        elif kind < 0.87:
            c.focus_lost(state)
        else:
            c.update(state, rng.choice([0.0, 1e-4, 0.016, 0.1, 5.0, -1.0, 1e9]))
        c.take_requests(state)
        if i % 500 == 0:
            check(state)
            c.apply_to_scene(state, scene, draws)
            for d in draws:
                m = d.material
                assert all(0.0 <= x <= 1.0 for x in m.ambient + m.diffuse + m.specular) or d.unlit
                assert c.SHININESS_MIN <= m.shininess <= c.SHININESS_MAX or d.unlit
    check(state)
