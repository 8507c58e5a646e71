"""Every convention the pipeline follows, named once.  They are OpenGL's.

::

    clip space (after the vertex shader)      window space (after setup)
    right-handed eye space, column vectors    pixel (x, y) covers [x, x+1) x [y, y+1)
    visible: -w <= x, y, z <= w               its centre is (x + 0.5, y + 0.5)
                                              y points UP, row 0 is the BOTTOM row
         y                                      y
         |                                      ^  . . . .
         |__ x      z towards the viewer        |  . . . .   <- a pixel centre at +0.5
        /                                       |  . . . .
       z                                        +---------> x

    depth     z_window = z_ndc * 0.5 + 0.5, in [0, 1]; cleared to 1.0; test LESS
    winding   counter-clockwise in window space (y up) is the front face
    fill      a pixel centre exactly on an edge belongs to the triangle only if the
              edge is a BOTTOM edge (horizontal, interior above it, y up) or a
              LEFT edge (interior to its right): two triangles sharing an edge
              never both draw a pixel on it, and never both skip it.  This is
              Mesa llvmpipe's rule in GL window coordinates (gallium's top-left
              rule, whose y runs the other way; measured in an FBO, see
              reference/README.md)
    sub-pixel vertices snap to 1/256 pixel (SUBPIXEL_BITS), edge functions are int64
    texture   uv (0, 0) is the texture's first row = the image's BOTTOM row: the one
              vertical flip happens in softxenon.textures.image_to_texture; wrapping
              is REPEAT; u runs along a row, v up the rows
    image     framebuffer rows are bottom-up (as glReadPixels returns them); the one
              flip to a top-down image happens in framebuffer.to_image

The clip stage clips exactly against the near and far planes and against a guard band
of GUARD_BAND times the viewport on the side planes: triangles that poke out of the
viewport sideways are not cut there, the rasterizer's bounding box simply stops at the
framebuffer edge.  The band only keeps fixed-point coordinates small enough for int64.
"""

from softxenon.raster.jit import shader_function

SUBPIXEL_BITS = 8
SUBPIXEL = 1 << SUBPIXEL_BITS      # fixed-point units per pixel
HALF_PIXEL = SUBPIXEL // 2         # pixel centres are at +0.5
GUARD_BAND = 4.0                   # side planes at |x|, |y| <= GUARD_BAND * w
W_EPSILON = 1e-20                  # a vertex with w below this after near clipping is dropped
DEPTH_CLEAR = 1.0

# texture filters, as GL_NEAREST, GL_LINEAR and GL_LINEAR_MIPMAP_LINEAR (+ GL_LINEAR to magnify)
FILTER_NEAREST = 0
FILTER_LINEAR = 1
FILTER_MIPMAP = 2
FILTER_CODES = {"nearest": FILTER_NEAREST, "linear": FILTER_LINEAR, "mipmap": FILTER_MIPMAP}


@shader_function
def is_top_left(dx, dy):
    """Fill rule for an edge of a counter-clockwise triangle in window space (y up), as
    llvmpipe applies it: going counter-clockwise, a left edge runs downwards (dy < 0)
    and a bottom edge runs left-to-right (dy == 0, dx > 0); centres on those are in.
    (The name is the D3D/gallium one, whose y points down.)"""
    return dy < 0 or (dy == 0 and dx > 0)
