"""softxenon: a CPU software rasterizer that re-implements the Xenon Render OpenGL renderer.

    import softxenon
    image = softxenon.render(softxenon.load_scene("assets/xenon/scene.toml"))

The pipeline's stages are in :mod:`softxenon.raster`, the shaders in :mod:`softxenon.shaders`.
"""

__version__ = "0.1.0"


def __getattr__(name):
    # lazy, so that `import softxenon` (and `softxenon info`) do not pay for numba
    if name in ("load_scene", "scene_from_obj", "load_scene_or_obj", "Scene"):
        from softxenon import scene
        return getattr(scene, name)
    if name in ("render", "Renderer"):
        import importlib
        module = importlib.import_module("softxenon.render")  # a callable module: render()
        return module if name == "render" else module.Renderer
    if name == "load_obj":
        from softxenon.obj import load_obj
        return load_obj
    raise AttributeError(name)
