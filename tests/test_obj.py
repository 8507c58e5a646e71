"""The OBJ loader (softxenon.obj): one small OBJ per rule, hand-computed expectations."""

import math

import numpy as np
import pytest

from softxenon.errors import ObjError
from softxenon.obj import Mesh, load_obj, parse_obj


def tris(mesh: Mesh) -> np.ndarray:
    """(T, 3, 8) triangle corners: x y z, u v, nx ny nz."""
    return mesh.vertices[mesh.indices].reshape(-1, 3, 8)


def positions(mesh: Mesh) -> list:
    return tris(mesh)[:, :, :3].tolist()


def area(tri_xyz: np.ndarray) -> float:
    a, b, c = np.asarray(tri_xyz, float)
    return 0.5 * float(np.linalg.norm(np.cross(b - a, c - a)))


QUAD = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"


# ----------------------------------------------------------------------- basic records

def test_single_triangle_layout_and_types():
    m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5 0.25\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n")
    assert m.vertices.dtype == np.float32 and m.vertices.shape == (3, 8)
    assert m.indices.dtype == np.uint32 and m.indices.tolist() == [0, 1, 2]
    assert m.vertices[1].tolist() == [1, 0, 0, 0.5, 0.25, 0, 0, 1]
    assert m.colors is None
    assert m.stats["positions"] == 3 and m.stats["texcoords"] == 1 and m.stats["normals"] == 1
    assert m.warnings == []


def test_v_with_w_ignores_w():
    m = parse_obj("v 1 2 3 0.5\nv 4 5 6 1\nv 7 8 10 2\nf 1 2 3\n")
    assert positions(m) == [[[1, 2, 3], [4, 5, 6], [7, 8, 10]]]


def test_v_with_rgb_keeps_vertex_colours():
    m = parse_obj("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0\nf 1 2 3\n")
    assert m.colors is not None and m.colors.dtype == np.float32
    colours = m.colors[m.indices].tolist()
    assert colours == [[1, 0, 0], [0, 1, 0], [1, 1, 1]]  # no colour given: white
    assert m.stats["colors"] == 2


def test_same_vertex_with_different_colours_stays_two_vertices():
    text = "v 0 0 0 1 0 0\nv 1 0 0 0 0 0\nv 0 1 0 0 0 0\nv 0 0 0 0 0 1\nf 1 2 3\nf 4 2 3\n"
    m = parse_obj(text)
    assert len(m.vertices) == 4  # corners 1 and 4 share x y z, uv and normal, not colour


def test_vt_extra_w_ignored_and_missing_v_is_zero():
    m = parse_obj(QUAD + "vt 0.25 0.75 0.5\nvt 0.5\nf 1/1 2/2 3/1\n")
    assert tris(m)[0, :, 3:5].tolist() == [[0.25, 0.75], [0.5, 0.0], [0.25, 0.75]]


def test_missing_uv_is_zero():
    m = parse_obj(QUAD + "f 1 2 3\n")
    assert np.all(tris(m)[:, :, 3:5] == 0)


@pytest.mark.parametrize("face", ["f 1 2 3", "f 1/1 2/2 3/3", "f 1//1 2//1 3//1",
                                  "f 1/1/1 2/2/1 3/3/1"])
def test_the_four_face_forms(face):
    m = parse_obj(QUAD + "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n" + face + "\n")
    t = tris(m)[0]
    assert t[:, :3].tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0]]
    expected_uv = [[0, 0], [1, 0], [1, 1]] if "/" in face and "//" not in face else [[0, 0]] * 3
    assert t[:, 3:5].tolist() == expected_uv
    assert t[:, 5:].tolist() == [[0, 0, 1]] * 3  # given, or generated: the face is in z = 0


def test_mixed_forms_within_one_group():
    text = QUAD + "vt 0.5 0.5\nvn 0 0 1\nf 1 2/1 3//1\nf 1/1/1 3 4/1\n"
    m = parse_obj(text)
    t = tris(m)
    assert t[0, :, 3:5].tolist() == [[0, 0], [0.5, 0.5], [0, 0]]
    assert t[1, :, 3:5].tolist() == [[0.5, 0.5], [0, 0], [0.5, 0.5]]
    assert m.stats["triangles"] == 2


