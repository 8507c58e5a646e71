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
* ``pack_tagged``, ``pack_changes``: a vector of a row's tags at a time, the lanes that
  match (pass 2's list of a triangle's won pixels) or that differ from the one before
  (the owner marks' runs) packed to the front of a buffer: AVX-512's VPCOMPRESSD, or with
  AVX2 a permutation from a table, as AVX2 has no compress.  LLVM's vectoriser does not
  make these "append where" loops SIMD by itself.

And for calling them: ``compiled``, a kernel's code for given argument types, called
without numba's dispatch, and ``Compiled``, kernels called so after their first call
(pipeline.draw_code: a draw's kernels).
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
from numba._dispatcher import compute_fingerprint  # noqa: E402
from numba.core.typing.typeof import Purpose, typeof  # noqa: E402

for _option in TARGET.llvm_options:  # LLVM options are per process: every kernel gets them
    llvmlite.binding.set_option("softxenon", _option)

njit = numba.njit
JIT_ENABLED = not numba.config.DISABLE_JIT
SHADER_OPTIONS = dict(forceinline=True, error_model="numpy", fastmath={"contract"})


def shader_function(fn):
    return njit(cache=True, **SHADER_OPTIONS)(fn)


def compiled(kernel, *args):
    """``kernel``'s compiled code for exactly the types of ``args``, to call straight with
    arguments of those types; ``kernel`` itself (numba's dispatch, which compiles) until
    there is such code.  numba's dispatch finds it by fingerprinting every argument of
    every call, under the GIL: for a small draw's structs that takes as long as the
    draw's work in a band.  The caller passes arguments of the same types at every call:
    the code reads an array of another dtype or dimension as if it were of these."""
    if not JIT_ENABLED:
        return kernel
    try:
        code = kernel.overloads.get(tuple(typeof(a, Purpose.argument) for a in args))
    except ValueError:  # a value numba has no type for
        return kernel
    return code.entry_point if code is not None else kernel


class Compiled:
    """Kernels called by name, each straight to the code numba compiled for the types of
    its first call's arguments (:func:`compiled`); that first call goes through numba's
    dispatch, as do the later ones if numba ran it on code for other types.  So the calls
    after it must pass arguments of the same types."""

    def __init__(self, **kernels):
        self._kernels = kernels

    def __getattr__(self, name):  # a kernel not called yet
        try:
            kernel = self._kernels[name]
        except KeyError:
            raise AttributeError(name) from None

        def first_call(*args):
            result = kernel(*args)
            setattr(self, name, compiled(kernel, *args))  # or the kernel itself: numba's dispatch
            return result
        return first_call


def fingerprints(*args):
    """numba's fingerprints of the arguments' types, as its dispatch computes them at
    each call; None if one has none."""
    try:
        return tuple(map(compute_fingerprint, args))
    except (TypeError, ValueError, NotImplementedError):
        return None


# pack_tagged's and pack_changes' step: one vector of int32, 16 with AVX-512, 8 with AVX2
# (0: not used); and the entries past the last packed one that a step may write (AVX2
# stores whole vectors)
PACK_LANES = {"avx512": 16, "avx2": 8}.get(TARGET.isa, 0)
PACK_ROOM = PACK_LANES - 1 if TARGET.isa == "avx2" else 0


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

    # AVX2's left-pack table: entry m moves the lanes set in the 8-bit mask m to the front
    LEFT_PACK = [[i for i in range(8) if m >> i & 1] + [0] * (8 - bin(m).count("1")) for m in range(256)]

    class _Vectors:
        """The LLVM code the packing intrinsics share, for PACK_LANES int32 lanes."""

        def __init__(self, context, builder):
            self.context, self.builder, self.module = context, builder, builder.module
            self.i32, self.lanes = ir.IntType(32), PACK_LANES
            self.vec = ir.VectorType(self.i32, self.lanes)
            self.mask_t, self.ptr = ir.VectorType(ir.IntType(1), self.lanes), ir.PointerType()
            self.index = ir.Constant(self.vec, list(range(self.lanes)))

        def function(self, name, result, *params):
            return cgutils.get_or_insert_function(self.module, ir.FunctionType(result, list(params)), name)

        def data(self, array_type, value, offset):
            """The address of element ``offset`` of a 1-d array."""
            return self.builder.gep(self.context.make_array(array_type)(self.context, self.builder, value).data,
                                    [offset])

        def splat(self, x):
            b = self.builder
            one = b.insert_element(ir.Constant(self.vec, ir.Undefined), b.trunc(x, self.i32), ir.Constant(self.i32, 0))
            return b.shuffle_vector(one, ir.Constant(self.vec, ir.Undefined), ir.Constant(self.vec, [0] * self.lanes))

        def load(self, address, n, other):
            """The vector from ``address``, its lanes past n ``other`` (and not read); and
            the mask of the lanes below n."""
            live = self.builder.icmp_signed("<", self.index, self.splat(n))
            load = self.function(f"llvm.masked.load.v{self.lanes}i32.p0", self.vec, self.ptr, self.i32,
                                 self.mask_t, self.vec)
            return self.builder.call(load, [address, ir.Constant(self.i32, 4), live, self.splat(other)]), live

        def pack(self, values, mask, address):
            """The lanes of ``values`` set in ``mask`` stored in order from ``address``: with
            AVX-512 those alone (VPCOMPRESSD); with AVX2 a whole vector, permuted by the
            left-pack table (VPERMD).  Returns how many."""
            b, bits_t = self.builder, ir.IntType(self.lanes)
            bits = b.bitcast(mask, bits_t)
            if self.lanes == 16:
                store = self.function("llvm.masked.compressstore.v16i32", ir.VoidType(), self.vec, self.ptr,
                                      self.mask_t)
                b.call(store, [values, address, mask])
            else:
                entries = ir.Constant(ir.ArrayType(self.vec, 256), [ir.Constant(self.vec, e) for e in LEFT_PACK])
                table = cgutils.global_constant(self.module, "softxenon_left_pack", entries)
                entry = b.gep(table, [ir.Constant(ir.IntType(64), 0), b.zext(bits, ir.IntType(64))])
                order = b.load(entry)  # where each lane of the result comes from
                permd = self.function("llvm.x86.avx2.permd", self.vec, self.vec, self.vec)
                b.store(b.call(permd, [values, order]), b.bitcast(address, self.vec.as_pointer()), align=4)
            count = self.function(f"llvm.ctpop.i{self.lanes}", bits_t, bits_t)
            return b.zext(b.call(count, [bits]), ir.IntType(64))

    def _uint32_row(row):
        return isinstance(row, types.Array) and row.dtype == types.uint32 and row.ndim == 1 and row.layout == "C"

    @intrinsic
    def pack_tagged(typingctx, row, start, n, tag, x0, y, at_x, at_y, q):
        """Of row[start:start + min(n, PACK_LANES)] (a C-contiguous uint32 row), the
        columns whose value is ``tag``: their x0 + i into at_x[q:], y into at_y[q:],
        packed to the front in order (_Vectors.pack: with AVX2 whole vectors, so the
        caller has room for PACK_ROOM entries past the last); returns how many.  The
        lanes past n are masked off: nothing there is read."""
        if not (PACK_LANES and _uint32_row(row) and tag == types.uint32 and at_x == at_y
                and at_x.dtype == types.int32 and at_x.layout == "C"):
            return None

        def codegen(context, builder, signature, args):
            row_v, start_v, n_v, tag_v, x0_v, y_v, ax_v, ay_v, q_v = args
            v = _Vectors(context, builder)
            tags, live = v.load(v.data(signature.args[0], row_v, start_v), n_v, builder.not_(tag_v))
            mine = builder.and_(builder.icmp_unsigned("==", tags, v.splat(tag_v)), live)
            v.pack(v.splat(y_v), mine, v.data(signature.args[7], ay_v, q_v))
            return v.pack(builder.add(v.splat(x0_v), v.index), mine, v.data(signature.args[6], ax_v, q_v))
        return types.int64(row, types.int64, types.int64, types.uint32, types.int64, types.int64, at_x, at_y,
                           types.int64), codegen

    @intrinsic
    def pack_changes(typingctx, row, start, n, before, out):
        """Of row[start:start + min(n, PACK_LANES)] (a C-contiguous uint32 row), each value
        unlike the one before it (``before`` for the first), packed to the front of
        ``out`` (PACK_LANES entries long); returns how many."""
        if not (PACK_LANES and _uint32_row(row) and _uint32_row(out) and before == types.uint32):
            return None

        def codegen(context, builder, signature, args):
            row_v, start_v, n_v, before_v, out_v = args
            v = _Vectors(context, builder)
            values, live = v.load(v.data(signature.args[0], row_v, start_v), n_v, before_v)
            shifted = builder.shuffle_vector(values, v.splat(before_v),  # lane i: value i - 1
                                             ir.Constant(v.vec, [v.lanes] + list(range(v.lanes - 1))))
            changed = builder.and_(builder.icmp_unsigned("!=", values, shifted), live)
            return v.pack(values, changed, v.data(signature.args[4], out_v, ir.Constant(ir.IntType(64), 0)))
        return types.int64(row, types.int64, types.int64, types.uint32, out), codegen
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

    def pack_tagged(row, start, n, tag, x0, y, at_x, at_y, q):
        cols = np.flatnonzero(row[start:start + min(n, PACK_LANES)] == tag)
        at_x[q:q + cols.size], at_y[q:q + cols.size] = x0 + cols, y
        return cols.size

    def pack_changes(row, start, n, before, out):
        values = row[start:start + min(n, PACK_LANES)]
        changed = values[values != np.concatenate(([before], values[:-1]))]
        out[:changed.size] = changed
        return changed.size

    def fma(a, b, c):
        from fractions import Fraction  # exact, then rounded once
        if not all(np.isfinite((a, b, c))):
            return float(a) * float(b) + float(c)
        return float(Fraction(float(a)) * Fraction(float(b)) + Fraction(float(c)))
