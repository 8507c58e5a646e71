"""The CPU pipeline, one module per stage, in the order the data flows:

    conventions.py   every OpenGL convention followed, named once (read this first)
    vertex.py        1. vertex shader per unique vertex -> clip space + varyings
    clip.py          2. primitive assembly, clipping against the frustum
    setup.py         3. perspective divide, viewport, culling, bounding boxes
    rasterize.py     4. edge functions, top-left rule, perspective-correct barycentrics,
                        depth test, fragment shader, framebuffer writes
    texture.py       5. texture sampling (nearest, bilinear, trilinear mip maps)
    framebuffer.py   6. colour + depth buffers, conversion to an image
    pipeline.py      the four stage calls of one draw, with reusable buffers
    program.py       links a shader pair into the vertex and raster loops (numba)
"""