def test_negative_indices_count_back_from_the_latest_record():
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n"
            "v 5 0 0\nv 6 0 0\nv 5 1 0\nf -3 -2 -1\nf 1 -2 -1\n")
    assert positions(parse_obj(text)) == [
        [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
        [[5, 0, 0], [6, 0, 0], [5, 1, 0]],
        [[0, 0, 0], [6, 0, 0], [5, 1, 0]],
    ]


def test_negative_texcoord_and_normal_indices():
    text = QUAD + "vt 0 0\nvt 1 1\nvn 0 0 1\nvn 1 0 0\nf 1/-1/-2 2/-2/-2 3/-1/-1\n"
    t = tris(parse_obj(text))[0]
    assert t[:, 3:5].tolist() == [[1, 1], [0, 0], [1, 1]]
    assert t[:, 5:].tolist() == [[0, 0, 1], [0, 0, 1], [1, 0, 0]]


# ----------------------------------------------------------------------- triangulation

def test_quad_is_fanned_from_its_first_corner_keeping_the_winding():
    m = parse_obj(QUAD + "f 1 2 3 4\n")
    assert positions(m) == [[[0, 0, 0], [1, 0, 0], [1, 1, 0]],
                            [[0, 0, 0], [1, 1, 0], [0, 1, 0]]]
    assert m.stats["faces_by_arity"] == {4: 1} and m.stats["triangles"] == 2


def test_convex_hexagon_gives_four_triangles_with_the_same_area():
    angles = [2 * math.pi * k / 6 for k in range(6)]
    text = "".join(f"v {math.cos(a)} {math.sin(a)} 0\n" for a in angles) + "f 1 2 3 4 5 6\n"
    m = parse_obj(text)
    assert m.stats["triangles"] == 4
    assert sum(area(t) for t in tris(m)[:, :, :3]) == pytest.approx(3 * math.sqrt(3) / 2, 1e-6)


# An arrow pointing up, its notch at (0, 1): a fan from corner 1 would cover the notch.
ARROW = [(0, 1), (1, 0), (0, 3), (-1, 0)]  # counter-clockwise; (0, 1) is the reflex corner


def _check_ear_clipped(m, notch_outside_point, polygon_area, normal):
    t = tris(m)[:, :, :3].astype(float)
    assert len(t) == 2
    assert sum(area(x) for x in t) == pytest.approx(polygon_area, 1e-6)
    for a, b, c in t:
        # winding kept: every triangle faces the same way as the polygon
        assert np.dot(np.cross(b - a, c - a), normal) > 0
        # and none covers the point just below the notch (outside the arrow)
        p = np.asarray(notch_outside_point, float)
        bary = np.linalg.lstsq(np.stack([b - a, c - a], 1), p - a, rcond=None)[0]
        assert not (bary.min() > 0 and bary.sum() < 1)


def test_concave_polygon_is_ear_clipped_and_does_not_cover_its_notch():
    text = "".join(f"v {x} {y} 0\n" for x, y in ARROW) + "f 1 2 3 4\n"
    m = parse_obj(text)
    assert m.stats["concave_faces"] == 1
    _check_ear_clipped(m, (0, 0.5, 0), polygon_area=2.0, normal=(0, 0, 1))


def test_concave_polygon_in_a_tilted_plane_with_the_notch_first():
    # The same arrow, rotated into a tilted plane and listed starting at the notch.
    rot = np.array([[1, 0, 0], [0, math.cos(1.0), -math.sin(1.0)], [0, math.sin(1.0), math.cos(1.0)]])
    pts = [rot @ np.array([x, y, 0.0]) for x, y in ARROW]
    text = "".join("v %.9f %.9f %.9f\n" % tuple(p) for p in pts) + "f 1 2 3 4\n"
    m = parse_obj(text)
    _check_ear_clipped(m, rot @ np.array([0, 0.5, 0]), 2.0, rot @ np.array([0, 0, 1.0]))


def test_clockwise_concave_polygon_keeps_its_clockwise_winding():
    text = "".join(f"v {x} {y} 0\n" for x, y in reversed(ARROW)) + "f 1 2 3 4\n"
    _check_ear_clipped(parse_obj(text), (0, 0.5, 0), 2.0, normal=(0, 0, -1))


def test_short_faces_are_skipped_counted_and_warned():
    m = parse_obj(QUAD + "f 1 2\nf 1\nf\nf 1 2 3\n")
    assert m.stats["skipped_faces"] == 3 and m.stats["triangles"] == 1
    assert m.warnings == ["<string>:5: skipped 3 face(s) with fewer than 3 vertices"]


# ----------------------------------------------------------------------------- normals

def test_smooth_normals_are_area_weighted_per_position():
    # Triangle A (area 2) faces +z, triangle B (area 1/2) faces +x; both use position 1.
    text = ("v 0 0 0\nv 2 0 0\nv 0 2 0\nv 0 1 0\nv 0 0 1\n"
            "f 1 2 3\nf 1 4 5\n")
    m = parse_obj(text)
    t = tris(m)
    expected = np.array([1, 0, 4]) / math.sqrt(17)
    assert t[0, 0, 5:] == pytest.approx(expected, abs=1e-6)
    assert t[1, 0, 5:] == pytest.approx(expected, abs=1e-6)
    assert t[0, 1, 5:].tolist() == [0, 0, 1]  # position 2 is only in A
    assert t[1, 1, 5:].tolist() == [1, 0, 0]
    assert m.stats["generated_normals"] == 6


def test_generated_normals_of_a_quad_equal_those_of_its_triangles():
    quad = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\nf 1 2 3 4\n")
    split = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    assert np.array_equal(quad.vertices, split.vertices)


def test_given_normals_are_normalised_and_zero_ones_take_the_face_normal():
    text = QUAD + "vn 0 0 2\nvn 0 0 0\nvn 3 0 4\nf 1//1 2//2 4//3\n"
    t = tris(parse_obj(text))[0]
    assert t[0, 5:].tolist() == [0, 0, 1]
    assert t[1, 5:].tolist() == [0, 0, 1]  # zero normal -> the face's normal
    assert t[2, 5:] == pytest.approx([0.6, 0, 0.8], abs=1e-7)


def test_normal_falls_back_to_face_normal_where_smooth_normals_cancel():
    # Two faces with the same positions and opposite windings: the sum is zero.
    m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n")
    t = tris(m)
    assert t[0, :, 5:].tolist() == [[0, 0, 1]] * 3
    assert t[1, :, 5:].tolist() == [[0, 0, -1]] * 3


# ---------------------------------------------------------------- names and materials

def test_o_and_g_names_and_usemtl_make_parts_that_cover_the_indices():
    text = (QUAD + "f 1 2 3\no first\nusemtl red\nf 1 2 3\nf 1 3 4\n"
            "g second part\nf 1 2 3\nusemtl blue\nf 1 2 3\nusemtl blue\nf 2 3 4\n")
    m = parse_obj(text)
    got = [(p.name, p.material, p.first, p.count) for p in m.parts]
    assert got == [("", None, 0, 3), ("first", "red", 3, 6), ("second part", "red", 9, 3),
                   ("second part", "blue", 12, 6)]
    assert m.stats["objects"] == 1 and m.stats["groups"] == 1 and m.stats["usemtl"] == 3


def test_empty_objects_count_but_make_no_part():
    m = parse_obj(QUAD + "o empty\no full\nf 1 2 3\n")
    assert [p.name for p in m.parts] == ["full"]
    assert m.stats["objects"] == 2


# ------------------------------------------------------------- skipped and odd records

def test_s_is_ignored_l_and_p_are_counted():
    m = parse_obj(QUAD + "s 1\ns off\nl 1 2 3\nl 1 2\np 1\nf 1 2 3\n")
    assert m.stats["lines"] == 2 and m.stats["points"] == 1 and m.stats["triangles"] == 1
    assert m.warnings == []


def test_unknown_records_are_counted_with_one_warning_per_keyword():
    m = parse_obj(QUAD + "vp 0.5\ncstype bezier\nvp 0.2\nf 1 2 3\n")
    assert m.stats["unknown_records"] == 3
    assert m.stats["unknown_keywords"] == {"vp": 2, "cstype": 1}
    assert m.warnings == ["<string>:5: skipped 2 unknown 'vp' record(s)",
                          "<string>:6: skipped 1 unknown 'cstype' record(s)"]


def test_comments_blank_and_whitespace_only_lines():
    text = ("# header\n   # indented comment\n\n \t \nv 0 0 0 # trailing\n"
            "v 1 0 0\nv 0 1 0#not\n")
    with pytest.raises(ObjError, match=r"<string>:7: malformed number '0#not'"):
        parse_obj(text + "f 1 2 3\n")  # '#' glued to a number is not a comment
    m = parse_obj(text.replace("0#not", "0 #now") + "f 1 2 3 # a face\n")
    assert positions(m) == [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]


def test_crlf_and_lone_cr_line_endings():
    m = parse_obj("v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\rf 1 2 3\r\n")
    assert m.stats["triangles"] == 1


def test_backslash_continuation():
    text = "v 0 0 \\\n0\nv 1 \\\r\n0 0\nv 0 1 0\nf 1 \\\n 2 3\n"
    m = parse_obj(text)
    assert positions(m) == [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]


def test_continuation_inside_a_comment_continues_the_comment():
    m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\n# comment \\\nf 1 2 3\nf 1 2 3\n")
    assert m.stats["triangles"] == 1  # the first f was part of the comment


def test_continuation_onto_a_blank_line_ends_the_record_and_keeps_line_numbers():
    text = "v 0 0 0 \\\n\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n"
    m_text = text.replace("f 1 2 9\n", "")
    assert parse_obj(m_text).stats["positions"] == 3
    with pytest.raises(ObjError, match=r"^<string>:6: "):
        parse_obj(text)  # line numbers still count physical lines


def test_error_line_number_is_where_a_continued_record_starts():
    with pytest.raises(ObjError, match=r"^<string>:2: malformed number 'x'"):
        parse_obj("v 0 0 0\nv 1 \\\n 0 \\\n x\n")


def test_backslash_on_the_last_line_is_dropped():
    assert parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 \\").stats["triangles"] == 1


@pytest.mark.parametrize("encoding,bom", [("utf-8", b""), ("utf-8", b"\xef\xbb\xbf"),
                                          ("utf-16-le", b"\xff\xfe"), ("utf-16-be", b"\xfe\xff")])
def test_encodings(tmp_path, encoding, bom):
    path = tmp_path / "m.obj"
    path.write_bytes(bom + ("o caf\u00e9\n" + QUAD + "f 1 2 3\n").encode(encoding))
    m = load_obj(path)
    assert m.parts[0].name == "caf\u00e9" and m.stats["positions"] == 4


def test_bom_in_a_string():
    assert parse_obj("\ufeff" + QUAD + "f 1 2 3\n").stats["positions"] == 4


# ------------------------------------------------------------------------- non-finite

def test_non_finite_numbers_load_and_are_reported():
    text = ("v nan 0 0\nv inf 0 0\nv 1.#IND 0 0\nv -1.#INF00 0 0\nv -1.#IND00 1 0\n"
            "v 1.#QNAN 0 0\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 1.#INF 0\n"
            "f 7 8 9\nf 1 2 3\nf 4/1 5/1 6/1\n")
    m = parse_obj(text)
    p = tris(m)[:, :, 0]
    assert p[0].tolist() == [0, 1, 0]
    assert np.isnan(p[1, 0]) and p[1, 1] == np.inf and np.isnan(p[1, 2])
    assert p[2, 0] == -np.inf and np.isnan(p[2, 1]) and np.isnan(p[2, 2])
    assert tris(m)[2, 0, 3] == np.inf
    assert m.stats["nonfinite"] == {"positions": 6, "texcoords": 1, "normals": 0}
    assert m.stats["nonfinite_values"] == 7
    assert "<string>:1: 6 non-finite value(s) in positions (first here)" in m.warnings
    assert "<string>:10: 1 non-finite value(s) in texcoords (first here)" in m.warnings


# ----------------------------------------------------------------------------- errors

@pytest.mark.parametrize("face,reason", [
    ("f 1 2 0", "vertex index 0 in '0' (OBJ indices start at 1)"),
    ("f 1 2 5", "vertex index 5 in '5' is out of range (4 vertices in the file)"),
    ("f 1 2 -5", "vertex index -5 in '-5' is out of range (4 vertices in the file, "
                 "4 before this face)"),
    ("f 1/0 2 3", "texture coordinate index 0 in '1/0' (OBJ indices start at 1)"),
    ("f 1//3 2//1 3//1", "normal index 3 in '1//3' is out of range (0 normals in the file)"),
    ("f 1/x 2 3", "malformed index 'x' in face vertex '1/x'"),
    ("f 1.0 2 3", "malformed index '1.0' in face vertex '1.0'"),
    ("f 1/1/1/1 2 3", "malformed face vertex '1/1/1/1' (expected v, v/vt, v//vn or v/vt/vn)"),
    ("f /1 2 3", "malformed face vertex '/1' (no vertex index)"),
    ("f 1/1/1 2/1/1 3/1/x", "malformed index 'x' in face vertex '3/1/x'"),
])
def test_bad_indices_raise_with_path_and_line(face, reason):
    text = QUAD + "vt 0 0\nf 1 2 3\n" + face + "\nf 1 2 3\n"  # the bad face is line 7
    with pytest.raises(ObjError) as info:
        parse_obj(text, path="m.obj")
    assert str(info.value) == f"m.obj:7: {reason}"


def test_texcoord_index_out_of_range_message():
    with pytest.raises(ObjError) as info:
        parse_obj(QUAD + "vt 0 0\nf 1/2 2/1 3/1\n", path="m.obj")
    assert str(info.value) == ("m.obj:6: texture coordinate index 2 in '1/2' is out of range "
                               "(1 texture coordinate in the file)")
    assert info.value.line == 6 and info.value.path == "m.obj"


def test_forward_references_are_allowed():
    m = parse_obj("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n")
    assert m.stats["triangles"] == 1


@pytest.mark.parametrize("record,line,reason", [
    ("v 3.1+e2 0 0", 1, "malformed number '3.1+e2'"),
    ("v 1_0 0 0", 1, "malformed number '1_0'"),
    ("v 0x10 0 0", 1, "malformed number '0x10'"),
    ("v 1 2", 1, "a vertex needs x y z, x y z w, or x y z r g b (got 2)"),
    ("vn 1 2", 1, "a normal needs x y z (got 2)"),
    ("vt 1 2 3 4", 1, "a texture coordinate needs u [v [w]] (got 4)"),
])
def test_malformed_records_raise(record, line, reason):
    with pytest.raises(ObjError) as info:
        parse_obj(record + "\n" + QUAD, path="m.obj")
    assert str(info.value) == f"m.obj:{line}: {reason}"


def test_unreadable_files(tmp_path):
    with pytest.raises(ObjError, match=r"missing\.obj: no such file$"):
        load_obj(tmp_path / "missing.obj")
    with pytest.raises(ObjError, match="is a directory"):
        load_obj(tmp_path)
    bad = tmp_path / "bad.obj"
    bad.write_bytes(b"v 0 0 0\nv 1 0 0\no caf\xe9\n")  # Latin-1, not UTF-8
    with pytest.raises(ObjError) as info:
        load_obj(bad)
    assert str(info.value) == f"{bad}:3: not UTF-8 text (byte 21)"


def test_negative_zero_is_kept_and_indexes_as_its_own_vertex():
    # Decision (docs/loader.md): vertices compare by bits, as the seed's memcmp does.
    m = parse_obj("v 0 0 0\nv -0 0 0\nv 1 0 0\nv 0 1 0\nf 1 3 4\nf 2 3 4\n")
    assert len(m.vertices) == 4
    assert np.signbit(tris(m)[1, 0, 0])


def test_empty_file_gives_an_empty_mesh_with_a_warning():
    m = parse_obj("# nothing\n", path="e.obj")
    assert m.vertices.shape == (0, 8) and m.indices.shape == (0,) and m.parts == []
    assert m.warnings == ["e.obj: no faces"]


def test_stats_keys():
    s = parse_obj(QUAD + "f 1 2 3 4\n").stats
    for key in ("positions", "texcoords", "normals", "triangles", "unique_vertices",
                "objects", "materials", "colors", "faces_by_arity", "skipped_faces",
                "lines", "points", "unknown_records", "groups", "nonfinite_values"):
        assert key in s
    assert s["unique_vertices"] == 4 and s["triangles"] == 2


def sphere_obj(stacks: int, slices: int) -> str:
    """A UV sphere as OBJ text: a (stacks+1) x (slices+1) grid of v/vt/vn, two triangles
    per grid cell (the pole rows give degenerate ones), `f a/a/a b/b/b c/c/c`."""
    theta = np.repeat(np.linspace(0, np.pi, stacks + 1), slices + 1)
    phi = np.tile(np.linspace(0, 2 * np.pi, slices + 1), stacks + 1)
    xyz = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta), np.sin(theta) * np.sin(phi)], 1)
    uv = np.stack([phi / (2 * np.pi), 1 - theta / np.pi], 1)
    i, j = np.meshgrid(np.arange(stacks), np.arange(slices), indexing="ij")
    a = (i * (slices + 1) + j + 1).ravel()
    b, c, d = a + slices + 1, a + slices + 2, a + 1
    faces = np.stack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)], 1).reshape(-1, 3)
    out = ["v %.6f %.6f %.6f" % tuple(p) for p in xyz]
    out += ["vt %.6f %.6f" % tuple(t) for t in uv]
    out += ["vn %.6f %.6f %.6f" % tuple(p) for p in xyz]
    out += ["f %d/%d/%d %d/%d/%d %d/%d/%d" % (x, x, x, y, y, y, z, z, z) for x, y, z in faces]
    return "\n".join(out) + "\n"


def test_70k_triangle_sphere_loads(tmp_path):
    # the speed itself is measured, not asserted (machines are noisy): docs/loader.md
    path = tmp_path / "sphere.obj"
    path.write_text(sphere_obj(150, 234))
    m = load_obj(path)
    assert m.stats["triangles"] == 2 * 150 * 234 == 70200
    # every grid point is its own v/vt/vn triple and differs from the others in uv
    assert m.stats["unique_vertices"] == 151 * 235
