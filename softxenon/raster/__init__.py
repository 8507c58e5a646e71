"""The CPU pipeline, one module per stage, in the order the data flows:

    conventions.py   every OpenGL convention followed, named once (read this first)
    pipeline.py      Pipeline.draw: the four stage calls of one draw (glDrawElements)
    vertex.py        1. vertex shader per unique vertex -> clip space + varyings
    clip.py          2. primitive assembly, clipping against the frustum
    setup.py         3. perspective divide, viewport, culling, bounding boxes
    bands.py            binning into row bands; the per-band clear and read-back
    rasterize.py     4. edge functions, top-left rule, perspective-correct barycentrics,
                        depth test, fragment shader, framebuffer writes
    texture.py       5. texture sampling (nearest, bilinear, trilinear mip maps)
    framebuffer.py   6. colour + depth buffers, conversion to an image

Around the stages:

    frame.py         a frame of queued draws: visibility of all before shading, the
                     owner marks between, the threads
    program.py       links a shader pair into the vertex and raster loops (numba)
    target.py, jit.py  the CPU the kernels are compiled for, and numba's configuration
"""
