"""Wavefront OBJ + MTL loader (the seed's "Wavefront Loader").

The seed reads the file twice: once to count v/vt/vn/f lines, once to fill its vectors,
then expands every face corner into an 8-float vertex (x y z, u v, nx ny nz) and hands
that "soup" to the VBO indexer.  This loader produces the same vertices, compiled:

1. **Records**: the compiled scanner (softxenon/objscan.py) turns the file's bytes into
   arrays of v / vt / vn / f records; a file it does not read exactly as the Python path
   would (a continuation, MSVC's ``1.#IND``, any error, ...) goes to that path
   (softxenon/objtext.py), which also names the line of every error.
2. **Triangles** (softxenon/triangulate.py): fans, and ear clipping for concave faces.
3. **Vertices** (softxenon/corners.py): one row per triangle corner with its normal
   (softxenon/normals.py), deduplicated by the indexer (softxenon/indexer.py).

Errors (a bad index, a bad number, an unreadable file) raise
:class:`softxenon.errors.ObjError` with ``path:line: reason``; oddities that still give a
usable mesh (unknown records, short faces, missing materials, non-finite numbers) become
``Mesh.warnings``.  The decisions are listed in docs/loader.md.
"""

from __future__ import annotations

import codecs
import pathlib
import re
import sys
from dataclasses import dataclass, field

import numpy as np

from softxenon import objscan, progress
from softxenon.corners import corner_vertices
from softxenon.errors import ObjError
from softxenon.normals import smooth_normals
from softxenon.objtext import (FLOAT, RECORDS, Geometry, Records, Source, line_tokens,
                               read_records, split_lines, strip_comment)
from softxenon.raster.jit import JIT_ENABLED
from softxenon.triangulate import triangulate

# --------------------------------------------------------------------------- data types


@dataclass
class Material:
    name: str
    ambient: tuple[float, float, float] = (0.1, 0.1, 0.1)  # Ka
    diffuse: tuple[float, float, float] = (0.7, 0.7, 0.7)  # Kd
    specular: tuple[float, float, float] = (0.5, 0.5, 0.5)  # Ks
    shininess: float = 32.0  # Ns
    texture: pathlib.Path | None = None  # map_Kd, resolved relative to the MTL file


@dataclass
class Part:
    """A contiguous run of triangles sharing one object/group name and one material."""

    name: str  # the latest "o" or "g" name ("" before any)
    material: str | None  # the latest "usemtl" name (None before any)
    first: int  # first index into Mesh.indices (a multiple of 3)
    count: int  # number of indices (a multiple of 3)


@dataclass
class Mesh:
    path: pathlib.Path
    vertices: np.ndarray  # float32 (N, 8): x y z, u v, nx ny nz
    indices: np.ndarray  # uint32 (3T,): triangles, counter-clockwise as in the file
    colors: np.ndarray | None  # float32 (N, 3) if the file had `v x y z r g b`, else None
    parts: list[Part]  # cover `indices` in order, without gaps
    materials: dict[str, Material]
    stats: dict  # what `softxenon info` prints
    warnings: list[str] = field(default_factory=list)
    # (first, count) -> (vertices, indices) of one part with only its own vertices
    # (scene.part_arrays fills it, once per part)
    part_cache: dict = field(default_factory=dict, repr=False, compare=False)


# ------------------------------------------------------------------------ reading files


# Bigger OBJ/MTL files are refused, not read (docs/robustness.md: a 105 MB OBJ peaks at
# about 4 times its size, a file the Python path reads at about 20 times).
MAX_FILE_BYTES = 256 * 2**20


