"""Stage 1, vertex processing: run the vertex shader once for every unique vertex.

in   vertices  float32 (N, 8)   x y z, u v, nx ny nz per unique vertex (the indexed VBO)
     u         Uniforms          model, mvp, normal matrix, light, material (softxenon.shaders)
out  clip      float64 (>=N, 4)  gl_Position: clip-space x y z w
     varyings  float32 (>=N, V)  whatever the shader passes on to the fragment stage

The loop that runs the vertex shader, ``run_vertex_shader``, is in kernel_template.py: it
is compiled once per shader program, with the program's vertex shader.  It shades 512
vertices at a time into columns, so that LLVM runs the shader in SIMD lanes, then copies
the columns into the rows.  Shaders run per *unique* vertex, which is what the VBO
indexer buys: a vertex shared by six triangles is shaded once, as on a GPU's
post-transform cache.
"""

from softxenon.raster.jit import njit


@njit(cache=True)
def transform_points(matrix, points, out):
    """Homogeneous transform of (N, 3) points by a 4x4 matrix into (N, 4): the vertex
    stage without a shader, for looking at model, world, view and clip space."""
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        for r in range(4):
            out[i, r] = matrix[r, 0] * px + matrix[r, 1] * py + matrix[r, 2] * pz + matrix[r, 3]
