"""The bundled scene (assets/) is reproducible and well formed.

These tests parse the files themselves (no softxenon loader), so they check the assets,
not the renderer.
"""

from __future__ import annotations

import importlib.util
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from conftest import REPO

ASSETS = REPO / "assets"
XENON = ASSETS / "xenon"
SCENE = XENON / "scene.toml"


def _generator():
    spec = importlib.util.spec_from_file_location("make_xenon_assets", REPO / "tools" / "make_xenon_assets.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _parse_obj(path: Path):
    """-> (positions (N,3), normals (M,3) or empty, faces: list of [(v, vt, vn), ...]) 0-based."""
    v, vn, faces = [], [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            v.append([float(x) for x in parts[1:4]])
        elif parts[0] == "vn":
            vn.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            corners = []
            for c in parts[1:]:
                idx = c.split("/") + ["", ""]
                corners.append(tuple(int(i) - 1 if i else None for i in idx[:3]))
            faces.append(corners)
    return np.array(v), np.array(vn).reshape(-1, 3), faces


def _directive(path: Path, key: str) -> list[str]:
    return [line.split(None, 1)[1].strip() for line in path.read_text().splitlines() if line.startswith(key + " ")]


def _triangles(path: Path) -> int:
    return sum(len(f) - 2 for f in _parse_obj(path)[2])


def _scene():
    return tomllib.loads(SCENE.read_text())


def _model_matrix(obj) -> np.ndarray:
    rx, ry, rz = (math.radians(a) for a in obj.get("rotation", [0.0, 0.0, 0.0]))
    s = obj.get("scale", 1.0)
    s = [s] * 3 if isinstance(s, (int, float)) else s

    def rot(axis, a):
        c, sn = math.cos(a), math.sin(a)
        m = np.eye(4)
        i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -sn, sn, c
        return m

    t = np.eye(4)
    t[:3, 3] = obj.get("position", [0.0, 0.0, 0.0])
    return t @ rot("z", rz) @ rot("y", ry) @ rot("x", rx) @ np.diag(list(s) + [1.0])


def test_regenerating_reproduces_committed_files(tmp_path):
    assert _generator().main(tmp_path) == 0
    generated = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert Path("xenon/scene.toml") in generated and Path("light.obj") in generated
    for rel in generated:
        committed = ASSETS / rel
        assert committed.is_file(), f"{rel} is generated but not in assets/"
        assert committed.read_bytes() == (tmp_path / rel).read_bytes(), f"{rel} differs: rerun the generator"
    stale = sorted(p.relative_to(ASSETS) for p in XENON.rglob("*") if p.is_file())
    assert set(stale) <= set(generated), "files in assets/xenon the generator does not make"


def test_scene_triangle_count_in_range():
    scene = _scene()
    total = sum(_triangles(SCENE.parent / o["mesh"]) for o in scene["objects"])
    assert 2000 <= total <= 20000, total


def test_every_obj_has_mtl_with_existing_texture():
    objs = sorted(XENON.glob("*.obj"))
    assert len(objs) >= 5
    for obj in objs:
        mtllibs = _directive(obj, "mtllib")
        assert mtllibs, f"{obj.name} has no mtllib"
        mtl = obj.parent / mtllibs[0]
        assert mtl.is_file(), f"{obj.name}: missing {mtl.name}"
        used = set(_directive(obj, "usemtl"))
        assert used <= set(_directive(mtl, "newmtl")), f"{obj.name} uses an undefined material"
        maps = _directive(mtl, "map_Kd")
        assert maps, f"{mtl.name} has no map_Kd"
        png = mtl.parent / maps[0]
        assert png.suffix == ".png" and png.is_file(), f"{mtl.name}: missing {maps[0]}"
        with Image.open(png) as im:
            assert im.format == "PNG" and im.size[0] >= 64 and im.size[1] >= 64
        for key in ("Ka", "Kd", "Ks", "Ns"):
            assert _directive(mtl, key), f"{mtl.name} lacks {key}"


def test_some_obj_has_quads_and_one_lacks_normals():
    with_quads = [p.name for p in XENON.glob("*.obj") if any(len(f) == 4 for f in _parse_obj(p)[2])]
    assert with_quads
    without_normals = [p.name for p in XENON.glob("*.obj") if len(_parse_obj(p)[1]) == 0]
    assert without_normals == ["asteroid_b.obj"]


@pytest.mark.parametrize("path", sorted(XENON.glob("*.obj")) + [ASSETS / "light.obj"], ids=lambda p: p.name)
def test_faces_wind_counter_clockwise_from_outside(path):
    v, vn, faces = _parse_obj(path)
    centre = v.mean(axis=0)
    bad = 0
    for f in faces:
        p = v[[c[0] for c in f]]
        geo = np.zeros(3)
        for k in range(1, len(p) - 1):
            geo += np.cross(p[k] - p[0], p[k + 1] - p[0])
        if np.linalg.norm(geo) < 1e-12:
            continue
        if f[0][2] is not None:
            outward = vn[[c[2] for c in f]].sum(axis=0)
        else:  # no normals (a star-shaped rock): away from the centre
            outward = p.mean(axis=0) - centre
        bad += geo @ outward <= 0
    assert bad == 0, f"{bad} of {len(faces)} faces wind against their normals"


def test_uvs_and_normals_are_sane():
    for path in sorted(XENON.glob("*.obj")):
        vt = np.array([[float(x) for x in line.split()[1:3]] for line in path.read_text().splitlines()
                       if line.startswith("vt ")])
        assert len(vt) and vt.min() >= 0.0 and vt.max() <= 1.5, path.name  # > 1 only across a seam
        _, vn, _ = _parse_obj(path)
        if len(vn):
            assert np.allclose(np.linalg.norm(vn, axis=1), 1.0, atol=1e-5), path.name


def test_scene_file_format_and_framing():
    scene = _scene()
    render, cam, light = scene["render"], scene["camera"], scene["light"]
    assert render["size"] == [800, 600] and render["shading"] in ("phong", "gouraud")
    assert 0.0 < max(render["background"]) < 0.2 and render["background"][2] == max(render["background"])
    assert cam["fov"] == 45.0 and cam["near"] == 0.1 and cam["far"] == 100.0
    assert (SCENE.parent / light["marker"]).is_file()

    eye, target, up = (np.array(cam[k], dtype=float) for k in ("position", "target", "up"))
    f = (target - eye) / np.linalg.norm(target - eye)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    tan_y = math.tan(math.radians(cam["fov"]) / 2)
    tan_x = tan_y * render["size"][0] / render["size"][1]

    def view(p):  # -> (right, up, depth)
        d = np.asarray(p, dtype=float) - eye
        return d @ s, d @ u, d @ f

    def inside(p, margin=1.0):
        x, y, z = view(p)
        return z > cam["near"] and abs(x) < margin * tan_x * z and abs(y) < margin * tan_y * z

    assert inside(light["position"], 0.95), "light marker off screen"
    names = set()
    for obj in scene["objects"]:
        names.add(obj["name"])
        assert obj.get("filter", "mipmap") in ("nearest", "linear", "mipmap")
        assert (SCENE.parent / obj["mesh"]).is_file()
        if "texture" in obj:
            assert (SCENE.parent / obj["texture"]).is_file()
        v = _parse_obj(SCENE.parent / obj["mesh"])[0]
        world = (_model_matrix(obj) @ np.c_[v, np.ones(len(v))].T).T[:, :3]
        depth = (world - eye) @ f
        # every vertex in front of the near plane and before the far one (no clipping needed)
        assert depth.min() > 1.0 and depth.max() < cam["far"], obj["name"]
        if obj["name"] != "starfield":  # the backdrop is meant to overfill the view
            assert inside(world.mean(axis=0), 0.9), f"{obj['name']} is off screen"
    assert {"ship", "planet", "drone", "pickup"} <= names
    assert sum(1 for n in names if n.startswith("asteroid")) >= 4

    # the ship sits in the lower middle of the frame, nose up the screen (-z)
    ship = next(o for o in scene["objects"] if o["name"] == "ship")
    x, y, z = view(ship["position"])
    assert abs(x / (tan_x * z)) < 0.2 and -0.9 < y / (tan_y * z) < -0.2
    # the starfield covers the whole view
    star = next(o for o in scene["objects"] if o["name"] == "starfield")
    corners = (_model_matrix(star) @ np.array([[-1, -0.5, 0, 1], [1, 0.5, 0, 1]]).T).T[:, :3]
    (x0, y0, z0), (x1, y1, z1) = view(corners[0]), view(corners[1])
    assert x0 < -tan_x * z0 and x1 > tan_x * z1 and y0 < -tan_y * z0 and y1 > tan_y * z1