def _read_bytes(path: pathlib.Path) -> np.ndarray:
    """The file's bytes as a uint8 array (numpy's memory: huge pages, so a 105 MB file
    takes 25k fewer page faults than as bytes).  ObjError if too large or unreadable."""
    try:
        size = path.stat().st_size
    except OSError:
        size = 0  # read_bytes below says what is wrong
    if size > MAX_FILE_BYTES:
        raise ObjError(path, None, f"file is too large ({size / 2**20:.0f} MiB; the limit is "
                                   f"{MAX_FILE_BYTES / 2**20:.0f} MiB, softxenon.obj.MAX_FILE_BYTES)")
    with open_file(path) as f:
        try:
            return np.fromfile(f, np.uint8)
        except OSError as exc:
            raise ObjError(path, None, f"cannot read: {exc.strerror or exc}") from None


def open_file(path: pathlib.Path):
    """The file, opened for reading its bytes.  ObjError saying why it cannot be."""
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise ObjError(path, None, "no such file") from None
    except IsADirectoryError:
        raise ObjError(path, None, "is a directory, not a file") from None
    except OSError as exc:
        raise ObjError(path, None, f"cannot read: {exc.strerror or exc}") from None


def _read_text(path: pathlib.Path) -> str:
    """The file's text: UTF-8 (BOM optional) or UTF-16 with a BOM.  ObjError otherwise."""
    return _decode(_read_bytes(path).tobytes(), path)


def _is_file(path: pathlib.Path) -> bool:
    """Path.is_file(), but False (not OSError) for a name the system refuses, such as one
    longer than NAME_MAX: MTL and texture names come from the file being read."""
    try:
        return path.is_file()
    except OSError:
        return False


def _decode(data: bytes, path) -> str:
    if data.startswith(b"\xef\xbb\xbf"):
        encoding, body = "utf-8", data[3:]
    elif data.startswith((b"\xff\xfe", b"\xfe\xff")):
        encoding, body = "utf-16", data  # the "utf-16" codec reads and drops the BOM
    else:
        encoding, body = "utf-8", data
    try:
        return body.decode(encoding)
    except UnicodeDecodeError as exc:
        line = body[: exc.start].decode(encoding, errors="replace").count("\n") + 1
        raise ObjError(path, line, f"not {encoding.upper()} text (byte {exc.start})") from None


_UTF8_BOM = b"\xef\xbb\xbf"
_CHUNK = 16 * 2**20  # bytes decoded at a time when checking that a file is UTF-8


def _is_utf8(body: memoryview) -> bool:
    """Whether the bytes are UTF-8, checked without decoding them all at once."""
    data = np.frombuffer(body, np.uint8)
    if data.size == 0 or data.max() < 128:
        return True  # ASCII
    decoder = codecs.getincrementaldecoder("utf-8")()
    try:
        for k in range(0, len(body), _CHUNK):
            decoder.decode(body[k:k + _CHUNK])
        decoder.decode(b"", final=True)
    except UnicodeDecodeError:
        return False
    return True


# ------------------------------------------------------------------------- the loader


@np.errstate(invalid="ignore", over="ignore", divide="ignore")
def load_obj(path) -> Mesh:
    """Load a Wavefront OBJ file (and the MTL files it names).  Raises ObjError.
    A load that takes long shows its progress (softxenon.progress)."""
    path = pathlib.Path(path)
    with progress.task(f"loading {path.name}") as tell:
        tell(0.0)
        found = _records_of_bytes(_read_bytes(path), path, lambda f: tell(0.7 * f))
        return _mesh(*found, path.parent, tell)


# Every path of a load through the compiled kernels: corners with and without vt and vn
# (smooth normals), a convex quad (a fan), a concave pentagon (ear clipping), and more
# distinct corners than positions (the array of vertex rows grows).
_WARM_UP_OBJ = "".join(
    ["v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.2 0\nvn 0 0 1\n"]
    + [f"vt {k / 32} 0\n" for k in range(32)]
    + [f"f 1/{k + 1}/1 2/{k + 2}/1 3/{k + 3}/1\n" for k in range(30)]
    + ["f 1 2 3 4\nf 1//1 2//1 3//1 5//1 4//1\nf 1/1 3/2 4/3\n"])


