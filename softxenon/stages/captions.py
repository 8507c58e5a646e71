"""Every stage picture's title, the code that computed it, and its caption: the words, in one place.

A caption is one paragraph (line breaks and runs of spaces count as one space) with
``str.format`` placeholders, such as ``{near:g}``, for the numbers a picture maker takes
from the scene or the pipeline.  The makers fill them in (``context.stage_image``);
``tools/stage_captions.py`` writes the same captions, filled in from the bundled scene,
under the pictures of docs/pipeline.md, and ``tests/test_stages.py`` checks the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Caption:
    title: str
    code: tuple      # "module: function" names, checked against the source by the tests
    text: str        # the caption, with placeholders

    @property
    def template(self) -> str:
        """The text as one line, placeholders and all."""
        return " ".join(self.text.split())

    def caption(self, **values) -> str:
        return self.template.format(**values)

    def code_names(self, **values) -> list:
        return [c.format(**values) for c in self.code]


# picture name (its file, without the number and .png) -> its words, in pipeline order
CAPTIONS = {
    "model_wireframe": Caption(
        "Model space",
        ("softxenon/obj.py: load_obj", "softxenon/raster/vertex.py: transform_points"),
        """Every mesh of the scene as its OBJ file stores it, in its own coordinates, before any
        placement: the vertex positions (x y z of the indexed VBO) with the model's own axes at its
        origin, each mesh scaled to fit its cell (r is its radius in model units; v unique vertices,
        t triangles).  Seen from a fixed orthographic 3/4 view; nearer edges are brighter."""),

    "world_wireframe": Caption(
        "World space",
        ("softxenon/transforms.py: model_matrix", "softxenon/raster/vertex.py: transform_points"),
        """Every object after its model matrix (model = T * Rz * Ry * Rx * S): one shared world,
        seen by an observer above and behind the scene's camera.  White: the camera's view frustum,
        drawn from the near plane ({near:g}) to {depth:.3g} units (the far plane is at {far:g});
        the yellow dot is the light; red, green, blue are the world's x, y, z axes.  Framed on the
        objects listed top left; larger backdrops run off the picture."""),

    "view_wireframe": Caption(
        "View (eye) space",
        ("softxenon/transforms.py: look_at", "softxenon/raster/vertex.py: transform_points"),
        """The same objects after the view matrix (glm's lookAt): now the camera sits at the origin
        and looks down its -z axis, with x to its right and y up, so the frustum (white wedge; the
        short line near the camera is the near plane) is symmetric about the view direction.  Seen
        from above: x across, -z up the picture; brighter edges are higher (larger y)."""),

    "clip_space": Caption(
        "Clip space and clipping",
        ("softxenon/raster/vertex.py: transform_points", "softxenon/raster/clip.py: clip_triangles",
         "softxenon/raster/clip.py: outcode"),
        """Clip space after projection * view * model, shown divided by w (NDC): the white box is
        the frustum's side planes, |x| <= w and |y| <= w.  In this scene clip_triangles passes
        {passed} of {triangles} triangles on and makes {made} by cutting: nothing crosses the near
        plane (w = {near:g}), and the side planes are a guard band {guard_band:g} times the viewport
        (conventions.GUARD_BAND), so triangles poking out sideways are left for the rasterizer's
        bounding box.  To show the stage at work, this picture moves the near plane to w =
        {demo_near:.3g}, through the nearest object: red are the triangles clip_triangles makes
        from the {cut} it cuts (the open edge is the near plane), blue outlines the {dropped} it
        drops whole (all in front of the near plane), grey the {whole} it passes on untouched."""),

    "screen_triangles": Caption(
        "Screen space: triangle setup",
        ("softxenon/raster/setup.py: setup_triangles", "softxenon/raster/kernel_template.py: draw_triangles",
         "softxenon/shaders/debug.py: debug_fragment (FLAT)"),
        """Every triangle in one flat random colour, after the perspective divide (x/w, y/w, z/w)
        and the viewport transform to window pixels, snapped to 1/{subpixel} pixel.
        setup_triangles took {clipped} triangles from the clip stage and set up {set_up} (the rest
        have zero area after snapping or cover no pixel centre); {back} of them face away from the
        camera (clockwise on screen) and would be culled with --cull.  {fragments} fragments passed
        the depth test.  The white box is the crop of the next picture."""),

    "fill_rule_zoom": Caption(
        "Rasterization: the fill rule on a shared edge",
        ("softxenon/raster/rasterize.py: rasterize_depth", "softxenon/raster/rasterize.py: top_left_bias"),
        """A {width}x{height} pixel crop of the previous picture, {zoom} times larger, around an
        edge two triangles (A and B) share.  The rasterizer tests each pixel centre (x + 0.5,
        y + 0.5) with three edge functions computed exactly in integers on the 1/{subpixel}-pixel
        grid; a centre exactly on an edge belongs to the triangle only if that is a left edge or,
        in GL's y-up window coordinates, a bottom edge (top_left_bias: llvmpipe's rule).  So along
        the shared edge every centre goes to exactly one of the two: drawn alone, A covers {a}
        pixels and B {b}, and {both} pixels are drawn by both - no pixel twice, no gap.  White dots
        are centres A or B drew in the full picture."""),

    "depth_buffer": Caption(
        "The depth buffer",
        ("softxenon/raster/rasterize.py: rasterize_depth (depth test)",
         "softxenon/raster/framebuffer.py: Framebuffer"),
        """The depth buffer after the final frame: window depth z = z_ndc / 2 + 1/2, interpolated
        linearly in screen space, tested with LESS before the fragment shader runs (early z) and
        written where the fragment wins.  Stretched from the nearest value {lo:.4f} (white) to the
        farthest {hi:.4f} (black); the buffer is cleared to 1.0.  With near = {near:g} and far =
        {far:g}, z_ndc = (f + n)/(f - n) - 2fn / ((f - n) d) crowds everything beyond a few units
        towards 1: depth precision is spent close to the camera."""),

    "perspective_vs_affine": Caption(
        "Perspective-correct against affine interpolation",
        ("softxenon/raster/kernel_template.py: draw_triangles", "softxenon/shaders/debug.py: debug_fragment (UV_*)"),
        """A checkerboard of the interpolated uv ({cells:g} cells per unit), on {focus} (where the
        two differ most; rendered {scale:.2g} times larger and cropped).  First: the rasterizer's
        perspective-correct interpolation, a = sum(l_k a_k / w_k) / sum(l_k / w_k).  Second: the
        same uv interpolated with the screen-space barycentrics alone, sum(l_k a_k), as a
        rasterizer without the 1/w terms would: checker lines that are straight on the model bend
        where two triangles meet, most on large triangles that span a range of depths.  Over the
        whole frame {differ} pixels differ by more than {threshold} levels."""),

    "normals": Caption(
        "Normals",
        ("softxenon/transforms.py: normal_matrix", "softxenon/shaders/debug.py: debug_fragment (NORMALS)"),
        """The world-space normal each fragment gets: the vertex normal times the normal matrix
        (the inverse-transpose of the model's 3x3, so non-uniform scale keeps it perpendicular),
        interpolated perspective-correctly and normalised per pixel, shown as colour N * 0.5 + 0.5:
        red +x, green +y (up), blue +z.  Smooth shading comes from these: a crease is a jump in
        colour."""),

    "texture": Caption(
        "The texture alone",
        ("softxenon/raster/texture.py: texture",),
        """texture(tex, uv) with no lighting: the perspective-correct uv, REPEAT wrapping, and each
        object's filter - nearest, bilinear, or trilinear between two mip levels (the default), the
        level chosen from the uv derivatives the rasterizer takes across each 2x2 pixel quad."""),

    "mip_levels": Caption(
        "Texture level of detail",
        ("softxenon/raster/texture.py: level_of_detail", "softxenon/shaders/debug.py: lod_colour"),
        """The mip level each fragment samples: lambda = log2(rho), rho = max(|d(uv)/dx|,
        |d(uv)/dy|) in level-0 texels.  Blue is level 0 (also magnification, lambda <= 0), then
        cyan 1, green 2, yellow 3, orange 4, red 5 and up, blended by lambda's fraction as
        trilinear filtering blends the two levels; grey objects have no mip chain (filter nearest
        or linear).  Far and steep surfaces take the smaller levels."""),

    "ambient": Caption(
        "Ambient term alone",
        ("softxenon/shaders/lighting.py: ambient_term",),
        """ambient = La * Ka: the light's ambient colour times the material's ambient coefficient,
        the same for every pixel of an object (no direction involved), not multiplied by the
        texture here.  A backdrop lit only by ambient light (Ka = 1, Kd = Ks = 0) shows as its full
        colour."""),

    "diffuse": Caption(
        "Diffuse term alone",
        ("softxenon/shaders/lighting.py: diffuse_term",),
        """diffuse = Ld * Kd * max(N . L, 0), per pixel: N the interpolated normal, L the unit
        vector from the surface to the point light; brightest where the light hits face-on, black
        where it comes from behind.  Not multiplied by the texture here."""),

    "specular": Caption(
        "Specular term alone",
        ("softxenon/shaders/lighting.py: specular_term",),
        """specular = Ls * Ks * max(R . V, 0)^shininess, R = reflect(-L, N), V towards the camera:
        a highlight where the mirrored light direction points at the eye, tighter for a larger
        shininess.  Highlights are small, so this picture shows the square root of the term (a
        gamma of 2) to make their soft edges visible."""),

    "gouraud_vs_phong": Caption(
        "Gouraud against Phong",
        ("softxenon/shaders/gouraud.py: gouraud_vertex", "softxenon/shaders/phong.py: phong_fragment",
         "softxenon/shaders/lighting.py: illuminate"),
        """The same illumination model evaluated in two places, on {focus} (where the two differ
        most; rendered {scale:.2g} times larger and cropped).  Gouraud runs it in the vertex shader
        and interpolates the colour, so a highlight that falls between vertices is smeared or lost;
        Phong interpolates the world position and normal and runs it per pixel.  Both multiply by
        the texture per pixel.  The finer a mesh, the closer the two: over the whole frame {differ}
        pixels differ by more than {threshold} levels (at most {peak})."""),

    "final": Caption(
        "The final image",
        ("softxenon/render.py: Renderer.render", "softxenon/shaders/{shading}.py",
         "softxenon/raster/framebuffer.py: to_image"),
        """Everything together, exactly what softxenon render makes at this size: colour =
        (ambient + diffuse + specular) * texture with {shading_title} shading, the light's marker drawn
        unlit, the framebuffer clamped to [0, 1], rounded to 8 bits and flipped to top-down
        rows."""),

    # the buffer views (softxenon/views.py): what the buffers hold after the final frame
    "buffer_depth": Caption(
        "Buffer view: depth",
        ("softxenon/views.py: depth_view", "softxenon/raster/rasterize.py: rasterize_depth"),
        """softxenon render --view depth: the depth buffer of the final frame, read as it is, from white
        at the nearest covered pixel ({lo:.4f}) to black at the farthest ({hi:.4f}); purple where
        nothing was drawn (the buffer keeps its cleared 1.0 there).  --raw writes the float32 values."""),

    "buffer_normals": Caption(
        "Buffer view: normals",
        ("softxenon/views.py: normals_view", "softxenon/shaders/debug.py: store_fragment"),
        """softxenon render --view normals: the unit world normal of each pixel's fragment, N * 0.5 +
        0.5.  No buffer holds it, so one frame of the debug program's CAPTURE mode writes it: each
        fragment stores its normal, uv and level of detail as floats at its own pixel, found from
        gl_FragCoord (the clip position over w), as GLSL's imageStore would.  The light's marker is
        drawn unlit and has none."""),

    "buffer_uv": Caption(
        "Buffer view: uv",
        ("softxenon/views.py: uv_view", "softxenon/shaders/debug.py: store_fragment"),
        """softxenon render --view uv: the perspective-correct uv of each pixel's fragment, red = u
        and green = v, their fractional parts (as REPEAT samples them), from the same capture."""),

    "buffer_mip": Caption(
        "Buffer view: mip level",
        ("softxenon/views.py: mip_view", "softxenon/raster/texture.py: lod_fixed"),
        """softxenon render --view mip: the level of detail the texture unit used at each pixel,
        lambda clamped to the object's mip chain, in the colours of the legend; grey objects have no
        chain (filter nearest or linear).  --raw writes lambda as float32: up to {top:.2f} here."""),

    "buffer_overdraw": Caption(
        "Buffer view: overdraw",
        ("softxenon/views.py: overdraw_view", "softxenon/raster/rasterize.py: rasterize_depth"),
        """softxenon render --view overdraw: how many fragments passed the depth test at each pixel
        when they were drawn, in draw order (a fragment passes when it is nearer than what was there
        then): up to {most} here, {mean:.2f} on average.  Pass 1 counts them into an array only for
        this view; numba compiles that count into the kernel only then.  Each pixel is still shaded
        once (frame.py)."""),

    "buffer_triangles": Caption(
        "Buffer view: triangles",
        ("softxenon/views.py: triangles_view", "softxenon/views.py: triangle_ids"),
        """softxenon render --view triangles: the triangle that owns each pixel, one colour each,
        read from the tags pass 1 leaves in the ids buffer (one per triangle of the frame): {owners}
        triangles own a pixel, of {set_up} set up.  --raw writes the frame's triangle numbers, -1
        where none."""),

    "buffer_wireframe": Caption(
        "Buffer view: wireframe",
        ("softxenon/views.py: wireframe_view",),
        """softxenon render --view wireframe: the final image with a line on every pixel whose right or
        lower neighbour belongs to another triangle, from the same tags: the edges of the
        triangles as the rasterizer drew them, hidden ones left out."""),
}

# the fill-rule picture's caption when no shared edge is large enough to zoom in on
NO_SHARED_EDGE = "No two visible triangles share an edge long enough to zoom in on at this size."
