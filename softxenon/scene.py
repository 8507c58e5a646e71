"""Scene files (TOML) and the draw list both renderers share.

A scene file names a camera, one point light and any number of objects, each an OBJ
mesh placed by position, rotation and scale (see the README for every key).
:func:`load_scene` reads and validates it; :func:`prepare` loads meshes and textures
and turns the scene into a list of :class:`Draw` calls, one per (object, material part),
which the CPU pipeline (:mod:`softxenon.render`) and the OpenGL reference
(:mod:`softxenon.gl`) both draw, so the two cannot disagree about what is in the scene.
"""

from __future__ import annotations

import math
import tomllib
from collections import namedtuple
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from softxenon import transforms
from softxenon.errors import SceneError, TextureError
from softxenon.obj import Material
from softxenon.paths import asset

SHADINGS = ("phong", "gouraud")
FILTERS = ("nearest", "linear", "mipmap")
# a model with no MTL, and a scene object with no material: the OBJ loader's defaults
DEFAULT_MATERIAL = {k: getattr(Material, k) for k in ("ambient", "diffuse", "specular", "shininess")}
MAX_SIZE = 16384  # a framebuffer side; larger is refused rather than exhausting memory

ASSETS = asset()  # the bundled data, in a checkout or an installed wheel
DEFAULT_SCENE = ASSETS / "xenon" / "scene.toml"
LIGHT_MARKER = ASSETS / "light.obj"


@dataclass
class MaterialParams:
    ambient: tuple = DEFAULT_MATERIAL["ambient"]    # Ka
    diffuse: tuple = DEFAULT_MATERIAL["diffuse"]    # Kd
    specular: tuple = DEFAULT_MATERIAL["specular"]  # Ks
    shininess: float = DEFAULT_MATERIAL["shininess"]  # Ns


@dataclass
class Camera:
    position: tuple = (0.0, 1.0, 6.0)
    target: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 1.0, 0.0)
    fov: float = 45.0  # vertical, degrees
    near: float = 0.1
    far: float = 100.0

    def view_matrix(self) -> np.ndarray:
        return transforms.look_at(self.position, self.target, self.up)

    def projection_matrix(self, aspect: float) -> np.ndarray:
        return transforms.perspective(self.fov, aspect, self.near, self.far)


@dataclass
class Light:
    position: tuple = (2.0, 2.0, 2.0)
    ambient: tuple = (1.0, 1.0, 1.0)   # La
    diffuse: tuple = (1.0, 1.0, 1.0)   # Ld
    specular: tuple = (1.0, 1.0, 1.0)  # Ls
    marker: Path | None = None         # an OBJ drawn unlit at the light, in its diffuse colour


@dataclass
class SceneObject:
    name: str
    mesh: Path
    texture: Path | None = None
    filter: str = "mipmap"
    position: tuple = (0.0, 0.0, 0.0)
    rotation: tuple = (0.0, 0.0, 0.0)  # degrees about x, y, z
    scale: tuple = (1.0, 1.0, 1.0)
    material: MaterialParams | None = None  # None: the MTL's values, else the defaults

    def model_matrix(self) -> np.ndarray:
        return transforms.model_matrix(self.position, self.rotation, self.scale)


@dataclass
class Scene:
    path: Path | None = None
    size: tuple = (800, 600)
    shading: str = "phong"
    background: tuple = (0.0, 0.0, 0.0)
    camera: Camera = field(default_factory=Camera)
    light: Light = field(default_factory=Light)
    objects: list = field(default_factory=list)
    # meshes read while making the scene (scene_from_obj frames the camera with its
    # model): path -> (file_stamp, Mesh), which prepare() takes instead of reading again
    loaded: dict = field(default_factory=dict, repr=False, compare=False)

    def with_options(self, size=None, shading=None) -> "Scene":
        """A copy with command-line overrides applied (and validated)."""
        s = replace(self)
        if size is not None:
            s.size = check_size(size)
        if shading is not None:
            if shading not in SHADINGS:
                raise SceneError(f"shading must be one of {', '.join(SHADINGS)}, not {shading!r}")
            s.shading = shading
        return s


