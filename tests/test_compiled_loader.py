"""The compiled loader against the code it replaced.

* The two record paths (softxenon/objscan.py compiled, softxenon/objtext.py in Python)
  give the same mesh, bit for bit, or the same error, over every model in the
  repository, the broken-file corpus and fuzzed files.
* The compiled back-end (triangulate, normals, corners, indexer) gives the numpy
  back-end's mesh (tests/numpy_loader.py, the code before it was compiled), bit for bit
  but for the sign and payload of NaNs made by arithmetic on non-finite input.
* The number parser is float()'s, bit for bit, where it claims to be exact.
* A file scanned as two halves (objscan.scan on large files) gives the records of one
  scan, wherever it is split; faces triangulated as two halves give one pass's triangles.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import numpy_loader
from conftest import REPO
from softxenon import obj as obj_module
from softxenon import objscan, objtext
from softxenon import triangulate as triangulate_module
from softxenon.errors import ObjError
from softxenon.indexer import index_vertices
from softxenon.strtod import BAD, FAST, parse_decimal
from softxenon.triangulate import triangulate
from test_fuzz_obj import mutated_bytes, mutated_text

MODEL_FILES = sorted(
    p for folder in ("assets", "tests/data/models", "reference/fixtures", "tests/corpus")
    for p in (REPO / folder).rglob("*.obj"))
# corpus files the scanner hands to the Python path on purpose (the rest it reads itself)
FALLS_BACK = {"continuation_before_crlf.obj", "continuation_in_comment.obj",
              "continuation_onto_blank_line.obj", "msvc_nonfinite.obj", "malformed_exponent.obj",
              "zero_index.obj", "index_out_of_range.obj", "negative_index_before_start.obj",
              "normal_index_without_vn.obj"}


def _outcome(load):
    """A mesh as a dict of comparable values, or the error message."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            m = load()
    except ObjError as exc:
        return str(exc)
    return dict(vertices=m.vertices.view(np.uint32).tobytes(), shape=m.vertices.shape,
                indices=m.indices.tobytes(),
                colors=None if m.colors is None else m.colors.view(np.uint32).tobytes(),
                parts=[(p.name, p.material, p.first, p.count) for p in m.parts],
                materials={k: vars(v) for k, v in m.materials.items()},
                stats=m.stats, warnings=m.warnings)


def python_path(function, *args):
    """``function(*args)`` with the loader skipping the scanner (as when it gives up)."""
    with mock.patch.object(obj_module, "_scan", lambda body, path, tell=None: None):
        return function(*args)


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_both_paths_load_every_model_alike(path):
    compiled = _outcome(lambda: obj_module.load_obj(path))
    assert compiled == _outcome(lambda: python_path(obj_module.load_obj, path))
    if path.name not in ("binary_garbage.obj", "utf16_bom.obj"):  # UTF-8 files only
        scanned = obj_module._scan(memoryview(path.read_bytes()), path) is not None
        assert scanned == (path.name not in FALLS_BACK)


_FUZZ = settings(max_examples=300, deadline=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                        HealthCheck.function_scoped_fixture])


@_FUZZ
@given(mutated_text("obj"))
def test_both_paths_agree_on_fuzzed_text(case):
    seed, text = case
    path = f"fuzz/{seed.name}"
    args = (text, path, seed.parent)
    assert _outcome(lambda: obj_module.parse_obj(*args)) == \
        _outcome(lambda: python_path(obj_module.parse_obj, *args))


@_FUZZ
@given(case=mutated_bytes("obj"))
def test_both_paths_agree_on_fuzzed_bytes(tmp_path_factory, case):
    seed, data = case
    path = tmp_path_factory.mktemp("bytes") / seed.name
    path.write_bytes(data)
    assert _outcome(lambda: obj_module.load_obj(path)) == \
        _outcome(lambda: python_path(obj_module.load_obj, path))


# ------------------------------------------------------------- against the numpy back-end

def _numpy_mesh(text: str):
    """The old loader's (vertices, indices, colours, tri_face, concave, generated) from the
    Python path's records."""
    lines, numbers = objtext.split_lines(text[1:] if text.startswith("\ufeff") else text)
    r = objtext.tokenize(lines)
    src = objtext.Source("x", numbers)
    positions, colors = objtext._parse_positions(r, src)
    texcoords = objtext._parse_texcoords(r, src)
    normals = objtext._parse_normals(r, src)
    faces = objtext._parse_faces(r, src, len(positions), len(texcoords), len(normals))
    with np.errstate(all="ignore"):
        return numpy_loader.mesh_arrays(positions, texcoords, normals, colors, faces)


