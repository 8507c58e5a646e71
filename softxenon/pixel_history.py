"""Pixel history: every fragment that covered one pixel, in draw order, whether it passed
the depth test, and how the last one to pass got the pixel's colour.  ``softxenon
inspect`` prints it; a click in the viewer shows it beside the pixel.

A debug path beside the pipeline, run only when asked; a frame never goes through it.
For each draw of the frame it runs the pipeline's own stages 1-3 (pipeline.vertex_stage,
clip_stage, setup_stage: the kernels a frame runs), then works out in Python, for the
one pixel centre, what stage 4 computes there:

    coverage    the int64 edge functions and the fill rule (rasterize.edge_functions,
                conventions.is_top_left), and the row span the raster loop walks
    depth       rounded to float32 as rasterize_depth rounds it, tested with GL_LESS
                against the depth the earlier fragments left, in draw order
    weights     the perspective-correct barycentrics of interpolate_fragments

The winner's colour is then shaded again by the program's own compiled shading pass
(kernel_template.draw_triangles) on that one fragment: it is the image's pixel.  Its
varyings, lighting terms (shaders/lighting.py), texel and level of detail
(raster/texture.py) are evaluated by the shaders' functions, called from Python.

A clipped triangle becomes several in the clip stage; each fragment is reported with the
mesh triangle it came from, and barycentrics over that triangle's three vertices.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from softxenon import scene as scenes
from softxenon.errors import SoftxenonError
from softxenon.raster import program as programs
from softxenon.raster.bands import ALL_BANDS, BANDS, Bins, band_layout
from softxenon.raster.clip import MAX_POLY, N_PLANES, NON_FINITE, clip_mesh
from softxenon.raster.conventions import DEPTH_CLEAR, GUARD_BAND, HALF_PIXEL, SUBPIXEL, SUBPIXEL_BITS, W_EPSILON
from softxenon.raster.frame import Workers
from softxenon.raster.framebuffer import Planes
from softxenon.raster.jit import njit
from softxenon.raster.pipeline import Buffers, Draw, DrawStats, clip_stage, draw_code, setup_stage, vertex_stage
from softxenon.raster.rasterize import row_span, span_reciprocals
from softxenon.raster.setup import CULL_BACK, CULL_NONE
from softxenon.raster.texture import level_of_detail, texture
from softxenon.shaders import BUILTIN, GOURAUD, PHONG, UNLIT, make_uniforms
from softxenon.shaders.glsl import mat3_mul, mat4_mul, normal_of, normalize, position_of
from softxenon.shaders.lighting import ambient_term, diffuse_term, light_direction, specular_term, view_direction

FIRST_TAG = 1  # the first tag of the one-fragment shading pass's draw (any will do but 0)


@dataclass
class Fragment:
    """One fragment that covered the pixel."""
    object: str                # the scene object's name
    part: str                  # the draw's name: object/part for a mesh of several materials
    triangle: int              # the triangle's index in the object's mesh
    barycentrics: tuple        # perspective-correct weights of its 3 vertices, in index order
    depth: float               # window depth, as the depth buffer holds it (float32)
    depth_test: str            # "pass" or "fail", against the depth buffer when it was drawn
    draw: int = field(default=0, repr=False)    # where it is in the frame: the draw's number
    setup: int = field(default=0, repr=False)   # and its set-up triangle's
    weights: tuple = field(default=(), repr=False)  # the rasterizer's weights, over the set-up triangle


@dataclass
class Winner:
    """The last fragment that passed: the one whose colour is in the image."""
    object: str
    part: str
    triangle: int
    varyings: dict             # name -> the interpolated values
    ambient: tuple | None      # the lighting terms at the pixel (None: an unlit program)
    diffuse: tuple | None
    specular: tuple | None
    texel: tuple | None        # texture(tex, uv, duv), as the shader reads it
    mip_level: float | None    # the level of detail lambda the texel was filtered at
    colour: tuple              # 0-255: the shading pass run again on this fragment


@dataclass
class PixelHistory:
    pixel: tuple               # (x, y) from the top-left, as in the PNG
    size: tuple                # the image's (width, height)
    shading: str               # the program's name
    fragments: list
    winner: Winner | None
    image_colour: tuple
    reference_colour: tuple | None = None
    terms_colour: tuple | None = None  # 0-255 from the terms: (ambient + diffuse + specular) * texel

    def to_dict(self) -> dict:
        w = self.winner
        winner = None if w is None else {
            "object": w.object, "part": w.part, "triangle": w.triangle,
            "varyings": {k: _floats(v) for k, v in w.varyings.items()},
            "ambient": _floats(w.ambient), "diffuse": _floats(w.diffuse), "specular": _floats(w.specular),
            "texel": _floats(w.texel), "mip_level": None if w.mip_level is None else round(float(w.mip_level), 6),
            "colour": list(w.colour), "terms_colour": _ints(self.terms_colour)}
        return {
            "pixel": list(self.pixel), "size": list(self.size), "shading": self.shading,
            "fragments": [{"object": f.object, "part": f.part, "triangle": f.triangle,
                           "barycentrics": _floats(f.barycentrics), "depth": float(f.depth),
                           "depth_test": f.depth_test} for f in self.fragments],
            "winner": winner, "image_colour": list(self.image_colour),
            "reference_colour": _ints(self.reference_colour),
            "reference_difference": _ints(None if self.reference_colour is None else
                                          np.subtract(self.reference_colour, self.image_colour)),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict())


def _floats(v):
    return None if v is None else [round(float(x), 6) for x in v]


def _ints(v):
    return None if v is None else [int(x) for x in v]


# --- the history ------------------------------------------------------------------------

def pixel_history(scene: scenes.Scene, x: int, y: int, program=None, cull_back=False, reference=True,
                  renderer=None, draws=None, image=None) -> PixelHistory:
    """The history of pixel (x, y) (from the top-left) of ``scene`` rendered with
    ``program`` (default: the scene's shading).  ``renderer``, ``draws`` and ``image``:
    a Renderer and the draw list of a frame it rendered, and that frame (top-down RGB),
    to look into instead of rendering one here (the viewer's).  ``reference``: also the
    OpenGL reference's colour of the pixel, where there is OpenGL."""
    from softxenon.render import Renderer

    width, height = scene.size
    if not (0 <= x < width and 0 <= y < height):
        raise SoftxenonError(f"pixel {x},{y} is outside the {width}x{height} image "
                             f"(x from 0 to {width - 1}, y from 0 to {height - 1})")
    program = program or BUILTIN[scene.shading]
    renderer = renderer or Renderer()
    draws = scenes.prepare(scene, renderer.resources) if draws is None else draws
    if image is None:
        image = renderer.render(scene, program=program, cull_back=cull_back, draws=draws)
    px, py = x, height - 1 - y  # window coordinates: row 0 is the bottom
    frame = frame_geometry(scene, program, draws, renderer, CULL_BACK if cull_back else CULL_NONE)
    fragments = covering_fragments(frame, px, py)
    passed = [f for f in fragments if f.depth_test == "pass"]
    history = PixelHistory((x, y), (width, height), program.name, fragments, None,
                           tuple(int(c) for c in image[y, x]))
    if passed:
        history.winner, history.terms_colour = explain(frame[passed[-1].draw], passed[-1], px, py, (width, height))
    if reference and program is BUILTIN[scene.shading]:  # what the GL renderer draws
        history.reference_colour = reference_colour(scene, draws, x, y, cull_back)
    return history


@dataclass
class DrawGeometry:
    """One draw of the frame through stages 1-3, and where its set-up triangles came from."""
    draw: scenes.Draw
    program: object
    stage: Draw                # the pipeline's Draw after setup_stage
    source: np.ndarray         # int64 (kept,): each set-up triangle's index in the draw's index buffer
    row: np.ndarray            # int64 (kept,): and the clip stage's triangle it is
    swapped: np.ndarray        # bool (kept,): setup swapped its vertices 1 and 2
    clipped: dict              # clip-stage triangle -> (3, 3) weights of its vertices over its source's

    def corners(self, t) -> np.ndarray:
        """(3, 3): set-up triangle t's vertices' weights over its source triangle's vertices
        (row k: its vertex k; column j: the source's vertex j, in index order)."""
        c = self.clipped.get(int(self.row[t]), np.eye(3))
        return c[[0, 2, 1]] if self.swapped[t] else c


def frame_geometry(scene, program, draws, renderer, cull) -> list:
    """Stages 1-3 of every draw of a frame of ``scene``, with the uniforms and textures
    Renderer gives them."""
    width, height = scene.size
    cam = scene.camera
    view, projection = cam.view_matrix(), cam.projection_matrix(width / height)
    workers = Workers(1)
    out = []
    for d in draws:
        p = UNLIT if d.unlit else program
        u = make_uniforms(d.model, view, projection, cam.position, scene.light, d.material, d.colour)
        stage = Draw(programs.link(p), u, renderer.texture(d.texture, d.filter), d.vertices, d.indices, cull,
                     p.floats, Buffers(), DrawStats(vertices=d.vertices.shape[0],
                                                    triangles_in=d.indices.shape[0] // 3))
        if stage.stats.vertices == 0 or stage.stats.triangles_in == 0:
            continue
        stage.code = draw_code(stage, None)
        vertex_stage(stage, workers)
        clip_stage(stage)
        rows = stage.tris[:stage.stats.triangles_clipped].copy()  # setup compacts them in place
        setup_stage(stage, width, height)
        source, clipped = clip_sources(stage, rows)
        row, swapped = setup_rows(stage, rows, width, height)
        out.append(DrawGeometry(d, p, stage, source[row], row, swapped, clipped))
    return out


def clip_sources(d: Draw, rows: np.ndarray):
    """For each triangle the clip stage made (``rows``, its vertex indices), the index of
    the triangle it came from; and, for those clipping made, their vertices' weights over
    that triangle's vertices.  The clip stage's choices are made again: outcodes (as
    clip.outcode) for the triangles it passes on or drops, and clip_triangles itself on
    each clipped one alone, with the identity as its varyings, which it interpolates into
    the new vertices' weights."""
    n = d.vertices.shape[0]
    tri = d.indices[:d.indices.shape[0] // 3 * 3].reshape(-1, 3).astype(np.int64)
    valid = (tri < n).all(axis=1)
    x, y, z, w = d.clip[:n].T
    g = GUARD_BAND
    outside = np.stack([z + w, w - z, g * w - x, g * w + x, g * w - y, g * w + y, w - W_EPSILON], axis=1) < 0.0
    codes = (outside * (1 << np.arange(outside.shape[1]))).sum(axis=1)
    codes = np.where(np.isfinite(d.clip[:n]).all(axis=1), codes, NON_FINITE)
    c = codes[np.where(valid[:, None], tri, 0)]
    dropped = ~valid | (((c[:, 0] | c[:, 1] | c[:, 2]) & NON_FINITE) != 0) | ((c[:, 0] & c[:, 1] & c[:, 2]) != 0)
    inside = ~dropped & ((c[:, 0] | c[:, 1] | c[:, 2]) == 0)
    counts = inside.astype(np.int64)
    made = {}  # clipped triangle -> its local triangles' corner weights
    for t in np.flatnonzero(~dropped & ~inside):
        made[t] = clip_alone(d, tri[t])
        counts[t] = len(made[t])
    source = np.repeat(np.arange(len(tri)), counts)
    if len(source) != len(rows):
        raise RuntimeError(f"pixel history: {len(source)} triangles out of clipping, the clip stage made {len(rows)}")
    passed = inside[source]
    same = np.array_equal(rows[passed], tri[source[passed]])
    starts = np.cumsum(counts) - counts
    clipped = {}
    for t, local in made.items():
        for r, weights in enumerate(local, start=starts[t]):
            clipped[int(r)] = weights
            kept = rows[r] < n  # the original vertices it kept are the ones its weights point at
            same &= np.array_equal((weights @ tri[t])[kept], rows[r][kept])
    if not same:
        raise RuntimeError("pixel history: the clip stage's triangles are not the ones expected")
    return source, clipped


def clip_alone(d: Draw, corners) -> np.ndarray:
    """The triangles clipping makes of one triangle (its 3 vertex indices): (k, 3, 3), each
    new triangle's vertices' weights over the original three."""
    room = 3 + 2 * N_PLANES  # each plane adds at most two vertices
    clip = np.zeros((room, 4))
    clip[:3] = d.clip[corners]
    weights = np.zeros((room, 3), np.float32)
    weights[:3] = np.eye(3)
    tris = np.zeros((MAX_POLY, 3), np.int32)  # a fan of at most MAX_POLY - 2
    n_tris, _ = clip_mesh(np.arange(3, dtype=d.indices.dtype), 3, clip, weights, tris)
    if n_tris < 0:
        raise RuntimeError("pixel history: clipping one triangle needed more room than it can")
    return weights[tris[:n_tris]].astype(np.float64)


def setup_rows(d: Draw, rows, width, height):
    """Which of the clip stage's triangles (``rows``) setup kept, in order, as
    setup.setup_triangles chooses them (zero area, back faces when culling, no pixel
    centre in the box), and whether it swapped their vertices 1 and 2."""
    xy = d.triangles.win_xy[rows].astype(np.int64)  # (T, 3, 2)
    x0, y0, x1, y1, x2, y2 = xy[:, 0, 0], xy[:, 0, 1], xy[:, 1, 0], xy[:, 1, 1], xy[:, 2, 0], xy[:, 2, 1]
    area2 = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    keep = (area2 != 0) & ~((area2 < 0) & (d.cull == CULL_BACK))
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    first = np.maximum((lo - HALF_PIXEL + SUBPIXEL - 1) >> SUBPIXEL_BITS, 0)
    last = np.minimum((hi - HALF_PIXEL) >> SUBPIXEL_BITS, [width - 1, height - 1])
    keep &= (first <= last).all(axis=1)
    swap = area2 < 0
    vid = np.take_along_axis(rows, np.where(swap[:, None], [0, 2, 1], [0, 1, 2]), axis=1)[keep]
    if len(vid) != d.kept or not np.array_equal(vid, d.triangles.vid[:d.kept]):
        raise RuntimeError("pixel history: the set-up triangles are not the ones expected")
    return np.flatnonzero(keep), swap[keep]


def covering_fragments(frame, px, py) -> list:
    """Every fragment at window pixel (px, py), in draw order, with its depth test
    against the depth left by the ones before it."""
    fragments = []
    depth = np.float32(DEPTH_CLEAR)
    for k, g in enumerate(frame):
        tris = g.stage.triangles
        box = tris.bbox[:tris.kept]
        for t in np.flatnonzero((box[:, 0] <= px) & (px <= box[:, 2]) & (box[:, 1] <= py) & (py <= box[:, 3])):
            hit = fragment_at(tris, int(t), px, py)
            if hit is None:
                continue
            z, weights = hit
            passes = z < depth  # GL_LESS
            depth = z if passes else depth
            d = g.draw
            fragments.append(Fragment(d.object or d.name, d.name, d.first_triangle + int(g.source[t]),
                                      tuple(np.asarray(weights, np.float64) @ g.corners(t)), float(z),
                                      "pass" if passes else "fail", k, int(t), weights))
    return fragments


def fragment_at(tris, t, px, py):
    """(depth, weights) of set-up triangle t at the centre of pixel (px, py), or None when
    the pixel is not its.  The arithmetic of rasterize_depth (depth) and
    interpolate_fragments (weights), operation for operation, in the same precisions
    (the kernel fuses the weights' multiply-adds: they may differ in the last bit)."""
    vid = tris.vid[t]
    (x0, y0), (x1, y1), (x2, y2) = (tuple(int(c) for c in tris.win_xy[i]) for i in vid)
    a = (y1 - y2, y2 - y0, y0 - y1)  # edge k is opposite vertex k: E_k = a_k (x - .) + b_k (y - .)
    b = (x2 - x1, x0 - x2, x1 - x0)
    bias = tuple(0 if (ak > 0 or (ak == 0 and bk > 0)) else -1 for ak, bk in zip(a, b))  # is_top_left(b, -a)
    bx0, bx1 = int(tris.bbox[t, 0]), int(tris.bbox[t, 2])

    def edges(qx, qy):  # the three edge functions at the centre of pixel (qx, qy)
        cx, cy = qx * SUBPIXEL + HALF_PIXEL, qy * SUBPIXEL + HALF_PIXEL
        return (a[0] * (cx - x1) + b[0] * (cy - y1), a[1] * (cx - x2) + b[1] * (cy - y2),
                a[2] * (cx - x0) + b[2] * (cy - y0))

    e = edges(px, py)
    if not all(ek + bk >= 0 for ek, bk in zip(e, bias)):
        return None
    start = edges(bx0, py)  # the row as the raster loop walks it: from the box's left
    steps = tuple(ak * SUBPIXEL for ak in a)
    lo, hi = row_span(*(s + bk for s, bk in zip(start, bias)), *steps, span_reciprocals(*map(float, steps)),
                      bx1 - bx0 + 1)
    if not lo <= px - bx0 < hi:
        return None
    inv_area = 1.0 / sum(e)
    z0, z1, z2 = (float(tris.win_z[i]) for i in vid)
    c0, c1 = (z0 - z2) * inv_area, (z1 - z2) * inv_area
    zs = float(a[0] * SUBPIXEL) * c0 + float(a[1] * SUBPIXEL) * c1
    zr = z2 + float(start[0]) * c0 + float(start[1]) * c1  # at the box's left
    z = np.float32(zr + zs * (px - bx0))
    planes = perspective_planes(tris, t)
    dx, dy = np.float32(px - bx0), np.float32(py - int(tris.bbox[t, 1]))
    q = [c + x * dx + y * dy for c, x, y in planes]
    s = np.float32(1.0) / (q[0] + q[1] + q[2])
    return z, tuple(qk * s for qk in q)


def perspective_planes(tris, t):
    """rasterize.perspective_planes as float32, for plain Python: the planes of l_k / w_k
    from the centre of the box's bottom-left pixel."""
    vid = tris.vid[t]
    (x0, y0), (x1, y1), (x2, y2) = (tuple(int(c) for c in tris.win_xy[i]) for i in vid)
    cx, cy = int(tris.bbox[t, 0]) * SUBPIXEL + HALF_PIXEL, int(tris.bbox[t, 1]) * SUBPIXEL + HALF_PIXEL
    a = (y1 - y2, y2 - y0, y0 - y1)
    b = (x2 - x1, x0 - x2, x1 - x0)
    e = (a[0] * (cx - x1) + b[0] * (cy - y1), a[1] * (cx - x2) + b[1] * (cy - y2), a[2] * (cx - x0) + b[2] * (cy - y0))
    inv_area = 1.0 / sum(e)
    return [tuple(np.float32(v * float(tris.win_iw[i]) * inv_area) for v in (ek, ak * SUBPIXEL, bk * SUBPIXEL))
            for ek, ak, bk, i in zip(e, a, b, vid)]


# --- the winner -------------------------------------------------------------------------

def explain(g: DrawGeometry, f: Fragment, px, py, size):
    """The winner's varyings, lighting terms, texel and colour; and the colour its terms
    make, 0-255 (None for an unlit program)."""
    d = g.stage
    tris, u, tex = d.triangles, d.uniforms, d.texture
    vid = tris.vid[f.setup]
    rows = tris.varyings[vid]  # (3, V) float32
    w = np.array(f.weights, np.float32)
    frag = w[0] * rows[0] + w[1] * rows[1] + w[2] * rows[2]  # float32, as interpolate_varyings
    varyings = {name: tuple(frag[at:at + width]) for name, at, width in g.program.layout}
    uv = (np.float32(frag[0]), np.float32(frag[1]))
    colour = shade_again(g, f.setup, px, py, size)
    if g.program is UNLIT:
        return Winner(f.object, f.part, f.triangle, varyings, None, None, None, None, None, colour), None
    duv = uv_derivatives(tris, f.setup, px, py)
    texel, lam = sample_texel(tex, uv, duv)
    if g.program is PHONG:
        terms = lighting_terms(varyings["normal"], varyings["world_pos"], u)
    elif g.program is GOURAUD:  # per vertex, interpolated as the colour is
        corners = g.draw.indices[3 * g.source[f.setup] + np.arange(3)]
        per_vertex = np.array([vertex_terms(g.draw.vertices[i], u) for i in corners])  # (3, 3 terms, 3)
        terms = np.tensordot(np.asarray(f.barycentrics), per_vertex, axes=1)
    else:
        terms = (None, None, None)
    winner = Winner(f.object, f.part, f.triangle, varyings, *terms, texel, float(lam), colour)
    if terms[0] is None:
        return winner, None
    lit = np.float32(np.sum(np.asarray(terms, np.float32), axis=0) * np.asarray(texel, np.float32))
    return winner, tuple(int(np.rint(np.float32(min(max(c, 0.0), 1.0)) * np.float32(255.0))) for c in lit)


def shade_again(g: DrawGeometry, t, px, py, size) -> tuple:
    """The colour the draw's own compiled shading pass gives set-up triangle t at pixel
    (px, py): kernel_template.draw_triangles on a framebuffer where only that pixel holds
    the triangle's tag, so it shades that one fragment."""
    d, (width, height) = g.stage, size
    planes = Planes(np.zeros((height, width), np.uint32), np.full((height, width), DEPTH_CLEAR, np.float32),
                    np.zeros((height, width), np.uint32))
    planes.ids[py, px] = FIRST_TAG + t
    _, band_rows = getattr(band_layout, "py_func", band_layout)(height)  # plain Python: no compile
    starts = np.zeros(BANDS + 1, np.int64)
    starts[py // band_rows + 1:] = 1  # the pixel's band lists the triangle, the others nothing
    bins = Bins(starts, np.array([t], np.int32), np.array([px, py, px, py], np.int64))
    owned = np.zeros(d.kept, np.uint8)
    owned[t] = 1
    d.linked.draw_triangles(d.triangles, bins, d.uniforms, d.texture, planes, FIRST_TAG, owned, ALL_BANDS)
    word = int(planes.rgba[py, px])
    return word & 255, (word >> 8) & 255, (word >> 16) & 255


def uv_derivatives(tris, t, px, py) -> tuple:
    """du/dx, dv/dx, du/dy, dv/dy across the 2x2 quad of pixel (px, py), from the
    perspective-correct uv at the quad's bottom-left pixel and its right and upper
    neighbours, as interpolate_fragments takes them for a mipmapped texture (from the
    planes of U, V and S = 1 / w, relative to vertex 0's uv, in float64 here)."""
    vid = tris.vid[t]
    planes = np.array(perspective_planes(tris, t), np.float64)  # (vertex, c x y)
    uvs = tris.varyings[vid, :2].astype(np.float64)
    uvs -= uvs[0]
    qx, qy = (px & ~1) - int(tris.bbox[t, 0]), (py & ~1) - int(tris.bbox[t, 1])

    def uv_at(dx, dy):
        q = planes[:, 0] + planes[:, 1] * dx + planes[:, 2] * dy
        return (q @ uvs) / q.sum()

    a, right, up = uv_at(qx, qy), uv_at(qx + 1, qy), uv_at(qx, qy + 1)
    return tuple(np.float32(v) for v in (right[0] - a[0], right[1] - a[1], up[0] - a[0], up[1] - a[1]))


# The shaders' own functions, compiled as the shaders compile them (fused multiply-adds
# allowed), once and cached on disk: only the pixel history calls these.
@njit(cache=True, error_model="numpy", fastmath={"contract"})
def sample_texel(tex, uv, duv):
    """texture(tex, uv, duv) and the level of detail lambda it filtered at."""
    return texture(tex, uv, duv), level_of_detail(tex, duv)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def terms_at(N, P, u):
    """ambient, diffuse, specular at world position P with unit normal N: the three
    parts of lighting.illuminate."""
    L = light_direction(P, u)
    V = view_direction(P, u)
    return ambient_term(u), diffuse_term(N, L, u), specular_term(N, L, V, u)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def lighting_terms(normal, P, u):
    """The terms as phong_fragment computes them, from the interpolated normal."""
    return terms_at(normalize(normal), P, u)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def vertex_terms(vertex, u):
    """The terms at one vertex, as gouraud_vertex computes its colour."""
    world = mat4_mul(u.model, position_of(vertex))
    N = normalize(mat3_mul(u.normal_matrix, normal_of(vertex)))
    return terms_at(N, (world[0], world[1], world[2]), u)


# --- OpenGL's value ---------------------------------------------------------------------

def reference_colour(scene, draws, x, y, cull_back=False) -> tuple | None:
    """The OpenGL reference's (Mesa llvmpipe, EGL) colour of pixel (x, y), or None where
    there is no OpenGL."""
    try:
        from softxenon.gl import GLRenderer
        gl = GLRenderer("egl")
    except (SoftxenonError, ImportError):
        return None
    try:
        return tuple(int(c) for c in gl.render(scene, draws=draws, cull_back=cull_back)[y, x])
    finally:
        gl.release()


# --- as text ----------------------------------------------------------------------------

def _vec(v, digits=4, sep=" ") -> str:
    return sep.join(f"{float(x):.{digits}f}" for x in v)


def _rgb8(v, sep=" ") -> str:
    return sep.join(str(int(x)) for x in v)


def history_text(h: PixelHistory) -> str:
    """The history as ``softxenon inspect`` prints it: a table of the fragments, then the
    winner's varyings, terms and colour."""
    (x, y), (width, height) = h.pixel, h.size
    head = f"pixel {x},{y} of {width}x{height} ({h.shading}):"
    if not h.fragments:
        return f"{head} no fragment covered it: the background, {_rgb8(h.image_colour)}" + _reference_line(h)
    names = [f.part for f in h.fragments]
    wide = max(len("object"), *map(len, names))
    lines = [f"{head} {len(h.fragments)} fragment{'s' if len(h.fragments) > 1 else ''}, in draw order",
             f"  #  {'object':<{wide}}  triangle  barycentrics (perspective)  depth     test"]
    last_pass = max((i for i, f in enumerate(h.fragments) if f.depth_test == "pass"), default=None)
    for i, f in enumerate(h.fragments):
        mark = "  <- winner" if i == last_pass else ""
        lines.append(f"{i + 1:>3}  {f.part:<{wide}}  {f.triangle:>8}  {_vec(f.barycentrics):<26}  "
                     f"{f.depth:.6f}  {f.depth_test}{mark}")
    w = h.winner
    lines.append(f"winner: {w.part}, triangle {w.triangle}")
    rows = [(f"v.{name}", _vec(v)) for name, v in w.varyings.items()]  # as the fragment shader reads them
    if w.ambient is not None:
        how = "  (per vertex, interpolated)" if h.shading == "gouraud" else ""
        rows += [("ambient", _vec(w.ambient) + how), ("diffuse", _vec(w.diffuse) + how),
                 ("specular", _vec(w.specular) + how)]
    if w.texel is not None:
        rows.append(("texel", f"{_vec(w.texel)}  (mip level {w.mip_level:.2f})"))
    if h.terms_colour is not None:
        rows.append(("terms", f"(ambient + diffuse + specular) * texel = {_rgb8(h.terms_colour)}"))
    rows.append(("final", f"{_rgb8(w.colour)}  (the image: {_rgb8(h.image_colour)})"))
    lines += [f"  {name:<11}  {text}" for name, text in rows]
    return "\n".join(lines) + _reference_line(h)


def _reference_line(h: PixelHistory) -> str:
    if h.reference_colour is None:
        return ""
    diff = " ".join(f"{int(d):+d}" for d in np.subtract(h.reference_colour, h.image_colour))
    return f"\n  {'OpenGL':<11}  {_rgb8(h.reference_colour)}  (minus the image: {diff})"


def overlay_text(h: PixelHistory, most=8) -> str:
    """The history in short, for the viewer's overlay (overlay.text_patch's tab columns):
    the last ``most`` fragments, then the winner's varyings, terms and colour."""
    (x, y), sep = h.pixel, "  "  # the overlay's font has narrow spaces
    if not h.fragments:
        return f"pixel {x},{y}: no fragment\tbackground {_rgb8(h.image_colour, ', ')}"
    lines = [f"pixel {x},{y}: {len(h.fragments)} fragment{'s' if len(h.fragments) > 1 else ''}"]
    if len(h.fragments) > most:
        lines.append(f"... {len(h.fragments) - most} before")
    first = max(len(h.fragments) - most, 0)
    last_pass = max(i for i, f in enumerate(h.fragments) if f.depth_test == "pass")
    for i, f in enumerate(h.fragments[first:], start=first):
        lines.append(f"{i + 1}  {f.part} #{f.triangle}\t{f.depth_test}  z {f.depth:.6f}"
                     + ("  <- winner" if i == last_pass else ""))
    w = h.winner
    lines += [f"v.{name}\t{_vec(v, 3, sep)}" for name, v in w.varyings.items()]
    for name in ("ambient", "diffuse", "specular"):
        if getattr(w, name) is not None:
            lines.append(f"{name}\t{_vec(getattr(w, name), 3, sep)}")
    if w.texel is not None:
        lines.append(f"texel\t{_vec(w.texel, 3, sep)}  (mip level {w.mip_level:.2f})")
    lines.append(f"final\t{_rgb8(w.colour, ', ')}  (the image: {_rgb8(h.image_colour, ', ')})")
    return "\n".join(lines)