def compile_loader() -> None:
    """Compile the loader's kernels (or load them from numba's disk cache) by loading a
    small OBJ file that runs each of them, as load_obj reads files (a writable array of
    bytes: a read-only one is another type to numba); softxenon.warmup does this in a
    worker process."""
    global _compiling_said
    _compiling_said = True  # the warm-up says what it compiles
    data = np.frombuffer(bytearray(_WARM_UP_OBJ.encode()), np.uint8)
    _mesh(*_records_of_bytes(data, pathlib.Path("<warm-up>"), lambda f: None), ".")


def loader_on_disk() -> bool:
    """Whether a load finds the loader's machine code in numba's disk cache."""
    return not JIT_ENABLED or objscan.on_disk()


# Non-finite and huge coordinates are loaded and reported (Mesh.warnings); numpy's own
# RuntimeWarnings about them would only reach the user as stray lines on stderr.
@np.errstate(invalid="ignore", over="ignore", divide="ignore")
def parse_obj(text: str, path="<string>", base_dir=None) -> Mesh:
    """Parse OBJ text.  ``path`` names the file in messages; MTL files named by
    ``mtllib`` are looked up in ``base_dir`` (default: the directory of ``path``)."""
    path = pathlib.Path(path)
    base_dir = pathlib.Path(base_dir) if base_dir is not None else path.parent
    return _mesh(*_records_of_text(text, path), base_dir)


def _records_of_bytes(data: np.ndarray, path, tell=None):
    """(Records, Geometry, Source) of a file's bytes (uint8), decoded as _decode says;
    ``tell(fraction)`` hears how far the scanner got."""
    if data[:2].tobytes() in (b"\xff\xfe", b"\xfe\xff"):
        return _records_of_text(_decode(data.tobytes(), path), path)
    body = memoryview(data)[3:] if data[:3].tobytes() == _UTF8_BOM else memoryview(data)
    if not _is_utf8(body):
        _decode(data.tobytes(), path)  # raises ObjError naming the line
    if body[:3] == _UTF8_BOM:
        body = body[3:]  # a second BOM: the text's own, which parse_obj drops
    return _records_of_utf8(body, path, tell)


def _records_of_text(text: str, path):
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        body = text.encode("utf-8")
    except UnicodeEncodeError:  # lone surrogates: no UTF-8 for the scanner
        return _python_records(text, path)
    return _records_of_utf8(memoryview(body), path)


def _records_of_utf8(body: memoryview, path, tell=None):
    """Compiled if the scanner takes the UTF-8 text, else the Python path."""
    if JIT_ENABLED:  # without numba the Python path is the faster one
        found = _scan(body, path, tell)
        if found is not None:
            return found
    return _python_records(str(body, "utf-8"), path)


def _python_records(text: str, path):
    lines, numbers = split_lines(text)
    src = Source(path, numbers)
    return (*read_records(lines, src), src)


_compiling_said = False