# --- reading -----------------------------------------------------------------------------

def check_size(size) -> tuple:
    """Validate a (width, height) pair; also parses 'WxH' strings."""
    if isinstance(size, str):
        parts = size.lower().split("x")
        try:
            size = tuple(int(p) for p in parts)
        except ValueError:
            size = ()
        if len(size) != 2:
            raise SceneError(f"size must look like 800x600, not {'x'.join(parts)!r}")
    w, h = size
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise SceneError(f"size {w}x{h} is out of range (1..{MAX_SIZE} on each side)")
    return int(w), int(h)


class _Reader:
    """Typed access to one TOML table, with errors that name the file and the key."""

    def __init__(self, path, table: dict, prefix: str):
        self.path, self.table, self.prefix = path, table, prefix

    def fail(self, key, reason):
        raise SceneError(f"{self.path}: [{self.prefix}{key}] {reason}")

    def has(self, key):
        return key in self.table

    def number(self, key, default, lo=-math.inf, hi=math.inf):
        v = self.table.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(key, f"must be a finite number, not {v!r}")
        if not lo <= v <= hi:
            self.fail(key, f"must be between {lo} and {hi}, not {v!r}")
        return float(v)

    def vec(self, key, default, n=3, lo=-math.inf, hi=math.inf, uniform=False):
        """A list of n finite numbers; with ``uniform``, one number stands for all n."""
        v = self.table.get(key, default)
        if uniform and isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * n
        if not isinstance(v, (list, tuple)) or len(v) != n or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v
        ):
            self.fail(key, f"must be a list of {n} finite numbers, not {v!r}")
        if not all(lo <= x <= hi for x in v):
            self.fail(key, f"values must be between {lo} and {hi}, not {v!r}")
        return tuple(float(x) for x in v)

    def string(self, key, default, choices=None):
        v = self.table.get(key, default)
        if v is not None and not isinstance(v, str):
            self.fail(key, f"must be a string, not {v!r}")
        if choices and v not in choices:
            self.fail(key, f"must be one of {', '.join(choices)}, not {v!r}")
        return v

    def path_value(self, key, base: Path):
        v = self.string(key, None)
        if v is None:
            return None
        p = (base / v.replace("\\", "/")).resolve()
        try:
            found = p.is_file()
        except OSError:  # a name the system refuses, e.g. one longer than NAME_MAX
            found = False
        if not found:
            self.fail(key, f"file not found: {p}")
        return p

    def sub(self, key) -> "_Reader":
        v = self.table.get(key, {})
        if not isinstance(v, dict):
            self.fail(key, "must be a table")
        return _Reader(self.path, v, f"{self.prefix}{key}.")

    def unknown(self, allowed):
        for k in self.table:
            if k not in allowed:
                self.fail(k, f"unknown key (known: {', '.join(sorted(allowed))})")


def _read_material(r: _Reader) -> MaterialParams:
    r.unknown({"ambient", "diffuse", "specular", "shininess"})
    d = DEFAULT_MATERIAL
    return MaterialParams(
        ambient=r.vec("ambient", d["ambient"], lo=0.0),
        diffuse=r.vec("diffuse", d["diffuse"], lo=0.0),
        specular=r.vec("specular", d["specular"], lo=0.0),
        shininess=r.number("shininess", d["shininess"], lo=0.0, hi=1e6),
    )


