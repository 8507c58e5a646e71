"""The one place numba is configured.

``SOFTXENON_NO_JIT=1`` (or the CLI's ``--no-jit``) runs the whole pipeline as plain
Python through numba's own NUMBA_DISABLE_JIT, so a student can step through any stage
in a debugger; the images are the same.

The target (``softxenon.raster.target``, ``SOFTXENON_ISA``) is chosen before numba is
imported; :data:`TARGET` says what it is, and the kernel cache is kept apart per target
(``program.cache_dir``).  numba's own disk cache goes to a folder named after the target
and a hash of every source it compiles (:data:`KERNEL_SOURCES`): numba checks only a
kernel's own file for changes, so an edit to a helper it inlines from another file
would otherwise leave its old machine code in use.  ``NUMBA_CACHE_DIR``, if set, wins.

Every LLVM or numba option below is applied only on the ISA where it was measured to
pay (the figures are in docs/performance.md):

* AVX-512: LLVM's ``prefer-256-bit`` tuning off (8 float64 lanes per instruction);
  ``SOFTXENON_WIDE_VECTORS=0`` keeps it on.
* AVX-512: ``-prefer-predicate-over-epilogue=predicate-else-scalar-epilogue``: a
  vectorised loop's last iteration runs masked instead of scalar (masked loads and
  stores are native there; on AVX2 they are emulated and the frame is twice as slow).
  Without it (AVX2), the raster loops run whole SIMD steps instead (rasterize.py:
  ROW_STEP, FRAGMENT_STEP, chosen by ``TARGET.masked_tails``).
* AVX-512: ``-enable-masked-interleaved-mem-accesses``: with masked tails, a loop's
  interleaved accesses stay SIMD only if LLVM may mask them too; without it the
  read-back (bands.convert_to_image, 3 bytes a pixel) stored one byte at a time.  Of
  the frame's kernels it changes that one alone.

Tools for the raster loops (kernel_template.shade_batch, rasterize.rasterize_depth), which
LLVM turns into SIMD code only when it may:

* ``njit_noalias``: numba cannot tell LLVM that two array arguments never overlap, and
  without that LLVM will not vectorise a loop that reads a texture at computed indices
  while it writes its output.  This compiles a function with every pointer argument
  marked ``noalias`` (numba's own internal flag, which its parallel loops use); the
  caller guarantees it: the shading loop's buffers are its own.
* ``shader_function``: the decorator for what a fragment shader calls (glsl, lighting,
  texture): inlined into the loop by LLVM (numba's own inline="always" on a function
  that takes arrays leaves reference counting in the loop, which blocks SIMD), and with
  IEEE division (x / 0 is inf, as in GLSL): under numba's default error model every
  division can raise, and a loop with an exit for the exception is never vectorised.
* fused multiply-add: ``SHADER_OPTIONS`` (and the fragment interpolation) let LLVM fuse
  a * b + c into one FMA instruction (numba's fastmath flag "contract" alone; none of
  fast-math's other liberties, so NaN, inf and the order of sums stay as written).  GLSL
  allows this too, and GPUs do it.
* ``float_bits`` / ``bits_float`` (and ``float32_bits`` / ``bits_float32``): a float's
  bits as an integer and back (C's memcpy trick), for the exponent/mantissa split of
  log2 and exp2 (glsl.pow), which libm would otherwise do with a call per value that no
  SIMD loop can hold.
* ``add32``: the sum of two int32 as an int32.  numba widens integer sums to int64, and
  LLVM then keeps a loop's integers in 64-bit lanes, half as many per instruction (pass
  1's edge functions, rasterize.walk_edges32).
* ``fma``: a * b + c rounded once, as the C libraries numpy calls compute it (the OBJ
  loader reproduces OpenBLAS's roundings with it, see softxenon/triangulate.py).
* ``pack_tagged``: pass 2's list of a row's won pixels, a vector of columns at a time:
  those whose tag matches, packed to the front of the queue (AVX-512's VPCOMPRESSD; with
  AVX2 a permutation from a table, as AVX2 has no compress).  LLVM's vectoriser does not
  make this "append where" loop SIMD by itself.
"""

import hashlib
import os
import struct
from pathlib import Path

import numpy as np

if os.environ.get("SOFTXENON_NO_JIT") == "1":
    os.environ["NUMBA_DISABLE_JIT"] = "1"

from softxenon.raster.target import choose_target  # noqa: E402

TARGET = choose_target()

import numba  # noqa: E402

if os.environ.get("NUMBA_CPU_NAME") and not numba.config.CPU_NAME:
    numba.config.CPU_NAME = os.environ["NUMBA_CPU_NAME"]  # numba was imported first
if os.environ.get("NUMBA_CPU_FEATURES") and not numba.config.CPU_FEATURES:
    numba.config.CPU_FEATURES = os.environ["NUMBA_CPU_FEATURES"]

