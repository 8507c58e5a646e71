"""``softxenon stages``: one picture per pipeline stage, tied together by an HTML page.

    softxenon stages [SCENE_OR_OBJ] -o DIR [--size WxH] [--shading phong|gouraud]

writes ``DIR/01_model_wireframe.png`` ... ``DIR/16_final.png``, the buffer views of the final
frame (``17_buffer_depth.png`` ... ``23_buffer_wireframe.png``, softxenon/views.py) and ``DIR/index.html``.
From Python, :func:`make_stage_images` returns the same pictures as arrays (with their
titles and captions) and :func:`write_stages` writes them.

Every picture is made by the stage functions themselves, never by a copy of them: the
geometry pictures run ``vertex.transform_points``, ``clip.clip_triangles`` and
``setup.setup_triangles`` and draw what they return with Pillow; the pixel pictures run
:class:`softxenon.raster.pipeline.Pipeline` with the one debug shader program of
:mod:`softxenon.shaders.debug` (or the built-in Phong and Gouraud programs), and the
final picture is exactly what ``softxenon render`` makes.

The modules, in the order a picture is made:

    command.py    the command, and the list of picture makers in pipeline order
    captions.py   every picture's title, code names and caption (docs/pipeline.md quotes them)
    context.py    the scene prepared once, and the stage calls the pictures share
    geometry.py   model, world, view and clip space, screen triangles, the fill rule
    pixels.py     depth, interpolation, normals, texture, lighting, the final image, the views
    canvas.py     drawing: the canvas, labels, wireframes
    page.py       the HTML page
"""

from softxenon.stages.command import configure, make_stage_images, run, write_stages
from softxenon.stages.context import StageImage, clip_draw

__all__ = ["StageImage", "clip_draw", "configure", "make_stage_images", "run", "write_stages"]