def load_scene(path) -> Scene:
    """Read a scene file.  Raises SceneError naming the file and the key on any mistake."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise SceneError(f"{path}: scene file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read scene file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML ({exc})") from None
    base = path.resolve().parent
    top = _Reader(path, data, "")
    top.unknown({"render", "camera", "light", "objects"})

    r = top.sub("render")
    r.unknown({"size", "shading", "background"})
    size = r.vec("size", (800, 600), n=2)
    if not all(float(x).is_integer() for x in size):
        r.fail("size", f"must be whole numbers, not {list(size)}")
    try:
        size = check_size(tuple(int(x) for x in size))
    except SceneError as exc:
        r.fail("size", str(exc))
    scene = Scene(path=path, size=size)
    scene.shading = r.string("shading", "phong", SHADINGS)
    scene.background = r.vec("background", (0.0, 0.0, 0.0), lo=0.0, hi=1.0)

    c = top.sub("camera")
    c.unknown({"position", "target", "up", "fov", "near", "far"})
    cam = Camera(
        position=c.vec("position", Camera.position),
        target=c.vec("target", Camera.target),
        up=c.vec("up", Camera.up),
        fov=c.number("fov", Camera.fov, lo=0.01, hi=179.0),
        near=c.number("near", Camera.near, lo=1e-6),
        far=c.number("far", Camera.far, lo=1e-6),
    )
    if cam.far <= cam.near:
        c.fail("far", f"must be greater than near ({cam.near}), not {cam.far}")
    view_dir = np.subtract(cam.target, cam.position)
    if np.linalg.norm(view_dir) < 1e-12:
        c.fail("target", "must differ from the camera position")
    if np.linalg.norm(np.cross(view_dir, cam.up)) < 1e-12 * np.linalg.norm(view_dir):
        c.fail("up", "must not be parallel to the view direction (or zero)")
    scene.camera = cam

    lt = top.sub("light")
    lt.unknown({"position", "ambient", "diffuse", "specular", "marker"})
    scene.light = Light(
        position=lt.vec("position", Light.position),
        ambient=lt.vec("ambient", Light.ambient, lo=0.0),
        diffuse=lt.vec("diffuse", Light.diffuse, lo=0.0),
        specular=lt.vec("specular", Light.specular, lo=0.0),
        marker=lt.path_value("marker", base),
    )

    objects = data.get("objects", [])
    if not isinstance(objects, list):
        top.fail("objects", "must be an array of tables: [[objects]]")
    for i, table in enumerate(objects):
        if not isinstance(table, dict):
            top.fail(f"objects[{i}]", "must be a table")
        o = _Reader(path, table, f"objects[{i}].")
        o.unknown({"name", "mesh", "texture", "filter", "position", "rotation", "scale", "material"})
        if not o.has("mesh"):
            o.fail("mesh", "is required")
        mesh = o.path_value("mesh", base)
        scene.objects.append(SceneObject(
            name=o.string("name", mesh.stem),
            mesh=mesh,
            texture=o.path_value("texture", base),
            filter=o.string("filter", "mipmap", FILTERS),
            position=o.vec("position", (0.0, 0.0, 0.0)),
            rotation=o.vec("rotation", (0.0, 0.0, 0.0)),
            scale=o.vec("scale", (1.0, 1.0, 1.0), uniform=True),
            material=_read_material(o.sub("material")) if o.has("material") else None,
        ))
    return scene


def scene_outline(path=None) -> Scene:
    """The scene ``path`` names (as load_scene_or_obj), without reading its meshes: what
    the viewer knows before it loads them.  For an OBJ file, after checking that it can
    be read, a one-object scene whose camera does not frame the model yet."""
    from softxenon.obj import open_file

    path = Path(path) if path is not None else None
    if path is None or path.suffix.lower() != ".obj":
        return load_scene_or_obj(path)
    open_file(path).close()
    return Scene(path=path.resolve(), objects=[SceneObject(name=path.stem, mesh=path.resolve())])


def planned_draws(scene: Scene) -> list:
    """What compiling for a scene's draws needs to know of them before its meshes are
    read: each object's texture filter, and the light marker's (unlit)."""
    plans = [PlannedDraw(o.filter, False) for o in scene.objects]
    return plans + ([PlannedDraw(MARKER_FILTER, True)] if scene.light.marker is not None else [])


def scene_from_obj(path, mesh=None) -> Scene:
    """A one-model scene: the camera frames the model's bounding sphere, and the light
    sits above and beside the camera."""
    from softxenon.obj import load_obj

    path = Path(path).resolve()
    loaded = {}
    if mesh is None:
        stamp = file_stamp(path)  # before reading: a change while it is read shows later
        mesh = load_obj(path)
        loaded[path] = (stamp, mesh)
    p = mesh.vertices[:, :3].astype(np.float64)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) == 0:
        centre, radius = np.zeros(3), 1.0
    else:
        lo, hi = p.min(axis=0), p.max(axis=0)
        centre = (lo + hi) / 2
        radius = max(float(np.linalg.norm(p - centre, axis=1).max()), 1e-6)
    fov = 45.0
    dist = radius / math.sin(math.radians(fov) / 2) * 1.05
    direction = np.array([0.0, 0.35, 1.0]) / np.linalg.norm([0.0, 0.35, 1.0])
    eye = centre + direction * dist
    light = eye + np.array([0.6, 0.8, 0.0]) * dist
    return Scene(
        path=path,
        camera=Camera(position=tuple(eye), target=tuple(centre), fov=fov,
                      near=dist / 100.0, far=dist + 3.0 * radius),
        light=Light(position=tuple(light)),
        objects=[SceneObject(name=path.stem, mesh=path)],
        loaded=loaded,
    )


def load_scene_or_obj(path=None) -> Scene:
    """The bundled Xenon scene when ``path`` is None; an OBJ file makes a one-model scene."""
    if path is None:
        return load_scene(DEFAULT_SCENE)
    path = Path(path)
    if path.suffix.lower() == ".obj":
        return scene_from_obj(path)
    return load_scene(path)


# --- the draw list ------------------------------------------------------------------------

@dataclass
class Draw:
    """One draw call: a part of one object's mesh with one material and one texture."""
    name: str
    vertices: np.ndarray   # float32 (N, 8): x y z, u v, nx ny nz (the ones this part uses)
    indices: np.ndarray    # uint32 (3T,): this part's triangles, indexing ``vertices``
    model: np.ndarray      # float64 (4, 4)
    material: MaterialParams
    texture: np.ndarray    # uint8 (H, W, 4), row 0 = v = 0 (see softxenon.textures)
    filter: str            # "nearest" | "linear" | "mipmap"
    unlit: bool = False    # the light's marker: drawn in ``colour``, no lighting
    colour: tuple = (1.0, 1.0, 1.0)
    object: str = ""       # the scene object's name (its draws share it), for the pixel history
    first_triangle: int = 0  # this part's first triangle in the object's mesh


