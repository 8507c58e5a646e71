"""Shaders: plain Python functions that numba compiles, and the uniforms they read.

A shader program is a pair of functions and its named varyings (see phong.py for the
smallest complete one)::

    Out = varyings(uv=2, colour=3)      # what the vertex shader passes on, by name

    def my_vertex(vertex, u):           # once per unique vertex
        # vertex: a tuple of the 8 float32 of the VBO (x y z, u v, nx ny nz); u: Uniforms
        return (x, y, z, w), Out(uv=uv_of(vertex), colour=(r, g, b))   # gl_Position, varyings

    def my_fragment(v, duv, u, tex):    # once per visible pixel
        # v: the interpolated varyings by name (v.uv, v.colour); duv: screen derivatives
        # of v.uv, for texture()
        return (r, g, b)                # FragColor, floats in [0, 1]

``ShaderProgram("mine", my_vertex, my_fragment, Out)`` makes it usable wherever a
built-in one is (``varyings=(("uv", 2), ("colour", 3))`` names them as well).  Every
program has a ``uv`` of 2 floats: the rasterizer takes the texture's derivatives from it.
Uniforms are arguments, never globals: numba freezes globals into the compiled code.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections import namedtuple
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from softxenon import transforms
from softxenon.errors import SoftxenonError

# Everything a shader can read.  Vectors are tuples of 3 float32 (GLSL's vec3; see glsl.py)
# and the shininess a float32; matrices are float64 arrays.
Uniforms = namedtuple("Uniforms", [
    "model",           # 4x4: model -> world
    "mvp",             # 4x4: projection * view * model
    "normal_matrix",   # 3x3: inverse-transpose of model's 3x3
    "view_position",   # the camera, world space
    "light_position",  # the point light, world space
    "light_ambient",   # La
    "light_diffuse",   # Ld
    "light_specular",  # Ls
    "ambient",         # Ka, the material's coefficients
    "diffuse",         # Kd
    "specular",        # Ks
    "shininess",
    "colour",          # a flat colour (the unlit marker's)
])


def _vec3(v):
    try:
        return _float32_vec3(v)
    except TypeError:  # unhashable (an array): by value
        return _float32_vec3(tuple(float(c) for c in v))


@lru_cache(maxsize=4096)  # a frame's draws share the light's and the camera's vectors
def _float32_vec3(v):
    """GLSL's vec3: float32.  A value beyond float32's range becomes inf, as in GL."""
    with np.errstate(over="ignore"):
        return (np.float32(v[0]), np.float32(v[1]), np.float32(v[2]))


_normal_matrices = {}  # model matrix bytes -> its normal matrix: a frame's draws repeat them


def _normal_matrix(model):
    key = model.tobytes()
    m = _normal_matrices.get(key)
    if m is None:
        if len(_normal_matrices) > 4096:  # a long animation: start over
            _normal_matrices.clear()
        m = _normal_matrices[key] = np.ascontiguousarray(transforms.normal_matrix(model))
    return m  # shared by every draw with this model: read it, do not write it


def make_uniforms(model, view, projection, camera_position, light, material, colour=(1.0, 1.0, 1.0)):
    """Uniforms for one draw.  ``light`` has position/ambient/diffuse/specular, ``material``
    ambient/diffuse/specular/shininess (softxenon.scene.Light and MaterialParams)."""
    model = np.ascontiguousarray(model, dtype=np.float64)
    return Uniforms(
        model=model,
        mvp=np.ascontiguousarray(projection @ view @ model),
        normal_matrix=_normal_matrix(model),
        view_position=_vec3(camera_position),
        light_position=_vec3(light.position),
        light_ambient=_vec3(light.ambient),
        light_diffuse=_vec3(light.diffuse),
        light_specular=_vec3(light.specular),
        ambient=_vec3(material.ambient),
        diffuse=_vec3(material.diffuse),
        specular=_vec3(material.specular),
        shininess=_vec3((material.shininess,) * 3)[0],  # cached like the vectors
        colour=_vec3(colour),
    )


def varyings(**widths):
    """The named varyings of a shader program, e.g. ``varyings(uv=2, normal=3)``: a
    namedtuple class whose fields hold that many floats each (GLSL's vec2, vec3, ...).
    The vertex shader returns one; the fragment shader reads them by name."""
    cls = namedtuple("Varyings", list(widths))
    cls.widths = tuple(int(w) for w in widths.values())
    return cls


@dataclass(frozen=True)
class ShaderProgram:
    name: str
    vertex: object    # def vertex(vertex, u) -> ((x, y, z, w), varyings)
    fragment: object  # def fragment(v, duv, u, tex) -> (r, g, b)
    varyings: object  # a varyings(...) class, or ((name, width), ...) pairs

    def __post_init__(self):
        v = self.varyings
        if not hasattr(v, "widths"):
            try:
                v = varyings(**{str(n): int(w) for n, w in v})
            except (TypeError, ValueError):
                raise SoftxenonError(f"shader program {self.name!r}: varyings must be varyings(name=width, ...) "
                                     f"or (name, width) pairs, not {self.varyings!r}") from None
            object.__setattr__(self, "varyings", v)
        widths = dict(zip(v._fields, v.widths))
        if widths.get("uv") != 2:
            raise SoftxenonError(f"shader program {self.name!r}: needs a varying uv of 2 floats "
                                 "(the texture's derivatives come from it)")
        if any(w < 1 for w in v.widths):
            raise SoftxenonError(f"shader program {self.name!r}: every varying needs at least 1 float")

    @property
    def layout(self) -> list:
        """(name, first column, width) of each varying in the rasterizer's per-vertex rows:
        uv first (its columns 0-1 give the mip level), then the others in their order."""
        named = sorted(zip(self.varyings._fields, self.varyings.widths), key=lambda nw: nw[0] != "uv")
        columns, at = [], 0
        for name, width in named:
            columns.append((name, at, width))
            at += width
        return columns

    @property
    def floats(self) -> int:
        """Floats per vertex for all the varyings."""
        return sum(self.varyings.widths)


def _builtin(name):
    module = importlib.import_module(f"softxenon.shaders.{name}")
    return ShaderProgram(name, getattr(module, f"{name}_vertex"), getattr(module, f"{name}_fragment"),
                         module.Varyings)


PHONG = _builtin("phong")
GOURAUD = _builtin("gouraud")
UNLIT = _builtin("unlit")
BUILTIN = {"phong": PHONG, "gouraud": GOURAUD}


def load_program(spec: str) -> ShaderProgram:
    """A shader program from the command line: a built-in name ("phong", "gouraud"), or
    ``module:NAME`` / ``path/to/file.py:NAME`` where the module defines either a
    ShaderProgram called NAME, or NAME_vertex, NAME_fragment and Varyings."""
    if spec in BUILTIN:
        return BUILTIN[spec]
    if ":" not in spec:
        raise SoftxenonError(f"shader {spec!r}: use phong, gouraud, module:name or file.py:name")
    where, name = spec.rsplit(":", 1)
    try:
        if where.endswith(".py"):
            path = Path(where).resolve()
            if not path.is_file():
                raise SoftxenonError(f"shader {spec!r}: file not found: {path}")
            # importable by name, so a compiled program can import it again next run
            if str(path.parent) not in sys.path:
                sys.path.insert(0, str(path.parent))
            module = importlib.import_module(path.stem)
        else:
            module = importlib.import_module(where)
    except SoftxenonError:
        raise
    except Exception as exc:  # a user's module: any error in it is theirs to see
        raise SoftxenonError(f"shader {spec!r}: cannot import {where}: {exc}") from None
    found = getattr(module, name, None)
    if isinstance(found, ShaderProgram):
        return found
    vs, fs = getattr(module, f"{name}_vertex", None), getattr(module, f"{name}_fragment", None)
    if vs is None or fs is None:
        raise SoftxenonError(f"shader {spec!r}: {where} defines neither a ShaderProgram {name} "
                             f"nor {name}_vertex and {name}_fragment")
    if not hasattr(module, "Varyings"):
        raise SoftxenonError(f"shader {spec!r}: {where} defines {name}_vertex and {name}_fragment but no "
                             "Varyings = varyings(uv=2, ...)")
    return ShaderProgram(name, vs, fs, module.Varyings)
