"""Fuzzing the OBJ and MTL parsers with hypothesis: real files, mutated.

The seeds are the bundled assets (assets/**/*.obj|mtl) and the real-world models in
tests/data/models/.  Mutations: byte flips and inserted bytes, line deletions,
duplications and swaps, token swaps, tokens replaced by hostile ones (huge, negative and
zero indices, nan/inf/MSVC spellings, malformed numbers, stray slashes and keywords),
inserted garbage lines, truncation, odd line endings and backslash continuations,
re-encoding as UTF-16.

The property: a mutated file either loads as an internally consistent mesh, or raises
:class:`ObjError` whose message is ``path:line: reason`` with a real line of a real file.
Nothing else may escape, numpy warnings included (the CLI would print them).

Run length (docs/robustness.md): a few thousand examples in all by default, well under a
minute; ``SOFTXENON_FUZZ=long`` runs 100x as many; ``SOFTXENON_FUZZ=N`` runs N per test.
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import MODELS, REPO
from softxenon.errors import ObjError
from softxenon.obj import Material, Mesh, load_obj, parse_mtl, parse_obj

# --------------------------------------------------------------------------- run length


def _fuzz_settings(ci_examples: int) -> settings:
    mode = os.environ.get("SOFTXENON_FUZZ", "")
    if mode == "long":
        n = ci_examples * 100
    elif mode.isdigit():
        n = int(mode)
    else:
        n = ci_examples
    return settings(max_examples=n, deadline=None, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])


# ------------------------------------------------------------------------------ seeds


def _excerpt(text: str, max_faces: int = 12) -> str:
    """The first `max_faces` faces of a big OBJ with just the v/vt/vn records they use,
    renumbered, and the o/g/usemtl/mtllib/s records between them: real text, small enough
    to parse a few thousand times in seconds."""
    pools = {"v": [], "vt": [], "vn": []}
    used = {"v": {}, "vt": {}, "vn": {}}
    body, n_faces = [], 0
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        kw = parts[0]
        if kw in pools:
            pools[kw].append(line)
        elif kw in ("o", "g", "usemtl", "mtllib", "s"):
            body.append(line)
        elif kw == "f":
            corners = []
            for corner in parts[1:]:
                fields = corner.split("/")
                out = []
                for key, field in zip(("v", "vt", "vn"), fields):
                    if not field:
                        out.append("")
                        continue
                    i = int(field)
                    i = i - 1 if i > 0 else len(pools[key]) + i
                    out.append(str(used[key].setdefault(i, len(used[key])) + 1))
                corners.append("/".join(out))
            body.append("f " + " ".join(corners))
            n_faces += 1
            if n_faces == max_faces:
                break
    head = [pools[k][i] for k in ("v", "vt", "vn") for i in used[k]]
    return "\n".join(head + body) + "\n"


def _seed_files(pattern: str) -> list[Path]:
    return sorted((REPO / "assets").glob(f"**/{pattern}")) + sorted(MODELS.glob(f"*/{pattern}"))


def _obj_seeds() -> list[tuple[Path, str]]:
    seeds = []
    for path in _seed_files("*.obj"):
        text = path.read_text(encoding="utf-8")
        seeds.append((path, _excerpt(text) if text.count("\n") > 200 else text))
    return seeds


OBJ_SEEDS = _obj_seeds()
MTL_SEEDS = [(p, p.read_text(encoding="utf-8")) for p in _seed_files("*.mtl")]
assert len(OBJ_SEEDS) >= 8 and len(MTL_SEEDS) >= 7  # the bundled assets alone give these


def test_excerpts_of_big_files_still_load():
    # The seeds themselves are good files (else the fuzz would only mutate broken ones).
    for path, text in OBJ_SEEDS:
        mesh = parse_obj(text, path=path, base_dir=path.parent)
        assert mesh.stats["triangles"] > 0, path


# -------------------------------------------------------------------------- mutations

HOSTILE_TOKENS = [
    "0", "-0", "+1", "-1", "-4", "1e3", "99999", "-99999", "2147483648", "4294967297",
    "9223372036854775807", "9223372036854775808", "-9223372036854775809",
    "99999999999999999999999", "nan", "-nan", "NaN", "inf", "-inf", "Infinity", "1e308",
    "1e309", "-1e400", "1e-320", "1.#IND", "-1.#IND00", "1.#INF", "-1.#INF00", "1.#QNAN",
    "3.1+e2", "1e", ".", "-", "+", "0x10", "1_0", "1,5", "\u0661", "", "/", "//", "1//",
    "/1", "1/", "1/2/3/4", "1//-1", "-1/-1/-1", "#", "#c", "\\", "f", "v", "vt", "vn", "o",
    "g", "usemtl", "mtllib", "newmtl", "map_Kd", "Kd", "Ns", "-o", "-s", "spectral", "xyz",
    "\x00", "\u00e9", "\ufeff", "\u2028", "\x0c", "a" * 300,
]
GARBAGE_LINES = [
    "f 1 2", "f 1", "f", "v", "v 1 2", "vn 1 2", "vt 1 2 3 4", "v 1 2 3 4 5 6 7",
    "f 0 0 0", "f -1 -2 -3", "f 1/1/1/1 2 3", "f 1 1 1 1 1 1 1 1 1", "mtllib",
    "mtllib missing.mtl", "mtllib " + "x" * 400 + ".mtl", "usemtl", "usemtl nosuch",
    "newmtl", "Kd", "Kd 1 2", "Ns", "Ns 1 2", "map_Kd", "map_Kd -o 1 2 3",
    "map_Kd " + "y" * 400 + ".png", "map_Kd /", "map_Kd ../../../../etc/passwd",
    "Ka spectral file.rfl", "l 1 2 3", "p 1", "s off", "o", "g", "# \\", "\\", "\t \t",
    "cstype bezier", "\x00\x00\x00", "f 1/2/3 4/5/6 7/8/9",
]


@st.composite
def _token(draw):
    return draw(st.one_of(
        st.sampled_from(HOSTILE_TOKENS),
        st.integers(-2 ** 70, 2 ** 70).map(str),
        st.integers(-3, 3).map(str),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.text(max_size=6),
    ))


def _pick(draw, n):
    return draw(st.integers(0, max(n - 1, 0)))


@st.composite
def mutated_text(draw, kind):
    """(path of the seed, mutated text); kind "obj" or "mtl" picks the seeds."""
    seeds = OBJ_SEEDS if kind == "obj" else MTL_SEEDS
    path, text = seeds[draw(st.integers(0, len(seeds) - 1))]
    lines = text.splitlines(keepends=True) or [""]
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(
            ["delete", "duplicate", "swap_lines", "swap_tokens", "replace_token",
             "insert_token", "insert_line", "garbage", "truncate", "endings", "continue"]))
        lines = lines or [""]
        k = _pick(draw, len(lines))
        line = lines[k]
        tokens = line.split()
        if op == "delete" and len(lines) > 1:
            del lines[k:k + draw(st.integers(1, 3))]
        elif op == "duplicate":
            lines.insert(k, line if line.endswith("\n") else line + "\n")
        elif op == "swap_lines":
            j = _pick(draw, len(lines))
            lines[k], lines[j] = lines[j], lines[k]
        elif op == "swap_tokens" and len(tokens) > 1:
            i, j = _pick(draw, len(tokens)), _pick(draw, len(tokens))
            tokens[i], tokens[j] = tokens[j], tokens[i]
            lines[k] = " ".join(tokens) + "\n"
        elif op == "replace_token" and tokens:
            i = _pick(draw, len(tokens))
            if "/" in tokens[i] and draw(st.booleans()):  # one field of a face corner
                fields = tokens[i].split("/")
                fields[_pick(draw, len(fields))] = draw(_token())
                tokens[i] = "/".join(fields)
            else:
                tokens[i] = draw(_token())
            lines[k] = " ".join(tokens) + "\n"
        elif op == "insert_token":
            tokens.insert(_pick(draw, len(tokens) + 1), draw(_token()))
            lines[k] = " ".join(tokens) + "\n"
        elif op == "insert_line":
            lines.insert(k, draw(st.sampled_from(GARBAGE_LINES)) + "\n")
        elif op == "garbage":
            lines.insert(k, draw(st.text(max_size=40)) + "\n")
        elif op == "truncate":
            joined = "".join(lines)
            lines = [joined[:_pick(draw, len(joined) + 1)]]
        elif op == "endings":
            ending = draw(st.sampled_from(["\r\n", "\r", "\n\n", "\\\n", "\\\r\n", " \\\n"]))
            lines[k] = line.rstrip("\r\n") + ending
        elif op == "continue":
            lines[k] = line.rstrip("\r\n") + "\\" + ("\n" if draw(st.booleans()) else "")
    return path, "".join(lines)


@st.composite
def mutated_bytes(draw, kind):
    """(path of the seed, bytes): the text mutations, then an encoding, then byte damage."""
    path, text = draw(mutated_text(kind))
    encoding = draw(st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "utf-16-le"]))
    data = bytearray(text.encode(encoding, errors="surrogatepass"))
    for _ in range(draw(st.integers(0, 4))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "truncate"]))
        k = _pick(draw, len(data))
        if op == "flip" and data:
            data[k] ^= 1 << draw(st.integers(0, 7))
        elif op == "insert":
            data[k:k] = draw(st.binary(min_size=1, max_size=8))
        elif op == "delete" and data:
            del data[k]
        elif op == "truncate":
            del data[k:]
    return path, bytes(data)


# --------------------------------------------------------------------------- checking

MESSAGE = re.compile(r"^(?P<path>.+?):(?P<line>\d+): (?P<reason>\S.*)$", re.S)


def check_error(exc: ObjError, sources: dict[str, int]):
    """``path:line: reason`` naming one of the files read (path -> its number of lines)."""
    m = MESSAGE.match(str(exc))
    assert m, f"message not path:line: reason: {exc}"
    assert "\n" not in m["reason"] and "Traceback" not in m["reason"]
    assert m["path"] == exc.path and int(m["line"]) == exc.line
    assert exc.path in sources, f"{exc.path} is not a file that was read ({list(sources)})"
    assert 1 <= exc.line <= sources[exc.path], f"line {exc.line} past the end of {exc.path}"


def _physical_lines(text: str) -> int:
    return text.replace("\r\n", "\n").replace("\r", "\n").count("\n") + 1


def mtl_sources(base_dir: Path) -> dict[str, int]:
    return {str(p): _physical_lines(p.read_text(encoding="utf-8", errors="replace"))
            for p in base_dir.glob("*.mtl")}


def check_mesh(mesh: Mesh):
    """A loaded mesh is internally consistent, whatever the input was."""
    v, idx = mesh.vertices, mesh.indices
    assert v.dtype == np.float32 and v.ndim == 2 and v.shape[1] == 8 and v.flags.c_contiguous
    assert idx.dtype == np.uint32 and idx.ndim == 1 and idx.size % 3 == 0
    assert idx.size == 0 or int(idx.max()) < len(v)
    assert mesh.stats["triangles"] * 3 == idx.size
    assert mesh.stats["unique_vertices"] == len(v)
    if mesh.colors is not None:
        assert mesh.colors.dtype == np.float32 and mesh.colors.shape == (len(v), 3)
    # parts cover the indices in order, without gaps, in whole triangles
    at = 0
    for part in mesh.parts:
        assert part.first == at and part.count > 0 and part.count % 3 == 0
        assert part.material is None or part.material in mesh.materials
        at += part.count
    assert at == idx.size
    # a finite normal is unit length, or zero where the face itself has no area
    n = v[:, 5:8].astype(np.float64)
    length = np.linalg.norm(n[np.isfinite(n).all(axis=1)], axis=1)
    assert np.all((np.abs(length - 1.0) < 1e-4) | (length == 0.0))
    for mat in mesh.materials.values():
        check_material(mat)
    assert all(isinstance(w, str) and "\n" not in w for w in mesh.warnings)


def check_material(mat: Material):
    for colour in (mat.ambient, mat.diffuse, mat.specular):
        assert len(colour) == 3 and all(isinstance(c, float) for c in colour)
    assert isinstance(mat.shininess, float)
    assert mat.texture is None or isinstance(mat.texture, Path)


# ------------------------------------------------------------------------------ tests


@_fuzz_settings(1200)
@given(mutated_text("obj"))
def test_fuzzed_obj_text_loads_or_raises_obj_error(case):
    seed, text = case
    path = f"fuzz/{seed.name}"
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            mesh = parse_obj(text, path=path, base_dir=seed.parent)
        except ObjError as exc:
            check_error(exc, {path: _physical_lines(text), **mtl_sources(seed.parent)})
            return
    check_mesh(mesh)


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    """A folder with copies of every seed MTL, so mutated OBJ files find them."""
    d = tmp_path_factory.mktemp("fuzz")
    for path, text in MTL_SEEDS:
        (d / path.name).write_text(text, encoding="utf-8")
    return d


@_fuzz_settings(600)
@given(case=mutated_bytes("obj"))
def test_fuzzed_obj_bytes_load_or_raise_obj_error(fuzz_dir, case):
    seed, data = case
    path = fuzz_dir / "fuzzed.obj"
    path.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            mesh = load_obj(path)
        except ObjError as exc:
            text = data.decode("utf-16" if data[:2] in (b"\xff\xfe", b"\xfe\xff") else "utf-8",
                               errors="replace")
            check_error(exc, {str(path): _physical_lines(text), **mtl_sources(fuzz_dir)})
            return
    check_mesh(mesh)


@_fuzz_settings(600)
@given(mutated_text("mtl"))
def test_fuzzed_mtl_loads_or_raises_obj_error(case):
    seed, text = case
    path = f"fuzz/{seed.name}"
    try:
        materials = parse_mtl(text, path=path, base_dir=seed.parent, warnings=[])
    except ObjError as exc:
        check_error(exc, {path: _physical_lines(text)})
        return
    for name, mat in materials.items():
        assert mat.name == name
        check_material(mat)


@_fuzz_settings(250)
@given(obj=mutated_text("obj"), mtl=mutated_text("mtl"))
def test_fuzzed_obj_with_a_fuzzed_mtl(fuzz_dir, obj, mtl):
    (seed, text), (_, mtl_text) = obj, mtl
    d = fuzz_dir / "pair"
    d.mkdir(exist_ok=True)
    names = re.findall(r"^mtllib\s+(\S+)", text, re.M) or ["none.mtl"]
    mtl_path = d / Path(names[0].replace("\\", "/")).name
    try:
        mtl_path.write_text(mtl_text, encoding="utf-8", errors="surrogatepass")
    except (OSError, ValueError):
        return  # the mutated name is not a valid file name here
    path = d / "pair.obj"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            try:
                mesh = load_obj(path)
            except ObjError as exc:
                check_error(exc, {str(path): _physical_lines(text),
                                  str(mtl_path): _physical_lines(mtl_text)})
                return
        check_mesh(mesh)
    finally:
        mtl_path.unlink()


# ----------------------------------------------------- fuzzed meshes through the pipeline

NUMBERS = [0.0, -0.0, 1e-30, -1e-30, 1e30, -1e30, 3.4e38, 1e300, float("nan"),
           float("inf"), -float("inf"), 0.5, -7.0]


@st.composite
def mutated_numbers(draw):
    """Seeds whose numbers (not structure) are mutated, so that they mostly load: vertex
    coordinates, uvs and normals replaced by extreme or non-finite values."""
    path, text = OBJ_SEEDS[draw(st.integers(0, len(OBJ_SEEDS) - 1))]
    lines = text.splitlines()
    numeric = [k for k, line in enumerate(lines) if line.split()[:1] in (["v"], ["vt"], ["vn"])]
    for _ in range(draw(st.integers(1, 12))):
        k = numeric[_pick(draw, len(numeric))]
        tokens = lines[k].split()
        i = draw(st.integers(1, len(tokens) - 1))
        tokens[i] = repr(draw(st.sampled_from(NUMBERS)))
        lines[k] = " ".join(tokens)
    return path, "\n".join(lines) + "\n"


@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
@given(mutated_numbers())
def test_fuzzed_meshes_render_at_a_tiny_size(case):
    from softxenon.render import Renderer
    from softxenon.scene import ResourceCache, scene_from_obj

    seed, text = case
    mesh = parse_obj(text, path=seed, base_dir=seed.parent)
    check_mesh(mesh)
    cache = ResourceCache()
    cache.meshes[seed.resolve()] = mesh
    scene = scene_from_obj(seed, mesh=mesh).with_options(size=(12, 9))
    renderer = Renderer(cache)
    image = renderer.render(scene)
    assert image.shape == (9, 12, 3) and image.dtype == np.uint8
    stats = renderer.last_stats
    assert sum(s.triangles_in for _, s in stats) == mesh.stats["triangles"]
    assert all(0 <= s.fragments for _, s in stats)
