"""`softxenon info MODEL.obj [--json]` through the real CLI dispatcher."""

import json

from softxenon.cli import main

OBJ = """mtllib m.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0 0.5 0.5 0.5
vt 0 0
vn 0 0 1
o first
usemtl red
f 1/1/1 2/1/1 3/1/1 4/1/1
g second
f 1 2 3
f 1 2
l 1 2
p 1
p 2
vp 0.5
"""


def _write(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 0 0\nmap_Kd red.png\n")
    (tmp_path / "red.png").write_bytes(b"")
    path = tmp_path / "m.obj"
    path.write_text(OBJ)
    return path


def test_info_json(tmp_path, capsys):
    path = _write(tmp_path)
    assert main(["info", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["positions"] == 4 and out["texcoords"] == 1 and out["normals"] == 1
    assert out["colors"] == 1
    assert out["faces_by_arity"] == {"3": 1, "4": 1}
    assert out["triangles"] == 3
    # quad corners 1..4 with vn 1; triangle corners 1..3 with generated normals (also
    # +z, and uv 0 0: the same values) -> the 4 quad vertices only.
    assert out["unique_vertices"] == 4
    assert out["objects"] == 1 and out["groups"] == 1
    assert out["materials"] == 1 and out["textures"] == {"red": str(tmp_path / "red.png")}
    assert out["skipped_faces"] == 1 and out["lines"] == 1 and out["points"] == 2
    assert out["unknown_records"] == 1
    assert out["nonfinite_values"] == 0
    assert [p["name"] for p in out["parts"]] == ["first", "second"]
    assert out["parts"][1] == {"name": "second", "material": "red", "triangles": 1}
    assert len(out["warnings"]) == 2  # the short face and the unknown 'vp'


def test_info_text(tmp_path, capsys):
    path = _write(tmp_path)
    assert main(["info", str(path)]) == 0
    captured = capsys.readouterr()
    assert "  triangles        3\n" in captured.out
    assert "  unique vertices  4\n" in captured.out
    assert "    red: " + str(tmp_path / "red.png") in captured.out
    assert captured.err.count("warning: ") == 2


def test_broken_obj_exits_2_with_one_stderr_line(tmp_path, capsys):
    path = tmp_path / "broken.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    assert main(["info", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (f"softxenon: error: {path}:4: vertex index 7 in '7' is out of "
                            "range (3 vertices in the file)\n")


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope.obj")]) == 2
    assert capsys.readouterr().err == f"softxenon: error: {tmp_path / 'nope.obj'}: no such file\n"
