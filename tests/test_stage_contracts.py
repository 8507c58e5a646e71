"""Each stage's documented contract (the dtypes in its module docstring and in its
structs' field comments) is what the pipeline actually passes it, on a real frame."""

import inspect
import re

import numpy as np

from softxenon.raster import bands, clip, frame, framebuffer, rasterize, setup, vertex
from softxenon.render import Renderer
from softxenon.scene import DEFAULT_SCENE, load_scene, prepare

DOC_LINE = re.compile(r"^(?:in|out)?\s+(\w+)\s+((?:u?int|float)\d+)\s", re.M)
FIELD_LINE = re.compile(r"^\s+(\w+): np\.ndarray\s+# ((?:u?int|float)\d+) ", re.M)


def documented(module) -> dict:
    return dict(DOC_LINE.findall(module.__doc__))


def fields(struct) -> dict:
    return dict(FIELD_LINE.findall(inspect.getsource(struct)))


def _frame_draws(monkeypatch):
    """The Xenon scene's draws as they reach the rasterizer."""
    seen = []
    real = frame.FrameBands.add

    def spy(self, d):  # every draw with triangles to rasterize, as stage 3 leaves it
        seen.append(d)
        return real(self, d)
    monkeypatch.setattr(frame.FrameBands, "add", spy)
    scene = load_scene(DEFAULT_SCENE).with_options(size=(160, 120))
    Renderer().render(scene, draws=prepare(scene))
    assert seen
    return seen


def test_every_stage_gets_the_dtypes_its_contract_names(monkeypatch):
    draws = _frame_draws(monkeypatch)
    assert documented(vertex) == {"vertices": "float32", "clip": "float64", "varyings": "float32"}
    assert documented(clip) == {"indices": "uint32", "clip": "float64", "varyings": "float32", "codes": "int32",
                                "tris": "int32"}
    assert documented(setup) == {"tris": "int32", "clip": "float64"}
    for d in draws:
        actual = {"vertices": d.vertices, "clip": d.clip, "varyings": d.varyings, "indices": d.indices,
                  "tris": d.tris, "codes": d.buffers._arrays["codes"]}  # the outcodes clip_stage made
        for module in (vertex, clip, setup):
            for name, dtype in documented(module).items():
                assert actual[name].dtype == np.dtype(dtype), (module.__name__, name)
        for struct, value in ((setup.Triangles, d.triangles), (bands.Bins, d.bins)):
            for name, dtype in fields(struct).items():
                assert getattr(value, name).dtype == np.dtype(dtype), (struct.__name__, name)
    for name, dtype in fields(framebuffer.Planes).items():
        assert getattr(framebuffer.Framebuffer(4, 4).planes, name).dtype == np.dtype(dtype), name
    queue = rasterize.fragment_queue(3, 8)
    for name, dtype in fields(rasterize.Fragments).items():
        assert getattr(queue, name).dtype == np.dtype(dtype), name


def test_the_contracts_name_every_field():
    assert set(fields(setup.Triangles)) == {"vid", "bbox", "win_xy", "win_z", "win_iw", "varyings"}
    assert set(fields(bands.Bins)) == {"starts", "lists", "extent"}
    assert set(fields(framebuffer.Planes)) == {"rgba", "depth", "ids"}
    assert set(fields(rasterize.Fragments)) == {"at_x", "at_y", "weights", "duvs", "frag", "out"}


def test_the_kernels_compiled_code_gets_the_types_it_was_compiled_for(monkeypatch):
    # a draw's kernels are called without numba's dispatch after their first call
    # (pipeline.draw_code): an argument of another type would be misread, so every call is
    # checked here, in frames with Phong, Gouraud, the unlit light marker, mipmaps and the
    # overdraw view's counts
    from numba.core.typing.typeof import Purpose, typeof
    from softxenon import views
    from softxenon.raster import jit, pipeline
    calls = []

    class Watched(jit.Compiled):
        def __setattr__(self, name, code):  # the code of a kernel's first call's types
            if name != "_kernels":
                kernel = self._kernels[name]
                compiled_for = next(sig for sig, c in kernel.overloads.items() if c.entry_point is code)

                def call(*args, code=code):
                    calls.append((name, compiled_for, tuple(typeof(a, Purpose.argument) for a in args)))
                    return code(*args)
                code = call
            super().__setattr__(name, code)
    monkeypatch.setattr(pipeline, "Compiled", Watched)
    monkeypatch.setattr(pipeline, "_draw_code", {})
    scene = load_scene(DEFAULT_SCENE).with_options(size=(160, 120))
    draws, renderer = prepare(scene), Renderer()
    for shading in ("phong", "gouraud"):
        for _ in range(2):
            renderer.render(scene.with_options(shading=shading), draws=draws)
    for _ in range(2):
        views.render_view(scene, "overdraw", renderer=renderer, draws=draws)
    assert {name for name, _, _ in calls} == {"run_vertex_shader", "vertex_outcodes", "clip_triangles",
                                             "setup_triangles", "bin_triangles", "rasterize_depth", "draw_triangles"}
    assert all(compiled_for == types for _, compiled_for, types in calls)
    assert any(name == "rasterize_depth" and "int32" in str(types[-1]) for name, _, types in calls)  # counts


def test_uniforms_of_other_types_get_other_code(monkeypatch):
    from softxenon.raster import pipeline
    d = _frame_draws(monkeypatch)[0]
    ours = pipeline.draw_code(d, None)
    assert pipeline.draw_code(d, None) is ours
    assert pipeline.draw_code(d, np.zeros((120, 160), np.int32)) is not ours  # overdraw counts: another type
    d.uniforms = d.uniforms._replace(shininess=float(d.uniforms.shininess))  # float64 now
    assert pipeline.draw_code(d, None) is not ours
    d.uniforms = d.uniforms._replace(shininess={})  # no fingerprint: numba's dispatch at every call
    assert pipeline.draw_code(d, None) is not pipeline.draw_code(d, None)
    assert pipeline.draw_code(d, None).draw_triangles is d.linked.draw_triangles


def test_vertices_in_any_memory_order_draw_the_same_image(monkeypatch):
    # a draw's kernels keep the code of their first call's types (pipeline.draw_code), and
    # the vertex shader gets slices of the vertices: in Fortran order or strided, a slice
    # would have another layout than the whole, so the pipeline takes them in C order
    import dataclasses
    scene = load_scene(DEFAULT_SCENE).with_options(size=(160, 120))
    draws, renderer = prepare(scene), Renderer()
    want = renderer.render(scene, draws=draws)
    queued = []
    real = frame.FrameBands.add
    monkeypatch.setattr(frame.FrameBands, "add", lambda self, d: queued.append(d) or real(self, d))
    for order in (np.asfortranarray, lambda v: np.repeat(v, 2, axis=0)[::2]):
        others = [dataclasses.replace(d, vertices=order(d.vertices)) for d in draws]
        assert not any(o.vertices.flags.c_contiguous for o in others if o.vertices.shape[0] > 1)
        assert np.array_equal(renderer.render(scene, draws=others), want)
        assert queued and all(d.vertices.flags.c_contiguous and d.indices.flags.c_contiguous for d in queued)
        queued.clear()
