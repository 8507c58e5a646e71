"""Broken files, one test each: what every kind of bad input gives (docs/robustness.md).

The fixtures are in tests/corpus/, named after the behaviour; a few cases that need a
temporary file (long names, a sparse file, a lowered size limit) are written here.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from softxenon import obj as obj_module
from softxenon.cli import main
from softxenon.errors import ObjError, SceneError, TextureError
from softxenon.obj import load_obj, parse_obj
from softxenon.render import Renderer
from softxenon.scene import ResourceCache, load_scene, prepare, scene_from_obj
from softxenon.textures import WHITE_TEXTURE, load_texture
from conftest import REPO

CORPUS = Path(__file__).resolve().parent / "corpus"
DOCS = REPO / "docs" / "robustness.md"


def error_of(name: str) -> str:
    with pytest.raises(ObjError) as info:
        load_obj(CORPUS / name)
    return str(info.value)


def render_small(path: Path, size=(16, 12)):
    """(image, renderer) for an OBJ drawn as `softxenon render` would, at a tiny size."""
    renderer = Renderer(ResourceCache())
    image = renderer.render(scene_from_obj(path).with_options(size=size))
    return image, renderer


# ------------------------------------------------------------------------------ indices

def test_zero_index_is_an_error_naming_the_line():
    assert error_of("zero_index.obj") == (
        f"{CORPUS / 'zero_index.obj'}:4: vertex index 0 in '0' (OBJ indices start at 1)")


def test_index_past_the_last_vertex_is_an_error():
    assert error_of("index_out_of_range.obj") == (
        f"{CORPUS / 'index_out_of_range.obj'}:4: vertex index 4 in '4' is out of range "
        "(3 vertices in the file)")


def test_negative_index_reaching_before_the_first_vertex_is_an_error():
    assert error_of("negative_index_before_start.obj") == (
        f"{CORPUS / 'negative_index_before_start.obj'}:4: vertex index -4 in '-4' is out of "
        "range (3 vertices in the file, 3 before this face)")


@pytest.mark.parametrize("index", ["99999999999999999999999", "-99999999999999999999999",
                                   "9223372036854775808", "4294967296"])
def test_indices_beyond_int64_or_uint32_are_out_of_range_not_wrapped(index):
    # 4294967296 would wrap to 0 in a uint32 index buffer: it must be refused, not drawn
    with pytest.raises(ObjError, match=rf"^m\.obj:4: vertex index -?\d+ in '{index}' is out of range"):
        parse_obj(f"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 {index}\n", path="m.obj")


def test_normal_index_without_any_vn_is_an_error():
    assert error_of("normal_index_without_vn.obj").endswith(
        ":4: normal index 1 in '1//1' is out of range (0 normals in the file)")


# ------------------------------------------------------------------------------ numbers

def test_malformed_exponent_is_an_error():
    assert error_of("malformed_exponent.obj") == (
        f"{CORPUS / 'malformed_exponent.obj'}:2: malformed number '3.1+e2'")


def test_nan_and_inf_load_and_are_counted_and_warned():
    m = load_obj(CORPUS / "nan_and_inf.obj")
    assert m.stats["nonfinite"]["positions"] == 3 and m.stats["triangles"] == 2
    assert m.warnings == [f"{CORPUS / 'nan_and_inf.obj'}:1: 3 non-finite value(s) in positions "
                          "(first here)"]


def test_msvc_ind_and_inf_spellings_read_as_nan_and_inf():
    m = load_obj(CORPUS / "msvc_nonfinite.obj")
    corners = m.vertices[m.indices].reshape(-1, 3, 8)[0, :, :3]
    assert np.isnan(corners[0, 0]) and corners[1, 1] == -np.inf and np.isnan(corners[2, 2])
    assert m.stats["nonfinite_values"] == 3


def test_non_finite_vertices_render_the_finite_triangles_only():
    image, renderer = render_small(CORPUS / "nan_and_inf.obj")
    (_, stats), = renderer.last_stats
    assert stats.triangles_in == 2 and stats.triangles_clipped == 1  # the NaN one is dropped
    assert stats.fragments > 0 and image.any()


def test_inf_and_huge_coordinates_load_without_numpy_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        m = parse_obj("v inf 0 0\nv 1 -inf 0\nv 0 1 1e308\nv 1e308 1e308 0\nf 1 2 3 4\n"
                      "v 1e400 0 0\nf 1 2 5\n")
    assert m.stats["nonfinite_values"] == 3 and m.stats["triangles"] == 3


# ------------------------------------------------------------------ encodings and lines

def test_utf16_with_bom_loads():
    m = load_obj(CORPUS / "utf16_bom.obj")
    assert m.parts[0].name == "caf\u00e9" and m.stats["triangles"] == 1


def test_binary_garbage_is_an_error_not_a_crash():
    assert error_of("binary_garbage.obj") == (
        f"{CORPUS / 'binary_garbage.obj'}:1: not UTF-8 text (byte 0)")


def test_continuation_before_crlf_joins_the_lines():
    m = load_obj(CORPUS / "continuation_before_crlf.obj")
    assert m.stats["positions"] == 3 and m.stats["triangles"] == 1
    assert m.vertices[m.indices[0], :3].tolist() == [0, 0, 0]  # "v 0 0 \\\r\n0" is one vertex


def test_continuation_in_a_comment_continues_the_comment():
    m = load_obj(CORPUS / "continuation_in_comment.obj")
    assert m.stats["faces"] == 1  # "f 1 2 3" after "# ... \\" is part of the comment
    tri = m.vertices[m.indices, :3].tolist()
    assert tri == [[0, 0, 0], [0, 1, 0], [1, 0, 0]]  # the face left is "f 1 3 2"


def test_continuation_onto_a_blank_line_ends_the_record_and_keeps_line_numbers():
    # "v 0 0 0 \\" + blank line is the vertex "v 0 0 0"; the error is reported on the
    # physical line 7, where "f 2 3 9" really is
    assert error_of("continuation_onto_blank_line.obj").endswith(
        ":7: vertex index 9 in '9' is out of range (4 vertices in the file)")


def test_docs_say_what_continuations_do():
    text = DOCS.read_text(encoding="utf-8")
    for case in ("before CRLF", "in a comment", "onto a blank line"):
        assert re.search(rf"continuation[^|\n]*{case}", text), case


# ----------------------------------------------------------------- faces and emptiness

def test_one_and_two_vertex_faces_are_skipped_with_a_warning():
    m = load_obj(CORPUS / "one_and_two_vertex_faces.obj")
    assert m.stats["skipped_faces"] == 2 and m.stats["triangles"] == 1
    assert m.warnings == [f"{CORPUS / 'one_and_two_vertex_faces.obj'}:4: skipped 2 face(s) "
                          "with fewer than 3 vertices"]


@pytest.mark.parametrize("name,positions", [("empty.obj", 0), ("no_faces.obj", 3)])
def test_no_faces_renders_the_background_and_warns(name, positions, tmp_path, capsys):
    m = load_obj(CORPUS / name)
    assert m.stats["positions"] == positions and m.indices.size == 0 and m.parts == []
    out = tmp_path / "out.png"
    assert main(["render", str(CORPUS / name), "-o", str(out), "--size", "8x6"]) == 0
    err = capsys.readouterr().err
    assert f"softxenon: warning: {CORPUS / name}: no faces\n" in err
    assert out.is_file()


# ------------------------------------------------------------------ materials, textures

def test_missing_mtl_warns_and_uses_the_default_material():
    m = load_obj(CORPUS / "missing_mtl.obj")
    assert m.warnings[0] == (f"{CORPUS / 'missing_mtl.obj'}:1: material library 'nowhere.mtl' "
                             f"not found in {CORPUS}; using default materials")
    assert m.materials["red"].diffuse == (0.7, 0.7, 0.7) and m.materials["red"].texture is None


def _textured_draw(name):
    cache = ResourceCache()
    draws = prepare(scene_from_obj(CORPUS / name), cache)
    assert len(draws) == 1
    return draws[0], cache.meshes[(CORPUS / name).resolve()]


def test_mtl_texture_missing_renders_white_with_a_warning(tmp_path, capsys):
    draw, mesh = _textured_draw("missing_texture.obj")
    assert draw.texture is WHITE_TEXTURE
    assert draw.material.diffuse == (1.0, 0.5, 0.25)  # the rest of the material still holds
    missing = [w for w in mesh.warnings if "no_such_texture.png" in w]
    assert len(missing) == 1 and "not found" in missing[0]  # said once, by the loader
    out = tmp_path / "out.png"
    assert main(["render", str(CORPUS / "missing_texture.obj"), "-o", str(out), "--size", "8x6"]) == 0
    assert "softxenon: warning: " in capsys.readouterr().err and out.is_file()


def test_mtl_texture_corrupt_renders_white_with_a_warning():
    draw, mesh = _textured_draw("corrupt_texture.obj")
    assert draw.texture is WHITE_TEXTURE
    with pytest.raises(TextureError) as info:  # what load_texture says about the file
        load_texture(CORPUS / "corrupt_texture.png")
    assert mesh.warnings == [f"{info.value}; material 'textured' is drawn untextured"]


def _scene_with_texture(tmp_path, texture_name):
    (tmp_path / "m.obj").write_text((CORPUS / "missing_texture.obj").read_text().replace(
        "mtllib missing_texture.mtl\n", ""))
    scene = tmp_path / "s.toml"
    scene.write_text(f'[[objects]]\nmesh = "m.obj"\ntexture = "{texture_name}"\n')
    return scene


def test_scene_texture_missing_is_an_error(tmp_path):
    with pytest.raises(SceneError, match=r"s\.toml: \[objects\[0\]\.texture\] file not found: "):
        load_scene(_scene_with_texture(tmp_path, "gone.png"))


def test_scene_texture_corrupt_is_an_error(tmp_path):
    (tmp_path / "bad.png").write_bytes((CORPUS / "corrupt_texture.png").read_bytes())
    scene = load_scene(_scene_with_texture(tmp_path, "bad.png"))
    with pytest.raises(TextureError, match=r"bad\.png: cannot read image: "):
        prepare(scene)


def test_file_names_longer_than_name_max_are_not_found(tmp_path):
    long = "n" * 400
    w = []
    m = parse_obj(f"mtllib {long}.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", path="m.obj",
                  base_dir=tmp_path)
    assert "not found" in m.warnings[0]
    mats = obj_module.parse_mtl(f"newmtl a\nmap_Kd {long}.png\n", path="a.mtl",
                                base_dir=tmp_path, warnings=w)
    assert "not found" in w[0] and mats["a"].texture.name == f"{long}.png"
    with pytest.raises(TextureError, match="cannot read image"):
        load_texture(tmp_path / f"{long}.png")


def test_scene_file_names_longer_than_name_max_are_not_found(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(f'[[objects]]\nmesh = "{"n" * 400}.obj"\n')
    with pytest.raises(SceneError, match=r"\[objects\[0\]\.mesh\] file not found"):
        load_scene(scene)


# ---------------------------------------------------------------------------- big files

def test_huge_file_is_refused_before_reading(tmp_path):
    huge = tmp_path / "huge.obj"
    with open(huge, "wb") as f:  # sparse: 300 MiB long, nothing written, nothing read
        f.truncate(300 * 2**20)
    with pytest.raises(ObjError) as info:
        load_obj(huge)
    assert str(info.value) == (f"{huge}: file is too large (300 MiB; the limit is 256 MiB, "
                               "softxenon.obj.MAX_FILE_BYTES)")


def test_size_limit_is_a_constant_tests_can_lower(tmp_path, monkeypatch):
    path = tmp_path / "m.obj"
    path.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "m.mtl").write_text("newmtl m\nKd 1 1 1\n" + "# padding\n" * 20)
    assert load_obj(path).stats["triangles"] == 1
    monkeypatch.setattr(obj_module, "MAX_FILE_BYTES", path.stat().st_size)
    with pytest.raises(ObjError, match=r"m\.mtl: file is too large"):
        load_obj(path)  # the OBJ is just within the limit, its MTL is over it
    monkeypatch.setattr(obj_module, "MAX_FILE_BYTES", path.stat().st_size - 1)
    with pytest.raises(ObjError, match=r"m\.obj: file is too large"):
        load_obj(path)


def test_cli_refuses_a_huge_file_in_one_line(tmp_path, capsys):
    huge = tmp_path / "huge.obj"
    with open(huge, "wb") as f:
        f.truncate(300 * 2**20)
    assert main(["render", str(huge), "-o", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "file is too large" in err
    assert not (tmp_path / "o.png").exists()
