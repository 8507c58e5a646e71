"""Scene files: every key read, every mistake named by file and key."""

import math
from pathlib import Path

import numpy as np
import pytest

from softxenon import transforms
from softxenon.errors import SceneError
from softxenon.scene import DEFAULT_SCENE, check_size, load_scene, prepare, scene_from_obj

CUBE = """v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
f 1 2 3 4
f 5 6 7 8
"""


@pytest.fixture
def cube(tmp_path):
    p = tmp_path / "cube.obj"
    p.write_text(CUBE)
    return p


def write(tmp_path, text):
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return p


def test_full_scene_reads_every_key(tmp_path, cube):
    p = write(tmp_path, f"""
[render]
size = [320, 200]
shading = "gouraud"
background = [0.1, 0.2, 0.3]
[camera]
position = [1.0, 2.0, 3.0]
target = [0.0, 0.5, 0.0]
up = [0.0, 1.0, 0.0]
fov = 60.0
near = 0.5
far = 50.0
[light]
position = [4.0, 5.0, 6.0]
ambient = [0.2, 0.2, 0.2]
diffuse = [0.9, 0.8, 0.7]
specular = [1.0, 1.0, 1.0]
marker = "cube.obj"
[[objects]]
name = "box"
mesh = "cube.obj"
filter = "nearest"
position = [1.0, 0.0, 0.0]
rotation = [0.0, 90.0, 0.0]
scale = 2.0
material = {{ ambient = [0.3, 0.3, 0.3], diffuse = [0.6, 0.6, 0.6], specular = [0.2, 0.2, 0.2], shininess = 8.0 }}
""")
    s = load_scene(p)
    assert s.size == (320, 200) and s.shading == "gouraud" and s.background == (0.1, 0.2, 0.3)
    assert s.camera.fov == 60.0 and s.camera.near == 0.5 and s.camera.far == 50.0
    assert s.light.marker == cube.resolve()
    (o,) = s.objects
    assert o.name == "box" and o.filter == "nearest" and o.scale == (2.0, 2.0, 2.0)
    assert o.material.shininess == 8.0
    # model = T * Rz * Ry * Rx * S: (1, 0, 0) scaled by 2, turned 90 degrees about y -> (0, 0, -2), moved +x
    p1 = o.model_matrix() @ [1, 0, 0, 1]
    assert np.allclose(p1[:3], [1, 0, -2])
    draws = prepare(s)
    assert [d.name for d in draws] == ["box", "light"]
    assert draws[1].unlit and draws[1].colour == (0.9, 0.8, 0.7)
    assert np.allclose(draws[1].model @ [0, 0, 0, 1], [4, 5, 6, 1])


@pytest.mark.parametrize("text, key", [
    ("[render]\nsize = [0, 10]", "render.size"),
    ("[render]\nshading = 'flat'", "render.shading"),
    ("[render]\nbackground = [0, 0]", "render.background"),
    ("[camera]\nfov = 200.0", "camera.fov"),
    ("[camera]\nnear = 1.0\nfar = 1.0", "camera.far"),
    ("[camera]\nposition = [0, 0, 0]\ntarget = [0, 0, 0]", "camera.target"),
    ("[camera]\nup = [0, 0, -1]\nposition = [0, 0, 5]", "camera.up"),
    ("[light]\nposition = 'up'", "light.position"),
    ("[light]\ncolour = [1, 1, 1]", "light.colour"),
    ("[[objects]]\nname = 'x'", "objects[0].mesh"),
    ("[[objects]]\nmesh = 'missing.obj'", "objects[0].mesh"),
    ("[[objects]]\nmesh = 'cube.obj'\nfilter = 'cubic'", "objects[0].filter"),
    ("[[objects]]\nmesh = 'cube.obj'\nmaterial = { shininess = -1.0 }", "objects[0].material.shininess"),
    ("[[objects]]\nmesh = 'cube.obj'\nscale = [1, 2]", "objects[0].scale"),
    ("[rendr]\nsize = [1, 1]", "rendr"),
])
def test_scene_errors_name_the_file_and_the_key(tmp_path, cube, text, key):
    p = write(tmp_path, text)
    with pytest.raises(SceneError) as e:
        load_scene(p)
    message = str(e.value)
    assert message.startswith(f"{p}: [{key}] "), message
    assert "\n" not in message


def test_bad_toml_and_missing_file(tmp_path):
    with pytest.raises(SceneError, match=r"scene\.toml: not valid TOML"):
        load_scene(write(tmp_path, "[render\n"))
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(tmp_path / "nope.toml")


def test_size_strings():
    assert check_size("640x480") == (640, 480)
    for bad in ("640by480", "0x0", "-5x5", "x", "99999x10"):
        with pytest.raises(SceneError):
            check_size(bad)