PlannedDraw = namedtuple("PlannedDraw", "filter unlit")  # planned_draws: a Draw's filter and unlit
MARKER_FILTER = "nearest"  # the light marker's texture filter (it has no texture)


def file_stamp(path) -> tuple | None:
    """(size, modification time in ns) of a file, None if there is none: while it stays
    the same, a mesh read from the file is taken to be the file's."""
    try:
        st = Path(path).stat()
    except OSError:
        return None
    return st.st_size, st.st_mtime_ns


class ResourceCache:
    """Meshes and textures by path, so a viewer re-preparing a scene reads nothing twice.
    A mesh is kept while its file keeps its size and modification time (file_stamp);
    one put in ``meshes`` by hand is kept as it is."""

    def __init__(self):
        self.meshes, self.textures = {}, {}
        self._stamps = {}  # path -> file_stamp when its mesh was read

    def mesh(self, path, loaded: dict | None = None):
        """The mesh of an OBJ file: cached, else one of ``loaded`` (path -> (stamp, mesh),
        Scene.loaded) if the file has not changed since, else read now."""
        from softxenon.obj import load_obj
        stamp = file_stamp(path)
        if path in self.meshes and self._stamps.get(path, stamp) == stamp:
            return self.meshes[path]
        found = (loaded or {}).get(path)
        if found is not None and stamp is not None and found[0] == stamp:
            self.meshes[path] = found[1]
        else:
            self.meshes[path] = load_obj(path)
        self._stamps[path] = stamp
        return self.meshes[path]

    def texture(self, path):
        from softxenon.textures import WHITE_TEXTURE, load_texture
        if path is None:
            return WHITE_TEXTURE
        if path not in self.textures:
            self.textures[path] = load_texture(path)
        return self.textures[path]