# the package's files that numba compiles, or whose functions and constants it inlines
KERNEL_SOURCES = ("raster/*.py", "shaders/*.py", "corners.py", "indexer.py", "normals.py", "objscan.py",
                  "pixel_history.py", "strtod.py", "triangulate.py", "viewer/overlay.py")


def kernel_sources_digest(root: Path = Path(__file__).resolve().parent.parent) -> str:
    """A hash of the KERNEL_SOURCES under the package folder ``root``."""
    digest = hashlib.sha256()
    for pattern in KERNEL_SOURCES:
        for path in sorted(root.glob(pattern)):
            digest.update(f"{path.relative_to(root)}\0".encode() + path.read_bytes())
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """``$SOFTXENON_CACHE_DIR``, or ``~/.cache/softxenon/kernels``: where compiled kernels live."""
    return Path(os.environ.get("SOFTXENON_CACHE_DIR") or Path.home() / ".cache" / "softxenon" / "kernels")


if not numba.config.CACHE_DIR:  # read at each kernel's creation: none exists yet
    numba.config.CACHE_DIR = str(cache_base() / f"numba-{TARGET.tag}-{kernel_sources_digest()}")

import llvmlite.binding  # noqa: E402

for _option in TARGET.llvm_options:  # LLVM options are per process: every kernel gets them
    llvmlite.binding.set_option("softxenon", _option)

njit = numba.njit
JIT_ENABLED = not numba.config.DISABLE_JIT
SHADER_OPTIONS = dict(forceinline=True, error_model="numpy", fastmath={"contract"})


def shader_function(fn):
    return njit(cache=True, **SHADER_OPTIONS)(fn)