def _scan(body: memoryview, path, tell=None):
    """The compiled path: (Records, Geometry, Source), or None where it gives up."""
    global _compiling_said
    if not _compiling_said and not loader_on_disk():  # say so instead of looking hung
        print("softxenon: compiling the OBJ loader (first run only; about 10 s)...",
              file=sys.stderr, flush=True)
    _compiling_said = True
    found = objscan.scan(np.frombuffer(body, np.uint8), tell)
    if found is None:
        return None
    targets = found.slow_targets
    if targets.size:  # the numbers outside the fast path, parsed as the Python path does
        try:
            values = np.fromstring(found.slow_text.tobytes(), dtype=np.float64, sep=" ")
        except ValueError:
            return None
        if values.size != targets.size:
            return None
        kept = targets >= 0  # -1: a w, parsed and dropped
        kinds, flat = np.divmod(targets[kept], objscan.TARGET_SHIFT)
        for kind, array in ((objscan.POSITIONS, found.positions), (objscan.COLORS, found.colors),
                            (objscan.TEXCOORDS, found.texcoords), (objscan.NORMALS, found.normals)):
            array.reshape(-1)[flat[kinds == kind]] = values[kept][kinds == kind]
    r = Records()
    r.short_faces, r.first_short_face = found.short_faces, found.first_short_face
    r.lines_l, r.lines_p = found.lines_l, found.lines_p
    for i, start, end, faces in found.other.tolist():
        line = str(body[start:end], "utf-8")
        parts = line_tokens(line)
        if parts and parts[0] in RECORDS:
            return None  # a record behind a non-ASCII space: the Python path reads those
        if parts:
            r.other(parts, line, i, faces)
    geometry = Geometry(
        positions=found.positions, colors=found.colors if found.colored else None,
        colored=found.colored, texcoords=found.texcoords, normals=found.normals,
        record_lines={"v": found.v_lines, "vt": found.vt_lines, "vn": found.vn_lines},
        face_counts=found.face_counts, face_lines=found.face_lines, corner_v=found.corner_v,
        corner_vt=found.corner_vt, corner_vn=found.corner_vn)
    return r, geometry, Source(path, None)


def _mesh(r: Records, g: Geometry, src: Source, base_dir, tell=None) -> Mesh:
    """The mesh of the records: triangles, vertices, parts, materials and statistics.
    ``tell(fraction)`` hears that it is 70 % and 80 % of the way through a load."""
    base_dir = pathlib.Path(base_dir)
    warnings: list[str] = []
    tell = tell or (lambda fraction: None)
    tell(0.7)
    triangles, tri_face, concave = triangulate(g.positions, g.corner_v, g.face_counts)
    smooth = (smooth_normals(g.positions, g.corner_v, triangles) if np.any(g.corner_vn < 0)
              else np.zeros((0, 3)))  # smooth normals only where a corner has no vn
    starts = np.cumsum(g.face_counts, dtype=np.int64)
    starts -= g.face_counts  # each face's first corner
    colors = g.colors if g.colors is not None else np.zeros((0, 3))
    tell(0.8)
    unique, indices, generated = corner_vertices(
        g.positions, g.texcoords, g.normals, colors, g.corner_v, g.corner_vt, g.corner_vn,
        triangles, tri_face, starts, g.face_counts, smooth)
    vertices = np.ascontiguousarray(unique[:, :8])
    vertex_colors = np.ascontiguousarray(unique[:, 8:11]) if g.colors is not None else None

    materials = _load_materials(r, src, base_dir, warnings)
    parts = _make_parts(r, tri_face, len(g.face_counts))
    _check_materials(r, src, materials, warnings)

    stats = _stats(r, src, g, tri_face, concave, vertices, generated, materials, parts,
                   warnings)
    return Mesh(path=src.path, vertices=vertices, indices=indices, colors=vertex_colors,
                parts=parts, materials=materials, stats=stats, warnings=warnings)


# ------------------------------------------------------------------ parts and materials


def _make_parts(r: Records, tri_face: np.ndarray, n_faces: int) -> list[Part]:
    """One Part per run of faces with the same (name, material), empty runs dropped."""
    parts: list[Part] = []
    states = r.states
    for k, (face0, name, material, _) in enumerate(states):
        face1 = states[k + 1][0] if k + 1 < len(states) else n_faces
        t0, t1 = np.searchsorted(tri_face, [face0, face1])
        if t1 == t0:
            continue
        if parts and parts[-1].name == name and parts[-1].material == material:
            parts[-1].count += 3 * int(t1 - t0)
        else:
            parts.append(Part(name=name, material=material, first=3 * int(t0),
                              count=3 * int(t1 - t0)))
    return parts


