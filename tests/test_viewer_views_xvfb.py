"""The viewer's V key under Xvfb: it goes round the buffer views, each frame is exactly the
view `softxenon render --view` makes of the same state, and it comes back to the shaded image.
(The harness is test_viewer_xvfb.py's.)"""

import numpy as np
import pytest

from test_viewer_xvfb import Viewer, check_frame, headless, xvfb  # noqa: F401 - xvfb is a fixture


def headless_view(state_dict, name):
    """The view ``name`` of this viewer state, rendered without a window."""
    from softxenon import views
    from softxenon.render import Renderer
    from softxenon.scene import load_scene_or_obj, prepare
    from softxenon.viewer import controls

    state = controls.ViewerState.from_dict(state_dict)
    scene = load_scene_or_obj(None)
    renderer = Renderer()
    draws = prepare(scene, renderer.resources)
    controls.apply_to_scene(state, scene, draws)
    return views.render_view(scene, name, renderer, draws=draws).image


@pytest.mark.xvfb
def test_v_cycles_the_buffer_views(xvfb, tmp_path):  # noqa: F811 - the fixture
    # compile (or load) the programs and the debug program first: no frame waits long
    headless_view(dict(width=32, height=24), "normals")
    headless(dict(width=32, height=24))
    v = Viewer(xvfb, tmp_path, "--size", "160x120")
    try:
        first = v.wait(timeout=120)
        assert first["view"] == "shaded" and first["state"]["view"] == "shaded"
        for name in ("depth", "normals"):
            v.xdotool("key", "v")
            d = v.wait(lambda d: d["view"] == name, timeout=120)
            assert d["state"]["view"] == name and d["compiling"] is None
            assert np.array_equal(d["window"], d["shown"])
            assert not np.array_equal(d["shown"], d["frame"])  # the readout, naming the view
            assert np.array_equal(d["frame"], headless_view(d["state"], name)), name
        for _ in range(6):  # uv, mip, overdraw, triangles, wireframe, and back
            v.xdotool("key", "v")
        d = v.wait(lambda d: d["state"]["view"] == "shaded" and d["view"] == "shaded", timeout=60)
        check_frame(d)
        v.xdotool("key", "Escape")
        assert v.proc.wait(20) == 0
    finally:
        v.close()