def _canonical(rows: np.ndarray) -> np.ndarray:
    """Rows' bits with every NaN made the same NaN."""
    bits = rows.astype(np.float32).view(np.uint32).copy()
    bits[np.isnan(rows)] = 0x7FC00000
    return bits


def _same_as_numpy(text: str):
    try:
        mesh = obj_module.parse_obj(text)
    except ObjError:
        return
    vertices, indices, colors, tri_face, concave, generated = _numpy_mesh(text)
    assert mesh.stats["concave_faces"] == concave
    assert mesh.stats["generated_normals"] == generated
    assert mesh.stats["triangles"] == len(tri_face)
    if np.isnan(vertices).any() or np.isnan(mesh.vertices).any():
        # a NaN made by arithmetic may differ in sign, and so deduplicate differently
        assert np.array_equal(_canonical(mesh.vertices[mesh.indices]),
                              _canonical(vertices[indices]))
        return
    assert mesh.vertices.tobytes() == vertices.tobytes()
    assert mesh.indices.tobytes() == indices.tobytes()
    assert (mesh.colors is None) == (colors is None)
    if colors is not None:
        assert mesh.colors.tobytes() == colors.tobytes()


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_compiled_back_end_gives_the_numpy_back_ends_mesh(path):
    data = path.read_bytes()
    try:
        text = obj_module._decode(data, path)
    except ObjError:
        return
    _same_as_numpy(text)


@_FUZZ
@given(mutated_text("obj"))
def test_compiled_back_end_agrees_on_fuzzed_text(case):
    _same_as_numpy(case[1])


def test_the_vertex_table_grows_past_the_positions():
    """More vertices than positions (one position, many uvs): the table outgrows its
    first size, which the positions' count sets."""
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "".join(f"vt {k} 0\n" for k in range(200))
    text += "".join(f"f 1/{k} 2/{k} 3/{k}\n" for k in range(1, 201))
    _same_as_numpy(text)
    assert obj_module.parse_obj(text).stats["unique_vertices"] == 600


def test_index_vertices_grows_its_table_as_np_unique_would_number_it():
    rng = np.random.default_rng(5)
    soup = rng.integers(0, 300, (150_000, 2)).astype(np.float32)  # ~90k distinct rows
    unique, indices = index_vertices(soup)
    expected, expected_indices = numpy_loader.index_vertices(soup)
    assert len(unique) > 1 << 16
    assert unique.tobytes() == expected.tobytes() and indices.tobytes() == expected_indices.tobytes()


# Concave polygons in tilted planes with collinear corners: where the rounding of the
# projection decides which ear is cut.
_SHAPES = [
    [(0, 0), (2, 0), (4, 0), (4, 1), (2, 1), (1, 1), (1, 3), (0, 3), (0, 2), (0, 1)],
    [(0, 0), (3, 0), (3, 1), (2, 1), (2, 2), (1, 2), (1, 1), (0, 1)],
    [(0, 0), (1, 0), (2, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3), (0, 2)],
]


@settings(max_examples=300, deadline=None)
@given(shape=st.sampled_from(_SHAPES), seed=st.integers(0, 2**32 - 1),
       scale=st.sampled_from([1.0, 0.1, 0.3, 7.0]), offset=st.sampled_from([0.0, 1.0, 100.0]))
def test_ear_clipping_cuts_the_same_ears_as_numpy(shape, seed, scale, offset):
    rng = np.random.default_rng(seed)
    rotation, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    flat = np.array(shape, float) * scale
    points = np.c_[flat, np.zeros(len(flat))] @ rotation.T + rng.standard_normal(3) * offset
    n = len(points)
    corner_v = np.arange(n, dtype=np.int32)
    counts = np.array([n], np.int32)
    normal = numpy_loader.newell_normals(points, np.array([0]), np.array([n]))
    faces = {"v": corner_v.astype(np.int64), "counts": counts.astype(np.int64),
             "starts": np.array([0])}
    expected, _, expected_concave = numpy_loader._triangulate(points, faces, normal)
    triangles, _, concave = triangulate(points, corner_v, counts)
    assert concave == expected_concave == 1
    assert triangles.tolist() == expected.tolist()