def _load_materials(r: Records, src, base_dir, warnings) -> dict[str, Material]:
    materials: dict[str, Material] = {}
    for rest, line in r.mtllibs:
        where = f"{src.path}:{src.line_of(line)}"
        for name in _mtllib_names(rest, base_dir):
            path = base_dir / name
            if _is_file(path):
                materials.update(load_mtl(path, warnings))  # later definitions win
            else:
                warnings.append(f"{where}: material library {name!r} not found in "
                                f"{base_dir}; using default materials")
    return materials


def _mtllib_names(rest: str, base_dir: pathlib.Path) -> list[str]:
    """`mtllib a.mtl b.mtl` names several files, but a name may contain spaces: if the
    whole rest of the line names a file, that is the one; otherwise each word is one."""
    rest = rest.replace("\\", "/")
    if not rest or _is_file(base_dir / rest):
        return [rest] if rest else []
    return rest.split()


def _check_materials(r: Records, src, materials, warnings):
    """A material used but not defined gets the default values (and one warning)."""
    for name, line in r.usemtl:
        if name is not None and name not in materials:
            warnings.append(f"{src.path}:{src.line_of(line)}: material {name!r} is not "
                            "defined; using the default material")
            materials[name] = Material(name)


# ----------------------------------------------------------------------------- MTL


def load_mtl(path, warnings: list[str] | None = None) -> dict[str, Material]:
    """Read an MTL file: newmtl, Ka, Kd, Ks, Ns and map_Kd (texture paths relative to the
    MTL file).  Other keys are ignored.  Raises ObjError on unreadable files and
    malformed numbers; oddities are appended to `warnings` if given."""
    path = pathlib.Path(path)
    return parse_mtl(_read_text(path), path=path, base_dir=path.parent, warnings=warnings)


_COLOR_KEYS = {"Ka": "ambient", "Kd": "diffuse", "Ks": "specular"}


def parse_mtl(text: str, path="<string>", base_dir=None,
              warnings: list[str] | None = None) -> dict[str, Material]:
    path = pathlib.Path(path)
    base_dir = pathlib.Path(base_dir) if base_dir is not None else path.parent
    warnings = warnings if warnings is not None else []
    if text.startswith("\ufeff"):
        text = text[1:]
    lines, numbers = split_lines(text)
    src = Source(path, numbers)
    materials: dict[str, Material] = {}
    current: Material | None = None
    for i, line in enumerate(lines):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if "#" in line and parts[0] != "map_Kd":  # '#' may be part of a file name
            parts = strip_comment(parts)
        kw, where = parts[0], (src.path, src.line_of(i))
        if kw == "newmtl":
            name = " ".join(parts[1:])
            current = materials[name] = Material(name)
            continue
        if kw not in _COLOR_KEYS and kw not in ("Ns", "map_Kd"):
            continue  # d, Tr, illum, Ni, map_Bump, ...: not used by the renderer
        if current is None:
            raise ObjError(*where, f"{kw} before any newmtl")
        if kw in _COLOR_KEYS:
            if parts[1:2] in (["spectral"], ["xyz"]):
                warnings.append(f"{where[0]}:{where[1]}: {kw} {parts[1]} is not supported; "
                                "keeping the default")
                continue
            values = [_mtl_float(t, *where) for t in parts[1:]]
            if len(values) == 1:
                values *= 3  # "Kd 0.5" is grey
            if len(values) != 3:
                raise ObjError(*where, f"{kw} needs r g b (got {len(values)} numbers)")
            setattr(current, _COLOR_KEYS[kw], tuple(values))
        elif kw == "Ns":
            if len(parts) != 2:
                raise ObjError(*where, "Ns needs one number")
            current.shininess = _mtl_float(parts[1], *where)
        else:  # map_Kd
            current.texture = _texture_path(line, base_dir, where, warnings)
    return materials


def _mtl_float(token: str, path, line) -> float:
    if not FLOAT.match(token):
        raise ObjError(path, line, f"malformed number {token!r}")
    return float(token)


