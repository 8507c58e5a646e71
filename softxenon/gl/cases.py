"""The reference cases (reference/cases.toml): scenes, with overrides, that the CPU
pipeline is checked against the committed OpenGL images of.

Each ``[[cases]]`` table::

    name     = "xenon_side_phong"            # also the image's file name: <name>.png
    scene    = "assets/xenon/scene.toml"     # repo-relative .toml or .obj
    size     = [640, 480]                    # default: [defaults] size
    shading  = "phong"                       # default: the scene's
    camera   = { position = [..], target = [..], up = [..], fov = .., near = .., far = .. }
    light    = { position = [..], ambient = [..], diffuse = [..], specular = [..] }
    filter   = "nearest"                     # every object's texture filter
    texture  = "tests/data/models/spot/spot_texture.png"  # every object's texture
    material = { shininess = 500.0, ... }    # every object's material (missing keys: the
                                             # object's own values, else the defaults)
    background = [r, g, b]
    note     = "what the case is for"
    tolerance = { frac_over_2 = 0.001, coverage = 0.0005, psnr = 45.0 }  # default: [defaults]
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from softxenon import scene as scenes
from softxenon.errors import SceneError

REPO = Path(__file__).resolve().parents[2]
REFERENCE_DIR = REPO / "reference"
CASES_FILE = REFERENCE_DIR / "cases.toml"
DEFAULT_TOLERANCE = {"frac_over_2": 0.001, "coverage": 0.0005, "psnr": 45.0}
GL_REPRODUCE_LEVELS = 1  # re-rendering through OpenGL reproduces the committed image within this


@dataclass
class Case:
    name: str
    scene_path: str
    size: tuple
    shading: str | None = None
    camera: dict = field(default_factory=dict)
    light: dict = field(default_factory=dict)
    filter: str | None = None
    texture: str | None = None
    material: dict = field(default_factory=dict)
    background: tuple | None = None
    note: str = ""
    tolerance: dict = field(default_factory=lambda: dict(DEFAULT_TOLERANCE))

    @property
    def image_path(self) -> Path:
        return REFERENCE_DIR / f"{self.name}.png"

    def scene(self) -> scenes.Scene:
        s = scenes.load_scene_or_obj(resolve(self.scene_path))
        s = s.with_options(size=self.size, shading=self.shading)
        if self.camera:
            s.camera = replace(s.camera, **{k: _value(v) for k, v in self.camera.items()})
        if self.light:
            s.light = replace(s.light, **{k: _value(v) for k, v in self.light.items()})
        if self.background is not None:
            s.background = tuple(float(c) for c in self.background)
        objects = []
        for obj in s.objects:
            changes = {}
            if self.filter:
                changes["filter"] = self.filter
            if self.texture:
                changes["texture"] = resolve(self.texture)
            if self.material:
                base = obj.material or scenes.MaterialParams()
                changes["material"] = replace(base, **{k: _value(v) for k, v in self.material.items()})
            objects.append(replace(obj, **changes))
        s.objects = objects
        return s


def _value(v):
    return tuple(float(x) for x in v) if isinstance(v, list) else v


def resolve(path: str) -> Path:
    return REPO / path


def load_cases(path=CASES_FILE) -> list[Case]:
    data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    defaults = data.get("defaults", {})
    size = tuple(defaults.get("size", (640, 480)))
    tol = dict(DEFAULT_TOLERANCE, **defaults.get("tolerance", {}))
    known = {"name", "scene", "size", "shading", "camera", "light", "filter", "texture", "material",
             "background", "note", "tolerance"}
    cases, names = [], set()
    for t in data.get("cases", []):
        unknown = set(t) - known
        if unknown or "name" not in t or "scene" not in t:
            raise SceneError(f"{path}: case {t.get('name', '?')}: needs name and scene; "
                             f"unknown keys: {sorted(unknown)}")
        if t["name"] in names:
            raise SceneError(f"{path}: case {t['name']} appears twice")
        names.add(t["name"])
        cases.append(Case(
            name=t["name"], scene_path=t["scene"], size=tuple(t.get("size", size)),
            shading=t.get("shading"), camera=t.get("camera", {}), light=t.get("light", {}),
            filter=t.get("filter"), texture=t.get("texture"), material=t.get("material", {}),
            background=tuple(t["background"]) if "background" in t else None, note=t.get("note", ""),
            tolerance=dict(tol, **t.get("tolerance", {})),
        ))
    return cases