# ------------------------------------------------------------------ a scan in two halves

def _scanned(data: np.ndarray, middle: int):
    """objscan.scan's records (a dict of comparable values, or None) with the file split
    at byte ``middle`` (0: one scan)."""
    with mock.patch.object(objscan, "_middle", lambda d: middle):
        found = objscan.scan(data)
    if found is None:
        return None
    return {k: (v.dtype.str, v.shape, v.tobytes()) if isinstance(v, np.ndarray) else v
            for k, v in vars(found).items()}


def _same_records_split_anywhere(data: np.ndarray, most: int = 60):
    """Split at up to ``most`` line starts (all of them in a short file): each gives
    the one-scan records."""
    whole = _scanned(data, 0)
    starts = np.flatnonzero(data[:-1] == 10) + 1
    if starts.size > most:
        starts = starts[np.linspace(0, starts.size - 1, most).astype(int)]
    for middle in starts.tolist():
        assert _scanned(data, middle) == whole, f"split at byte {middle}"


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_a_split_scan_reads_every_model_as_one_scan(path):
    _same_records_split_anywhere(np.fromfile(path, np.uint8))


def test_a_split_scan_counts_on_from_the_first_half():
    """Everything the second half reads is counted on from the first: lines, records,
    faces, bytes of other lines, slow numbers' places, colours in one half only, the
    first short face, l and p records; a negative index there (which it cannot resolve)
    makes the first half's scan go on over it; CRLF and CR line ends."""
    head = ("# head\r\nv 0 0 0\nv 1 0 0 0.5\nv 0 1 0\nvt 0 0\nvt 1e400 1\nvn 0 0 1\n"
            "o first\ng a b\nusemtl red\nf 1/1/1 2/2/1 3/1/1\nf 1 2\nl 1 2\n")
    tail = ("v 0 0 1 1 0 0\r\nv 0.30000000000000004 nan 1\nvt 0.5 0.5\nvn 1 0 0\n"
            "o second \u00e9\nf 4/3/2 5/3/2 1/1/1\nf 4 5\np 1\rf -1 -2 -3\n"
            "s off\nmtllib x.mtl\nf 6 4 5\nv 1 1 1\n")
    for text in (head + tail, head + tail.replace("f -1 -2 -3", "f 6 5 4"),
                 head.replace("v 1 0 0 0.5", "v 1 0 0 0.2 0.3 0.4") + tail.replace(" 1 0 0\r", "\r")):
        data = np.frombuffer(bytearray(text.encode()), np.uint8)
        assert _scanned(data, 0) is not None
        starts = np.flatnonzero(data[:-1] == 10) + 1
        for middle in starts.tolist():
            assert _scanned(data, middle) == _scanned(data, 0), (text, middle)


@_FUZZ
@given(mutated_text("obj"), st.floats(0.0, 1.0))
def test_a_split_scan_agrees_on_fuzzed_text(case, where):
    data = np.frombuffer(bytearray(case[1].encode("utf-8", errors="surrogatepass")), np.uint8)
    starts = np.flatnonzero(data[:-1] == 10) + 1
    if starts.size:
        middle = int(starts[int(where * (starts.size - 1))])
        assert _scanned(data, middle) == _scanned(data, 0)


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_triangulating_two_halves_at_once_gives_one_pass_triangles(path, monkeypatch):
    one = _outcome(lambda: obj_module.load_obj(path))
    monkeypatch.setattr(triangulate_module, "SPLIT_FROM", 0)  # every mesh of 2 faces on
    assert _outcome(lambda: obj_module.load_obj(path)) == one