def part_arrays(mesh, first: int, count: int):
    """The vertices and indices of one part of a mesh (indices first..first+count), with
    only the vertices the part uses, in the mesh's order.  The parts of an OBJ share one
    vertex array; drawn as it is, every part would run the vertex shader over all of it.  A GPU's
    post-transform cache shades only what is referenced; this does the same, once, at load.
    The triangles and their vertices are unchanged, and so is the image."""
    key = (first, count)
    memo = mesh.part_cache
    if key not in memo:
        idx = mesh.indices[first:first + count]
        used = np.zeros(len(mesh.vertices), bool)
        used[idx] = True
        if used.all():  # the part uses all of them
            memo[key] = (mesh.vertices, idx)
        else:  # renumbered in the mesh's order: the rank of each used vertex
            rank = np.cumsum(used, dtype=np.int64) - 1
            memo[key] = (mesh.vertices[used], rank[idx].astype(np.uint32))
    return memo[key]


def prepare(scene: Scene, cache: ResourceCache | None = None) -> list[Draw]:
    """Load every mesh and texture the scene names and return its draw calls in order:
    the objects as listed (each split by material), then the light's marker."""
    cache = cache or ResourceCache()
    draws = []
    for obj in scene.objects:
        mesh = cache.mesh(obj.mesh, scene.loaded)
        model = obj.model_matrix()
        for part in mesh.parts:
            if part.count == 0:
                continue
            mtl = mesh.materials.get(part.material) if part.material else None
            if obj.material is not None:
                material = obj.material
            elif mtl is not None:
                material = MaterialParams(tuple(mtl.ambient), tuple(mtl.diffuse), tuple(mtl.specular), float(mtl.shininess))
            else:
                material = MaterialParams()
            tex_path = obj.texture or (mtl.texture if mtl is not None else None)
            try:
                texture = cache.texture(tex_path)
            except TextureError as exc:
                if obj.texture is not None:
                    raise  # the scene file names it: the user's own mistake, an error
                # An MTL's map_Kd that is missing or unreadable (common in downloaded
                # models): draw untextured (white) and say so, once (docs/robustness.md).
                from softxenon.textures import WHITE_TEXTURE
                if not any(str(tex_path) in w for w in mesh.warnings):  # loader: "not found"
                    mesh.warnings.append(f"{exc}; material {mtl.name!r} is drawn untextured")
                cache.textures[tex_path] = texture = WHITE_TEXTURE
            vertices, indices = part_arrays(mesh, part.first, part.count)
            draws.append(Draw(
                name=f"{obj.name}/{part.name}" if part.name else obj.name,
                vertices=vertices,
                indices=indices,
                model=model,
                material=material,
                texture=texture,
                filter=obj.filter,
                object=obj.name,
                first_triangle=part.first // 3,
            ))
    marker = scene.light.marker
    if marker is not None:
        mesh = cache.mesh(marker, scene.loaded)
        draws.append(Draw(
            name="light", vertices=mesh.vertices, indices=mesh.indices,
            model=transforms.translate(scene.light.position), material=MaterialParams(),
            texture=cache.texture(None), filter=MARKER_FILTER, unlit=True,
            colour=tuple(scene.light.diffuse), object="light",
        ))
    return draws
