"""The one place numba is configured.

``SOFTXENON_NO_JIT=1`` (or the CLI's ``--no-jit``) runs the whole pipeline as plain
Python through numba's own NUMBA_DISABLE_JIT, so a student can step through any stage
in a debugger; the images are the same.

Four tools for the shading loop (rasterize.shade_batch), which LLVM turns into SIMD code
(8 fragments per instruction) only when it may:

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
  allows this too, and GPUs do it.  The Phong shading loop went from 568 to 511
  instructions per 4 fragments; the Xenon shading pass 15.2 -> 12.5 ms on one thread.
* ``float_bits`` / ``bits_float`` (and ``float32_bits`` / ``bits_float32``): a float's
  bits as an integer and back (C's memcpy trick), for the exponent/mantissa split of
  log2 and exp2 (glsl.pow), which libm would otherwise do with a call per value that no
  SIMD loop can hold.
"""

import os
import struct

import numpy as np

if os.environ.get("SOFTXENON_NO_JIT") == "1":
    os.environ["NUMBA_DISABLE_JIT"] = "1"


def _wide_vectors():
    """On a CPU with AVX-512, let LLVM use its 512-bit registers: 8 float64 lanes per
    instruction instead of 4.  LLVM's default tuning for such CPUs ("prefer-256-bit")
    keeps loops at 256 bits, which suits code that only now and then has a loop to
    vectorise; the shading loop is nothing but that, and is bound by the number of
    instructions.  Measured on this machine (Emerald Rapids), alternating runs: the Xenon
    shading pass on one thread, Phong 14.1 -> 12.3 ms and Gouraud 10.0 -> 8.1 ms (the
    best of four).  numba reads the features once, when it is imported: this must run
    first.  A NUMBA_CPU_FEATURES of your own wins; SOFTXENON_WIDE_VECTORS=0 turns it off."""
    if "NUMBA_CPU_FEATURES" in os.environ or os.environ.get("SOFTXENON_WIDE_VECTORS") == "0":
        return
    try:
        import llvmlite.binding as llvm
        features = llvm.get_host_cpu_features()
    except Exception:  # noqa: BLE001 - no feature list: numba's defaults
        return
    if features.get("avx512f"):
        os.environ["NUMBA_CPU_FEATURES"] = features.flatten() + ",-prefer-256-bit"


_wide_vectors()

import numba  # noqa: E402

if os.environ.get("NUMBA_CPU_FEATURES") and not numba.config.CPU_FEATURES:
    numba.config.CPU_FEATURES = os.environ["NUMBA_CPU_FEATURES"]  # numba was imported first

import llvmlite.binding  # noqa: E402

# Short loops: a triangle's row is often 5-15 pixels, fewer than one vectorised
# iteration of 16, so LLVM's default (SIMD body, scalar remainder) ran most of them
# scalar.  This makes LLVM mask the last iteration instead (AVX-512 and AVX2 have masked
# loads and stores): the visibility pass of the Xenon scene 8.3 -> 6.8 ms on one thread.
# It is an LLVM option, so it applies to every kernel compiled in this process.
llvmlite.binding.set_option("softxenon", "-prefer-predicate-over-epilogue=predicate-else-scalar-epilogue")

njit = numba.njit
JIT_ENABLED = not numba.config.DISABLE_JIT
SHADER_OPTIONS = dict(forceinline=True, error_model="numpy", fastmath={"contract"})


def shader_function(fn):
    return njit(cache=True, **SHADER_OPTIONS)(fn)


if JIT_ENABLED:
    from numba.core import types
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