def test_large_files_are_split_in_the_middle_at_a_line_start():
    data = np.frombuffer(bytearray(b"v 0 0 0\r\n" * (objscan.SPLIT_FROM // 9 + 1)), np.uint8)
    middle = objscan._middle(data)
    assert data.size // 2 <= middle < data.size // 2 + 10 and data[middle - 1] == 10
    assert objscan._middle(data[:objscan.SPLIT_FROM - 1]) == 0  # small: one scan
    assert objscan._middle(np.full(objscan.SPLIT_FROM, 32, np.uint8)) == 0  # no line end


# -------------------------------------------------------------------------------- numbers

def _decimal(text: str):
    """(value, FAST / SLOW / BAD) of the whole text as one token."""
    data = np.frombuffer(text.encode(), np.uint8)
    value, how, stop = parse_decimal(data, 0, data.size)
    return (value, how) if stop == data.size else (0.0, BAD)


def _same_bits(a: float, b: float) -> bool:
    return np.float64(a).tobytes() == np.float64(b).tobytes()


@settings(max_examples=2000, deadline=None)
@given(st.floats(allow_nan=False), st.sampled_from(["%r", "%.6f", "%.3e", "%.15g", "%.17g",
                                                    "%.0f", "%.10f", "%g"]))
def test_fast_numbers_are_what_float_gives(x, fmt):
    text = repr(x) if fmt == "%r" else fmt % x
    value, how = _decimal(text)
    assert how != BAD, text
    if how == FAST:
        assert _same_bits(value, float(text)), text


@settings(max_examples=2000, deadline=None)
@given(st.text(alphabet="0123456789.eE+-", min_size=1, max_size=24))
def test_number_grammar_is_floats_on_plain_digits(text):
    """Over digits, dots, exponents and signs the parser takes exactly what float()
    takes, and where it says exact, it is."""
    try:
        expected = float(text)
    except ValueError:
        expected = None
    value, how = _decimal(text)
    assert (how == BAD) == (expected is None), text
    if how == FAST:
        assert _same_bits(value, expected), text


@pytest.mark.parametrize("text", ["nan", "-NaN", "inf", "+Infinity", "1e400", "1e-400",
                                  "0.30000000000000004", "9007199254740993", "1e23"])
def test_numbers_outside_the_fast_path_are_left_to_the_exact_parser(text):
    assert _decimal(text)[1] not in (FAST, BAD)


@settings(max_examples=1000, deadline=None)
@given(st.lists(st.text(alphabet="0123456789+-/", min_size=1, max_size=12), min_size=1,
                max_size=5))
@example(["664251164737"] * 3)  # past int32: was wrapped into a valid-looking index
def test_face_corners_read_as_the_python_path_reads_them(corners):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\nf " + " ".join(corners) + "\n"
    assert _outcome(lambda: obj_module.parse_obj(text)) == \
        _outcome(lambda: python_path(obj_module.parse_obj, text))


def test_slow_numbers_land_where_they_belong():
    m = obj_module.parse_obj("v 0.30000000000000004 1e23 nan 7\nv 1 2 3 0.1234567890123456789 "
                             "1e400 0\nv 0 1 0\nvt 1e-400 0.5\nvn 0 0 1e30\nf 1/1/1 2/1/1 3/1/1\n")
    assert m.stats["nonfinite"] == {"positions": 1, "texcoords": 0, "normals": 0}
    positions = m.vertices[m.indices][:, :3].astype(np.float64)
    assert positions[0, 0] == np.float32(0.30000000000000004) and positions[0, 1] == np.float32(1e23)
    assert math.isnan(positions[0, 2])
    assert np.isinf(m.colors[m.indices][1, 1])
    assert m.vertices[0, 3] == 0.0 and m.vertices[0, 4] == 0.5


def test_scanner_reads_names_records_and_non_ascii_lines():
    text = ("# Créé par Blender\nmtllib none.mtl\no cube \u00e9\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
            "usemtl red\ns 1\nl 1 2\np 3\nvp 0.5\nf 1 2 3\ng rest\nf 3 2 1\n")
    path = Path("x.obj")
    assert obj_module._scan(memoryview(text.encode()), path) is not None
    m = obj_module.parse_obj(text, path)
    assert [(p.name, p.material) for p in m.parts] == [("cube \u00e9", "red"), ("rest", "red")]
    assert m.stats["lines"] == 1 and m.stats["points"] == 1 and m.stats["unknown_records"] == 1


@pytest.mark.parametrize("line", ["\u3000v 0 0 1", "v 0 0 1\u00a0", "f\u00a01 2 3"])
def test_records_behind_unicode_spaces_go_to_the_python_path(line):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + line + "\nf 1 2 3\n"
    assert obj_module._scan(memoryview(text.encode()), Path("x.obj")) is None
    obj_module.parse_obj(text)  # loads (or raises ObjError) as the Python path does