if JIT_ENABLED:
    import llvmlite.ir as ir
    from numba.core import cgutils, types
    from numba.core.compiler import CompilerBase, DefaultPassBuilder
    from numba.extending import intrinsic

    class NoAliasCompiler(CompilerBase):
        """numba's standard nopython pipeline, with array arguments marked noalias."""

        def define_pipelines(self):
            self.state.flags.noalias = True
            return [DefaultPassBuilder.define_nopython_pipeline(self.state)]

    def njit_noalias(fn=None, **options):
        wrap = njit(pipeline_class=NoAliasCompiler, **options)
        return wrap if fn is None else wrap(fn)

    def _bitcast(source, target):
        """An intrinsic that reinterprets a ``source`` value's bits as a ``target`` (one
        LLVM bitcast: no instruction at all once compiled)."""
        def cast(typingctx, x):
            if x != source:
                return None

            def codegen(context, builder, signature, args):
                return builder.bitcast(args[0], context.get_value_type(target))
            return target(source), codegen
        cast.__name__ = f"bitcast_{source}_{target}"
        return intrinsic(cast)

    float_bits = _bitcast(types.float64, types.int64)  # the bits of a float64, as an int64
    bits_float = _bitcast(types.int64, types.float64)  # the float64 whose bits are an int64
    float32_bits = _bitcast(types.float32, types.int32)  # the same for a float32 and an int32
    bits_float32 = _bitcast(types.int32, types.float32)

    @intrinsic
    def add32(typingctx, a, b):
        """a + b for two int32, in int32 (one 32-bit add; it wraps on overflow)."""
        if not (a == b == types.int32):
            return None

        def codegen(context, builder, signature, args):
            return builder.add(*args)
        return types.int32(types.int32, types.int32), codegen

    @intrinsic
    def fma(typingctx, a, b, c):
        """a * b + c with one rounding (LLVM's llvm.fma: the instruction, or libm's fma)."""
        if not (a == b == c == types.float64):
            return None

        def codegen(context, builder, signature, args):
            return builder.fma(*args)
        return types.float64(types.float64, types.float64, types.float64), codegen

    # pack_tagged's step: one vector of int32, 16 with AVX-512, 8 with AVX2 (0: not used)
    PACK_LANES = {"avx512": 16, "avx2": 8}.get(TARGET.isa, 0)
    # AVX2's left-pack table: entry m moves the lanes set in the 8-bit mask m to the front
    LEFT_PACK = [[i for i in range(8) if m >> i & 1] + [0] * (8 - bin(m).count("1")) for m in range(256)]

    @intrinsic
    def pack_tagged(typingctx, row, start, n, tag, x0, y, at_x, at_y, q):
        """Of row[start:start + min(n, PACK_LANES)] (a C-contiguous uint32 row), the
        columns whose value is ``tag``: their x0 + i into at_x[q:], y into at_y[q:],
        packed to the front in order; returns how many.  AVX-512: VPCOMPRESSD
        (llvm.masked.compressstore), which writes only those.  AVX2: the left-pack
        table's permutation for the match mask (VPERMD) and whole 8-lane stores, so the
        caller has room for PACK_LANES entries past the last.  The lanes past n are
        masked off: nothing there is read."""
        i32, lanes = ir.IntType(32), PACK_LANES
        if not (lanes and isinstance(row, types.Array) and row.dtype == types.uint32 and row.layout == "C"
                and at_x == at_y and at_x.dtype == types.int32 and at_x.layout == "C" and tag == types.uint32):
            return None
        vec, mask_t, ptr = ir.VectorType(i32, lanes), ir.VectorType(ir.IntType(1), lanes), ir.PointerType()
        bits_t = ir.IntType(lanes)

        def codegen(context, builder, signature, args):
            row_v, start_v, n_v, tag_v, x0_v, y_v, ax_v, ay_v, q_v = args
            module = builder.module

            def intrinsic_fn(name, result, *params):
                return cgutils.get_or_insert_function(module, ir.FunctionType(result, list(params)), name)

            def splat(x):
                one = builder.insert_element(ir.Constant(vec, ir.Undefined), builder.trunc(x, i32), ir.Constant(i32, 0))
                return builder.shuffle_vector(one, ir.Constant(vec, ir.Undefined), ir.Constant(vec, [0] * lanes))

            index = ir.Constant(vec, list(range(lanes)))
            live = builder.icmp_signed("<", index, splat(n_v))  # the lanes inside the row
            load = intrinsic_fn(f"llvm.masked.load.v{lanes}i32.p0", vec, ptr, i32, mask_t, vec)
            src = context.make_array(signature.args[0])(context, builder, row_v).data
            tags = builder.call(load, [builder.gep(src, [start_v]), ir.Constant(i32, 4), live,
                                       splat(builder.not_(tag_v))])  # a masked-off lane: never the tag
            mine = builder.and_(builder.icmp_unsigned("==", tags, splat(tag_v)), live)
            bits = builder.bitcast(mine, bits_t)
            xs, ys = builder.add(splat(x0_v), index), splat(y_v)
            outs = [builder.gep(context.make_array(signature.args[6])(context, builder, a).data, [q_v])
                    for a in (ax_v, ay_v)]
            if lanes == 16:
                store = intrinsic_fn("llvm.masked.compressstore.v16i32", ir.VoidType(), vec, ptr, mask_t)
                builder.call(store, [xs, outs[0], mine])
                builder.call(store, [ys, outs[1], mine])
            else:
                entries = ir.Constant(ir.ArrayType(vec, 256), [ir.Constant(vec, e) for e in LEFT_PACK])
                table = cgutils.global_constant(module, "softxenon_left_pack", entries)
                entry = builder.gep(table, [ir.Constant(ir.IntType(64), 0), builder.zext(bits, ir.IntType(64))])
                order = builder.load(entry)  # where each lane of the result comes from
                permd = intrinsic_fn("llvm.x86.avx2.permd", vec, vec, vec)
                builder.store(builder.call(permd, [xs, order]), builder.bitcast(outs[0], vec.as_pointer()), align=4)
                builder.store(ys, builder.bitcast(outs[1], vec.as_pointer()), align=4)
            count = intrinsic_fn(f"llvm.ctpop.i{lanes}", bits_t, bits_t)
            return builder.zext(builder.call(count, [bits]), ir.IntType(64))
        return types.int64(row, types.int64, types.int64, types.uint32, types.int64, types.int64, at_x, at_y,
                           types.int64), codegen
else:  # plain Python: the same functions, without numba
    def njit_noalias(fn=None, **options):
        return njit(**options) if fn is None else njit(fn)

    def float_bits(x):
        return struct.unpack("<q", struct.pack("<d", float(x)))[0]

    def bits_float(b):
        return struct.unpack("<d", struct.pack("<q", int(b)))[0]

    def float32_bits(x):
        return np.int32(struct.unpack("<i", struct.pack("<f", float(x)))[0])

    def bits_float32(b):
        return np.float32(struct.unpack("<f", struct.pack("<i", int(b)))[0])

    def add32(a, b):
        return np.int32((int(a) + int(b) + 2**31) % 2**32 - 2**31)

    PACK_LANES = {"avx512": 16, "avx2": 8}.get(TARGET.isa, 0)

    def pack_tagged(row, start, n, tag, x0, y, at_x, at_y, q):
        cols = np.flatnonzero(row[start:start + min(n, PACK_LANES)] == tag)
        at_x[q:q + cols.size], at_y[q:q + cols.size] = x0 + cols, y
        return cols.size

    def fma(a, b, c):
        from fractions import Fraction  # exact, then rounded once
        if not all(np.isfinite((a, b, c))):
            return float(a) * float(b) + float(c)
        return float(Fraction(float(a)) * Fraction(float(b)) + Fraction(float(c)))
