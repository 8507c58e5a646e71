"""The OpenGL reference renderer: the same draw list as the CPU pipeline, through Mesa.

    from softxenon.gl import GLRenderer, render_reference
    image = render_reference(scene)                 # one-shot, (H, W, 3) uint8 top-down
    with GLRenderer("egl") as gl:                   # keeps context, buffers, textures
        for scene in frames:
            image = gl.render(scene)

What it does, chosen to match softxenon's conventions (softxenon/raster/conventions.py):

* an FBO of an RGBA8 colour renderbuffer and a depth renderbuffer, no multisampling,
  cleared to the scene's background and depth 1.0; depth test LESS; no culling (the
  seed's default; ``cull_back=True`` as for the CPU); no blending, dithering off;
* the draw list from :func:`softxenon.scene.prepare`, one glDrawElements per Draw, with
  the GLSL programs in softxenon/gl/shaders (the CPU shaders' math, in float32);
* matrices computed on the CPU in float64 (mvp = projection @ view @ model, normal
  matrix = softxenon.transforms.normal_matrix), uploaded as float32;
* textures uploaded as they are (row 0 = v 0, no flip), REPEAT, filters
  nearest = NEAREST/NEAREST, linear = LINEAR/LINEAR, mipmap = glGenerateMipmap +
  LINEAR_MIPMAP_LINEAR / LINEAR;
* glFinish, glReadPixels, one flip to a top-down image.

Vertex, index and texture uploads are cached by the numpy array they came from (the
array is kept alive, so its address identifies it), so a second frame of the same scene
uploads only uniforms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from softxenon import scene as scenes
from softxenon import transforms
from softxenon.gl.context import REFERENCE_GALLIVM_PERF, create_context, gl_function

SHADER_DIR = Path(__file__).resolve().parent / "shaders"
PROGRAMS = ("phong", "gouraud", "unlit")
GL_DITHER = 0x0BD0
_MAX_CACHED = 512  # uploads kept before the caches are emptied (arrays made fresh every frame)


def shader_source(name: str, stage: str) -> str:
    """A shader's GLSL, with each ``#include "file.glsl"`` line replaced by that file
    (GLSL 330 has no includes; Phong and Gouraud share lighting.glsl this way)."""
    lines = []
    for line in (SHADER_DIR / f"{name}.{stage}.glsl").read_text(encoding="utf-8").splitlines():
        if line.startswith("#include "):
            line = (SHADER_DIR / line.split('"')[1]).read_text(encoding="utf-8").rstrip("\n")
        lines.append(line)
    return "\n".join(lines) + "\n"


def _f4(m) -> bytes:
    """A numpy (row-major) matrix as GLSL's column-major float32 bytes."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float64).T, dtype=np.float32).tobytes()


def _has(prog, name: str) -> bool:
    """Whether the linked program kept this uniform or attribute (unused ones are optimised out)."""
    return prog.get(name, None) is not None


def _key(a: np.ndarray):
    return (a.__array_interface__["data"][0], a.shape, a.strides, a.dtype.str)


