"""The CPU the kernels are compiled for: ``SOFTXENON_ISA`` (or the CLI's ``--isa``).

``native`` (the default) compiles for this machine; ``avx2`` for AVX2 + FMA only
(LLVM's ``x86-64-v3``, whose cost model, like AMD Zen's, treats gathers as slow), so
that an AVX-512 machine can measure what most users' machines run; ``avx512`` insists
on AVX-512.  jit.py applies the choice before numba is imported.  This module does not
import numba, so the command line can check a choice first.
"""

import hashlib
import os
from typing import NamedTuple

ISAS = ("native", "avx2", "avx512")
AVX2_CPU = "x86-64-v3"  # AVX2, FMA, BMI2, F16C, MOVBE: every AVX2 machine of the last decade
PREDICATE_TAIL = "-prefer-predicate-over-epilogue=predicate-else-scalar-epilogue"
# with masked tails, a loop's interleaved accesses (a pixel's 3 bytes, a vertex's row)
# stay SIMD only if they may be masked too; otherwise LLVM stores them a byte at a time
MASKED_INTERLEAVE = "-enable-masked-interleaved-mem-accesses"


class Target(NamedTuple):
    """What the kernels are compiled for."""
    isa: str                # "avx512", "avx2" or "baseline" (below AVX2, or not x86)
    requested: str          # SOFTXENON_ISA as given: "native", "avx2" or "avx512"
    cpu_name: str           # LLVM's CPU name
    features: str | None    # LLVM's feature string; None: numba's default (the host's)
    llvm_options: tuple     # LLVM options set for every kernel of this process

    @property
    def masked_tails(self) -> bool:
        """Whether a SIMD loop's last, partial step runs masked (PREDICATE_TAIL) rather
        than as a scalar remainder."""
        return PREDICATE_TAIL in self.llvm_options

    @property
    def tag(self) -> str:
        """A name for this target's kernel cache: the ISA and a hash of all the rest."""
        key = f"{self.cpu_name}|{self.features}|{' '.join(self.llvm_options)}"
        return f"{self.isa}-{hashlib.sha256(key.encode()).hexdigest()[:8]}"


class IsaError(RuntimeError):
    """SOFTXENON_ISA names an ISA this CPU does not have, or none at all."""


def _host():
    try:
        import llvmlite.binding as llvm
        return llvm.get_host_cpu_name(), llvm.get_host_cpu_features()
    except Exception:  # noqa: BLE001 - no feature list: numba's defaults
        return "generic", None


def host_vector_bits() -> int:
    """The widest SIMD registers of this CPU: 512 (AVX-512), 256 (AVX) or 128."""
    features = _host()[1]
    if features is None:
        return 128
    return 512 if features.get("avx512f") else 256 if features.get("avx") else 128


def _isa_of(features: str) -> str:
    names = {f[1:] for f in features.split(",") if f.startswith("+")}
    return "avx512" if "avx512f" in names else "avx2" if {"avx2", "fma"} <= names else "baseline"


def choose_target(environ=os.environ) -> Target:
    """Pick the CPU name, features and LLVM options for SOFTXENON_ISA; sets NUMBA_CPU_NAME
    and NUMBA_CPU_FEATURES in ``environ`` where they differ from numba's defaults."""
    requested = environ.get("SOFTXENON_ISA", "").strip().lower() or "native"
    if requested not in ISAS:
        raise IsaError(f"SOFTXENON_ISA must be one of {', '.join(ISAS)}, not {requested!r}")
    host_name, host = _host()
    host_features = host.flatten() if host is not None else ""
    host_isa = _isa_of(host_features)
    users_own = "NUMBA_CPU_NAME" in environ or "NUMBA_CPU_FEATURES" in environ
    if users_own:  # left as they are
        name = environ.get("NUMBA_CPU_NAME", host_name)
        features = environ.get("NUMBA_CPU_FEATURES")
        isa = _isa_of(features if features is not None else host_features)
    elif requested == "avx2" or (requested == "native" and host_isa == "avx2"):
        if host_isa == "baseline":
            raise IsaError(f"SOFTXENON_ISA=avx2, but this CPU ({host_name}) has no AVX2 and FMA")
        isa = "avx2"
        if requested == "native":
            name, features = host_name, None
        else:
            name, features = AVX2_CPU, "+avx2,+fma"
    elif requested == "avx512" or (requested == "native" and host_isa == "avx512"):
        if host_isa != "avx512":
            raise IsaError(f"SOFTXENON_ISA=avx512, but this CPU ({host_name}) has no AVX-512")
        isa, name, features = "avx512", host_name, None
        if environ.get("SOFTXENON_WIDE_VECTORS") != "0":
            features = host_features + ",-prefer-256-bit"
    else:
        isa, name, features = "baseline", host_name, None
    if not users_own:
        if requested != "native":
            environ["NUMBA_CPU_NAME"] = name
        if features is not None:
            environ["NUMBA_CPU_FEATURES"] = features
    options = (PREDICATE_TAIL, MASKED_INTERLEAVE) if isa == "avx512" else ()
    return Target(isa, requested, name, features, options)
