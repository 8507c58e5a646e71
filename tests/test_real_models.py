"""Real OBJ files from public test suites, vendored in tests/data/models (sources,
licences and what each exercises: tests/data/README.md)."""

import numpy as np

from conftest import MODELS
from softxenon.obj import load_obj
from softxenon.textures import load_texture


def model(relative: str):
    return MODELS / relative


def unique_in(mesh, part) -> int:
    return len(np.unique(mesh.indices[part.first:part.first + part.count]))


def test_joined_tetrahedra_15_unique_vertices_9_per_object():
    mesh = load_obj(model("trimesh/joined_tetrahedra.obj"))
    assert mesh.stats["unique_vertices"] == 15 and len(mesh.vertices) == 15
    assert [p.name for p in mesh.parts] == ["", "bottom"]
    assert [unique_in(mesh, p) for p in mesh.parts] == [9, 9]


def test_negative_indices_12_triangles_24_unique_vertices():
    mesh = load_obj(model("trimesh/negative_indices.obj"))
    assert mesh.stats["triangles"] == 12
    assert mesh.stats["unique_vertices"] == 24
    assert mesh.stats["faces_by_arity"] == {4: 6}
    # a cube of side 2: every normal is an axis direction
    assert np.all(np.abs(mesh.vertices[:, 5:]).max(axis=1) == 1)


def test_spot_triangulated_and_quadrangulated_index_alike():
    tri = load_obj(model("spot/spot_triangulated.obj"))
    quad = load_obj(model("spot/spot_quadrangulated.obj"))
    assert tri.stats["unique_vertices"] == quad.stats["unique_vertices"] == 3225
    assert tri.stats["positions"] == quad.stats["positions"]
    assert tri.stats["normals"] == 0 and tri.stats["generated_normals"] == 3 * tri.stats["triangles"]
    # generated normals are unit length, and uv comes from the file (a bit outside [0, 1])
    assert np.allclose(np.linalg.norm(tri.vertices[:, 5:], axis=1), 1, atol=1e-5)
    uv = tri.vertices[:, 3:5]
    assert 0 < uv.mean() < 1 and (uv.min() < 0 or uv.max() > 1)
    tex = load_texture(model("spot/spot_texture.png"))
    assert tex.dtype == np.uint8 and tex.shape[2] == 4


def test_cornell_box_objects_and_materials():
    mesh = load_obj(model("tinyobjloader/cornell_box.obj"))
    assert mesh.stats["objects"] == 9  # front_wall has its face commented out
    assert len(mesh.parts) == 8 and "front_wall" not in [p.name for p in mesh.parts]
    # 10 usemtl records over the 5 materials the MTL defines (tests/data/README.md)
    assert mesh.stats["usemtl"] == 10
    assert sorted(mesh.materials) == ["blue", "green", "light", "red", "white"]
    assert mesh.materials["red"].diffuse == (1, 0, 0)
    assert mesh.materials["light"].ambient == (20, 20, 20)
    assert mesh.warnings == []
    assert mesh.stats["triangles"] == 36 and mesh.stats["positions"] == 76


def test_cube_groups_with_multi_word_names_carry_the_material():
    mesh = load_obj(model("tinyobjloader/cube.obj"))
    got = [(p.name, p.material) for p in mesh.parts]
    assert got == [("front cube", "white"), ("back cube", "white"), ("right cube", "red"),
                   ("top cube", "white"), ("left cube", "green"), ("bottom cube", "white")]
    assert mesh.stats["groups"] == 6 and mesh.stats["triangles"] == 12


def test_tobj_quad_every_face_form_three_objects():
    mesh = load_obj(model("tobj/quad.obj"))
    assert mesh.stats["objects"] == 3
    assert [p.name for p in mesh.parts] == ["Quad", "Quad_face", "Tri_v_vn"]
    assert [p.count // 3 for p in mesh.parts] == [2, 2, 1]


def test_rapidobj_primitives_crlf_lines_and_points_counted():
    path = model("rapidobj/primitives.obj")
    assert b"\r\n" in path.read_bytes()
    mesh = load_obj(path)
    assert mesh.stats["lines"] == 2 and mesh.stats["points"] == 3
    assert mesh.stats["triangles"] == 4 and mesh.warnings == []


def test_floor_uv_origin_samples_the_tga_bottom_left_pixel():
    mesh = load_obj(model("tinyrenderer/floor.obj"))
    corner = mesh.vertices[np.all(mesh.vertices[:, 3:5] == 0, axis=1)]
    assert corner[:, :3].tolist() == [[-1, -1, -1]]  # the corner with uv (0, 0)
    tga = model("tinyrenderer/floor_diffuse.tga").read_bytes()
    id_len, image_type, descriptor = tga[0], tga[2], tga[17]
    assert image_type == 10 and descriptor & 0x20 == 0  # RLE, bottom row stored first
    # The first stored pixel (inside the first RLE packet) is the image's bottom-left.
    first = tga[18 + id_len + 1:18 + id_len + 5]
    b, g, r, a = first
    tex = load_texture(model("tinyrenderer/floor_diffuse.tga"))
    assert tex[0, 0].tolist() == [r, g, b, a]  # what uv (0, 0) samples