class GLRenderer:
    def __init__(self, backend: str = "egl", resources: scenes.ResourceCache | None = None,
                 gallivm_perf: str | None = REFERENCE_GALLIVM_PERF):
        """``gallivm_perf``: llvmpipe's GALLIVM_PERF for this process (the reference's by
        default; None leaves llvmpipe as it comes, which the benchmark times)."""
        import moderngl

        self.moderngl = moderngl
        self.backend = backend
        self.ctx = create_context(backend, gallivm_perf)
        self.resources = resources or scenes.ResourceCache()
        self.info = dict(self.ctx.info)
        with self.ctx:
            self.programs = {
                name: self.ctx.program(vertex_shader=shader_source(name, "vert"),
                                       fragment_shader=shader_source(name, "frag"))
                for name in PROGRAMS
            }
            disable = gl_function(self.ctx, "glDisable", None, __import__("ctypes").c_uint)
            if disable is not None:
                disable(GL_DITHER)  # llvmpipe does not dither anyway; the spec enables it
        self.fbo = None
        self.size = None
        self._buffers = {}   # key -> (array, Buffer)
        self._textures = {}  # (key, filter) -> (array, Texture)
        self._vaos = {}      # (program, vbo key, ibo key) -> VertexArray

    # --- resources ----------------------------------------------------------------------

    def _buffer(self, array: np.ndarray):
        key = _key(array)
        hit = self._buffers.get(key)
        if hit is None:
            if len(self._buffers) > _MAX_CACHED:
                self._flush()
            hit = self._buffers[key] = (array, self.ctx.buffer(np.ascontiguousarray(array).tobytes()))
        return key, hit[1]

    def _texture(self, rgba: np.ndarray, filter: str):
        key = (_key(rgba), filter)
        hit = self._textures.get(key)
        if hit is None:
            if len(self._textures) > _MAX_CACHED:
                self._flush()
            h, w = rgba.shape[:2]
            tex = self.ctx.texture((w, h), 4, np.ascontiguousarray(rgba, dtype=np.uint8).tobytes(), alignment=1)
            tex.repeat_x = tex.repeat_y = True
            gl = self.moderngl
            if filter == "nearest":
                tex.filter = (gl.NEAREST, gl.NEAREST)
            elif filter == "linear":
                tex.filter = (gl.LINEAR, gl.LINEAR)
            else:
                tex.build_mipmaps()  # glGenerateMipmap, all levels down to 1x1
                tex.filter = (gl.LINEAR_MIPMAP_LINEAR, gl.LINEAR)
            tex.anisotropy = 1.0
            hit = self._textures[key] = (rgba, tex)
        return hit[1]

    def _vao(self, program_name: str, vertices: np.ndarray, indices: np.ndarray):
        vkey, vbo = self._buffer(np.ascontiguousarray(vertices, dtype=np.float32))
        ikey, ibo = self._buffer(np.ascontiguousarray(indices, dtype=np.uint32))
        key = (program_name, vkey, ikey)
        vao = self._vaos.get(key)
        if vao is None:
            prog = self.programs[program_name]
            fmt, names = [], []
            for name, n in (("a_position", 3), ("a_uv", 2), ("a_normal", 3)):
                if _has(prog, name):
                    fmt.append(f"{n}f")
                    names.append(name)
                else:
                    fmt.append(f"{4 * n}x")  # attribute the program does not read: skip it
            vao = self._vaos[key] = self.ctx.vertex_array(prog, [(vbo, " ".join(fmt), *names)], ibo,
                                                          index_element_size=4)
        return vao

    def _flush(self):
        for vao in self._vaos.values():
            vao.release()
        for _, buf in self._buffers.values():
            buf.release()
        for _, tex in self._textures.values():
            tex.release()
        self._vaos.clear()
        self._buffers.clear()
        self._textures.clear()

    def _framebuffer(self, width: int, height: int):
        if self.size != (width, height):
            if self.fbo is not None:
                for a in self.fbo.color_attachments:
                    a.release()
                self.fbo.depth_attachment.release()
                self.fbo.release()
            colour = self.ctx.renderbuffer((width, height), 4, samples=0, dtype="f1")  # RGBA8
            depth = self.ctx.depth_renderbuffer((width, height), samples=0)
            self.fbo = self.ctx.framebuffer(color_attachments=[colour], depth_attachment=depth)
            self.size = (width, height)
        return self.fbo

    # --- drawing ------------------------------------------------------------------------

    @staticmethod
    def _set(prog, name, value):
        if _has(prog, name):
            prog[name].value = value

    def draw_frame(self, scene: scenes.Scene, draws: list | None = None, cull_back: bool = False):
        """Issue one frame's GL commands into the FBO (no finish, no readback)."""
        width, height = scene.size
        draws = scenes.prepare(scene, self.resources) if draws is None else draws
        gl = self.moderngl
        fbo = self._framebuffer(width, height)
        fbo.use()
        fbo.viewport = (0, 0, width, height)
        ctx = self.ctx
        ctx.disable(gl.BLEND)
        ctx.enable(gl.DEPTH_TEST)
        ctx.depth_func = "<"
        if cull_back:
            ctx.enable(gl.CULL_FACE)
            ctx.cull_face = "back"
            ctx.front_face = "ccw"
        else:
            ctx.disable(gl.CULL_FACE)
        r, g, b = (float(c) for c in scene.background)
        fbo.clear(r, g, b, 1.0, depth=1.0)
        cam = scene.camera
        view = cam.view_matrix()
        projection = cam.projection_matrix(width / height)
        for d in draws:
            name = "unlit" if d.unlit else scene.shading
            prog = self.programs[name]
            model = np.asarray(d.model, dtype=np.float64)
            self._set_matrix(prog, "u_model", model)
            self._set_matrix(prog, "u_mvp", projection @ view @ model)
            if _has(prog, "u_normal_matrix"):
                prog["u_normal_matrix"].write(_f4(transforms.normal_matrix(model)))
            light, m = scene.light, d.material
            for uname, value in (
                ("u_view_position", cam.position), ("u_light_position", light.position),
                ("u_light_ambient", light.ambient), ("u_light_diffuse", light.diffuse),
                ("u_light_specular", light.specular), ("u_ambient", m.ambient),
                ("u_diffuse", m.diffuse), ("u_specular", m.specular), ("u_colour", d.colour),
            ):
                self._set(prog, uname, tuple(float(x) for x in value))
            self._set(prog, "u_shininess", float(m.shininess))
            if _has(prog, "u_texture"):
                self._texture(d.texture, d.filter).use(location=0)
                prog["u_texture"].value = 0
            if len(d.indices) == 0:
                continue
            self._vao(name, d.vertices, d.indices).render(gl.TRIANGLES, vertices=len(d.indices))

    @staticmethod
    def _set_matrix(prog, name, m):
        if _has(prog, name):
            prog[name].write(_f4(m))

    def read_image(self) -> np.ndarray:
        """glReadPixels of the FBO as a top-down (H, W, 3) uint8 image."""
        width, height = self.size
        data = self.fbo.read(components=3, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)[::-1].copy()

    def render(self, scene: scenes.Scene, draws: list | None = None, cull_back: bool = False) -> np.ndarray:
        """One frame: upload what is new, draw, glFinish, read back (top-down uint8)."""
        with self.ctx:
            self.draw_frame(scene, draws, cull_back)
            self.ctx.finish()
            return self.read_image()

    def release(self):
        with self.ctx:
            self._flush()
            for p in self.programs.values():
                p.release()
            if self.fbo is not None:
                self.fbo.release()
        self.ctx.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def render_reference(scene, backend: str = "egl", size=None, shading=None, cull_back=False) -> np.ndarray:
    """Render a Scene (or a scene/OBJ path) through OpenGL: a top-down (H, W, 3) uint8 image."""
    if not isinstance(scene, scenes.Scene):
        scene = scenes.load_scene_or_obj(scene)
    scene = scene.with_options(size=size, shading=shading)
    with GLRenderer(backend) as gl:
        return gl.render(scene, cull_back=cull_back)