# map_Kd options and how many arguments each takes (-o/-s/-t take 1 to 3 numbers).
_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-boost": 1, "-mm": 2, "-o": 3, "-s": 3,
                "-t": 3, "-texres": 1, "-clamp": 1, "-bm": 1, "-imfchan": 1, "-type": 1,
                "-cc": 1}


def _texture_path(line: str, base_dir, where, warnings) -> pathlib.Path | None:
    """The file name of a `map_Kd [options] file name.png` line, options skipped, spaces
    and backslashes in the name accepted, resolved relative to the MTL's directory."""
    tokens = list(re.finditer(r"\S+", line))[1:]
    k = 0
    while k < len(tokens) and tokens[k].group() in _MAP_OPTIONS:
        n_args = _MAP_OPTIONS[tokens[k].group()]
        k += 1
        if n_args == 3:  # up to three numbers
            taken = 0
            while taken < 3 and k < len(tokens) - 1 and FLOAT.match(tokens[k].group()):
                k += 1
                taken += 1
        else:
            k += n_args
    if k >= len(tokens):
        warnings.append(f"{where[0]}:{where[1]}: map_Kd without a file name")
        return None
    name = line[tokens[k].start():].strip().replace("\\", "/")
    texture = pathlib.Path(base_dir) / name
    if not _is_file(texture):
        warnings.append(f"{where[0]}:{where[1]}: texture {name!r} not found "
                        f"(looked for {texture})")
    return texture


# --------------------------------------------------------------------------- statistics


def _stats(r, src, g: Geometry, tri_face, concave, vertices, generated, materials, parts,
           warnings) -> dict:
    positions, texcoords, file_normals, counts = g.positions, g.texcoords, g.normals, g.face_counts
    how_many = np.bincount(counts)
    arity = np.flatnonzero(how_many)
    nonfinite = {
        "positions": int(np.count_nonzero(~np.isfinite(positions))),
        "texcoords": int(np.count_nonzero(~np.isfinite(texcoords))),
        "normals": int(np.count_nonzero(~np.isfinite(file_normals))),
    }
    for kind, array, lines in (("positions", positions, g.record_lines["v"]),
                               ("texcoords", texcoords, g.record_lines["vt"]),
                               ("normals", file_normals, g.record_lines["vn"])):
        if nonfinite[kind]:
            row = int(np.argmax(~np.all(np.isfinite(array), axis=1)))
            warnings.append(f"{src.path}:{src.line_of(int(lines[row]))}: {nonfinite[kind]} "
                            f"non-finite value(s) in {kind} (first here)")
    if r.short_faces:
        warnings.append(f"{src.path}:{src.line_of(r.first_short_face)}: skipped "
                        f"{r.short_faces} face(s) with fewer than 3 vertices")
    for kw, (n, line) in r.unknown.items():
        warnings.append(f"{src.path}:{src.line_of(line)}: skipped {n} unknown "
                        f"'{kw}' record(s)")
    if counts.size == 0:
        warnings.append(f"{src.path}: no faces")
    return {
        "positions": len(positions),
        "texcoords": len(texcoords),
        "normals": len(file_normals),
        "colors": g.colored,
        "faces": int(counts.size),
        "faces_by_arity": {int(a): int(how_many[a]) for a in arity},
        "concave_faces": concave,
        "triangles": int(tri_face.size),
        "skipped_faces": r.short_faces,
        "lines": r.lines_l,
        "points": r.lines_p,
        "unknown_records": sum(n for n, _ in r.unknown.values()),
        "unknown_keywords": {kw: n for kw, (n, _) in r.unknown.items()},
        "unique_vertices": len(vertices),
        "generated_normals": generated,
        "objects": len(r.objects),
        "groups": len(r.groups),
        "parts": len(parts),
        "usemtl": len(r.usemtl),
        "materials": len(materials),
        "textures": {name: (str(m.texture) if m.texture else None)
                     for name, m in materials.items()},
        "nonfinite": nonfinite,
        "nonfinite_values": sum(nonfinite.values()),
    }