def test_obj_as_scene_frames_the_bounding_sphere(cube):
    s = scene_from_obj(cube)
    cam = s.camera
    # every corner of the cube projects inside the frustum
    mvp = cam.projection_matrix(s.size[0] / s.size[1]) @ cam.view_matrix()
    corners = np.array([[x, y, z, 1] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    clip = corners @ mvp.T
    ndc = clip[:, :3] / clip[:, 3:]
    assert (np.abs(ndc) < 1).all()
    # the light is above and beside the camera
    assert s.light.position[1] > cam.position[1] and s.light.position[0] > cam.position[0]


def test_bundled_scene_loads_and_prepares():
    s = load_scene(DEFAULT_SCENE)
    draws = prepare(s)
    assert len(s.objects) >= 5
    triangles = sum(len(d.indices) // 3 for d in draws)
    assert 3000 <= triangles <= 20000
    assert any(d.texture.shape[0] > 1 for d in draws)  # textured
    assert draws[-1].unlit  # the light's marker comes last


def test_each_part_carries_only_the_vertices_it_uses(tmp_path):
    # two materials: two parts of one vertex array; each draw gets its own used vertices
    # (the vertex stage then shades nothing it does not draw), the same triangles
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 1 0 0\nnewmtl b\nKd 0 1 0\n")
    (tmp_path / "two.obj").write_text(CUBE.replace("f 1 2 3 4\n", "mtllib m.mtl\nusemtl a\nf 1 2 3 4\nusemtl b\n"))
    from softxenon.obj import load_obj
    mesh = load_obj(tmp_path / "two.obj")
    assert len(mesh.parts) == 2 and len(mesh.vertices) == 8
    draws = prepare(scene_from_obj(tmp_path / "two.obj"))[:2]
    for d, part in zip(draws, mesh.parts):
        assert len(d.vertices) == 4  # one quad of the cube each
        assert d.indices.dtype == np.uint32 and d.indices.max() == 3
        whole = mesh.vertices[mesh.indices[part.first:part.first + part.count]]
        assert np.array_equal(d.vertices[d.indices], whole)  # corner by corner, the same triangles
    from softxenon.scene import ResourceCache
    cache = ResourceCache()  # the viewer re-prepares with one cache: compacted once, reused
    again = prepare(scene_from_obj(tmp_path / "two.obj"), cache)[0]
    assert prepare(scene_from_obj(tmp_path / "two.obj"), cache)[0].vertices is again.vertices


@pytest.fixture
def counted_loads(monkeypatch):
    """The paths load_obj reads, in order."""
    from softxenon import obj
    reads, load = [], obj.load_obj
    monkeypatch.setattr(obj, "load_obj", lambda path: reads.append(Path(path)) or load(path))
    return reads


def test_an_obj_is_read_once_for_framing_and_drawing(cube, counted_loads):
    from softxenon.render import Renderer
    scene = scene_from_obj(cube).with_options(size=(8, 6))  # frames the camera with it
    renderer = Renderer()
    renderer.render(scene)
    renderer.render(scene)
    assert counted_loads == [cube.resolve()]


def test_a_cached_mesh_is_read_again_when_its_file_changes(cube, counted_loads):
    import os

    from softxenon.scene import ResourceCache
    cache = ResourceCache()
    first = cache.mesh(cube)
    assert cache.mesh(cube) is first
    cube.write_text(CUBE.replace("f 5 6 7 8\n", ""))  # other size and time
    os.utime(cube, ns=(1, 1))
    assert cache.mesh(cube).stats["faces"] == 1 and len(counted_loads) == 2
    stale = scene_from_obj(cube)  # what it read is not taken once the file has changed
    cube.write_text(CUBE)
    prepare(stale, cache)
    assert cache.mesh(cube).stats["faces"] == 2 and len(counted_loads) == 4


def test_look_at_is_glm_lookat():
    """Hand-worked: eye (0, 0, 5) looking at the origin, y up: the view is a translation by
    -5 along z; from (5, 0, 0) the world's -x axis becomes the view's z axis."""
    assert np.allclose(transforms.look_at((0, 0, 5), (0, 0, 0), (0, 1, 0)),
                       [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -5], [0, 0, 0, 1]])
    m = transforms.look_at((5, 0, 0), (0, 0, 0), (0, 1, 0))
    assert np.allclose(m @ [0, 0, 0, 1], [0, 0, -5, 1])      # the target is straight ahead
    assert np.allclose(m[:3, :3] @ [1, 0, 0], [0, 0, 1])     # +x (towards the eye) is view +z
    assert np.allclose(m[:3, :3] @ [0, 0, 1], [-1, 0, 0])    # world +z is on the camera's left


def test_cross3_is_the_cross_product():
    rng = np.random.default_rng(3)
    for a, b in rng.normal(size=(20, 2, 3)):
        assert np.allclose(transforms.cross3(a, b), np.cross(a, b), rtol=0, atol=1e-12)
    assert transforms.cross3((1, 0, 0), (0, 1, 0)).tolist() == [0.0, 0.0, 1.0]
