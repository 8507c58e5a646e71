"""MTL files (softxenon.obj.load_mtl and the OBJ side: mtllib / usemtl)."""

from pathlib import Path

import pytest

from softxenon.errors import ObjError
from softxenon.obj import Material, load_mtl, load_obj

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_defaults():
    m = Material("x")
    assert (m.ambient, m.diffuse, m.specular, m.shininess, m.texture) == (
        (0.1, 0.1, 0.1), (0.7, 0.7, 0.7), (0.5, 0.5, 0.5), 32.0, None)


def test_all_keys(tmp_path):
    path = write(tmp_path / "a.mtl", "newmtl shiny\nKa 0.1 0.2 0.3\nKd 0.4 0.5 0.6\n"
                                     "Ks 0.7 0.8 0.9\nNs 96\nd 0.5\nillum 2\nmap_Kd wood.png\n")
    mats = load_mtl(path)
    assert list(mats) == ["shiny"]
    m = mats["shiny"]
    assert m.ambient == (0.1, 0.2, 0.3) and m.diffuse == (0.4, 0.5, 0.6)
    assert m.specular == (0.7, 0.8, 0.9) and m.shininess == 96.0
    assert m.texture == tmp_path / "wood.png"


def test_omitted_keys_keep_the_defaults(tmp_path):
    mats = load_mtl(write(tmp_path / "a.mtl", "newmtl a\nKd 1 0 0\nnewmtl b\nNs 8\n"))
    assert mats["a"].diffuse == (1, 0, 0) and mats["a"].ambient == (0.1, 0.1, 0.1)
    assert mats["a"].specular == (0.5, 0.5, 0.5) and mats["a"].shininess == 32.0
    assert mats["b"].diffuse == (0.7, 0.7, 0.7) and mats["b"].shininess == 8.0


def test_single_value_colour_is_grey(tmp_path):
    mats = load_mtl(write(tmp_path / "a.mtl", "newmtl a\nKd 0.25\n"))
    assert mats["a"].diffuse == (0.25, 0.25, 0.25)


def test_map_kd_options_backslashes_and_spaces(tmp_path):
    text = ("newmtl a\nmap_Kd -s 1 1 1 -o 0.5 -bm 0.2 textures\\my wood.png\n"
            "newmtl b\nmap_Kd -clamp on  sub dir/tex.tga  \n")
    mats = load_mtl(write(tmp_path / "m" / "a.mtl", text))
    assert mats["a"].texture == tmp_path / "m" / "textures" / "my wood.png"
    assert mats["b"].texture == tmp_path / "m" / "sub dir" / "tex.tga"


def test_texture_path_is_relative_to_the_mtl_not_the_obj(tmp_path):
    write(tmp_path / "materials" / "m.mtl", "newmtl a\nmap_Kd tex.png\n")
    (tmp_path / "materials" / "tex.png").write_bytes(b"")
    obj = write(tmp_path / "model.obj", "mtllib materials/m.mtl\n" + TRI + "usemtl a\nf 1 2 3\n")
    mesh = load_obj(obj)
    assert mesh.materials["a"].texture == tmp_path / "materials" / "tex.png"
    assert mesh.parts[0].material == "a"
    assert mesh.warnings == []
    assert mesh.stats["textures"] == {"a": str(tmp_path / "materials" / "tex.png")}


def test_missing_texture_file_is_a_warning(tmp_path):
    warnings = []
    from softxenon.obj import parse_mtl
    mats = parse_mtl("newmtl a\nmap_Kd nope.png\n", path=tmp_path / "x.mtl", warnings=warnings)
    assert mats["a"].texture == tmp_path / "nope.png"
    assert warnings == [f"{tmp_path / 'x.mtl'}:2: texture 'nope.png' not found "
                        f"(looked for {tmp_path / 'nope.png'})"]


def test_missing_mtl_is_a_warning_and_materials_get_defaults(tmp_path):
    obj = write(tmp_path / "m.obj", "mtllib gone.mtl\n" + TRI + "usemtl red\nf 1 2 3\n")
    mesh = load_obj(obj)
    assert mesh.warnings == [
        f"{obj}:1: material library 'gone.mtl' not found in {tmp_path}; using default materials",
        f"{obj}:5: material 'red' is not defined; using the default material",
    ]
    assert mesh.materials == {"red": Material("red")}


def test_used_but_undefined_material_warns_once_per_use_and_defaults(tmp_path):
    write(tmp_path / "m.mtl", "newmtl red\nKd 1 0 0\n")
    obj = write(tmp_path / "m.obj", "mtllib m.mtl\n" + TRI + "usemtl red\nf 1 2 3\n"
                "usemtl blue\nf 1 2 3\n")
    mesh = load_obj(obj)
    assert mesh.materials["red"].diffuse == (1, 0, 0)
    assert mesh.materials["blue"] == Material("blue")
    assert mesh.warnings == [f"{obj}:7: material 'blue' is not defined; using the default material"]
    assert [p.material for p in mesh.parts] == ["red", "blue"]


def test_mtllib_with_several_files_and_with_a_space_in_the_name(tmp_path):
    write(tmp_path / "a.mtl", "newmtl a\n")
    write(tmp_path / "b.mtl", "newmtl b\n")
    write(tmp_path / "my mats.mtl", "newmtl c\n")
    obj = write(tmp_path / "m.obj", "mtllib a.mtl b.mtl\nmtllib my mats.mtl\n" + TRI + "f 1 2 3\n")
    mesh = load_obj(obj)
    assert sorted(mesh.materials) == ["a", "b", "c"] and mesh.warnings == []
    assert mesh.stats["materials"] == 3


def test_malformed_mtl_number_raises(tmp_path):
    path = write(tmp_path / "a.mtl", "newmtl a\nKd 1 0 3.1+e2\n")
    with pytest.raises(ObjError) as info:
        load_mtl(path)
    assert str(info.value) == f"{path}:2: malformed number '3.1+e2'"


def test_key_before_newmtl_raises(tmp_path):
    path = write(tmp_path / "a.mtl", "# c\nKd 1 0 0\n")
    with pytest.raises(ObjError, match=r"a\.mtl:2: Kd before any newmtl"):
        load_mtl(path)


def test_mtl_comments_crlf_and_bom(tmp_path):
    path = tmp_path / "a.mtl"
    path.write_bytes(b"\xef\xbb\xbf# comment\r\nnewmtl a # trailing\r\n  Kd 0 1 0 # green\r\n")
    assert load_mtl(path)["a"].diffuse == (0, 1, 0)
