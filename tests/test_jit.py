"""raster/jit.py's configuration of numba, in fresh processes (numba reads it on import)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO as ROOT

PROBE = "import softxenon.raster.jit, numba; print(numba.config.CPU_FEATURES or '')"


def _features(**env):
    e = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_FEATURES", "SOFTXENON_WIDE_VECTORS")}
    e.update(env, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-c", PROBE], env=e, capture_output=True, text=True, check=True,
                          timeout=60).stdout.strip()


def _host_has_avx512():
    import llvmlite.binding as llvm
    return bool(llvm.get_host_cpu_features().get("avx512f"))


def test_wide_vectors_on_an_avx512_cpu():
    if not _host_has_avx512():
        assert _features() == ""  # numba's own defaults
        pytest.skip("no AVX-512 here: nothing to turn on")
    features = _features()
    assert features.endswith(",-prefer-256-bit") and "+avx512f" in features


def test_wide_vectors_can_be_turned_off_and_numba_features_of_ones_own_win():
    assert _features(SOFTXENON_WIDE_VECTORS="0") == ""
    assert _features(NUMBA_CPU_FEATURES="+sse2") == "+sse2"


# --- the compile target per ISA (softxenon.raster.target) ---------------------------------

class _FakeFeatures(dict):
    def flatten(self):
        return ",".join(("+" if on else "-") + name for name, on in self.items())


AVX2_HOST = _FakeFeatures({"avx": True, "avx2": True, "fma": True, "avx512f": False})
AVX512_HOST = _FakeFeatures({"avx": True, "avx2": True, "fma": True, "avx512f": True})
SSE_HOST = _FakeFeatures({"sse2": True, "avx": False, "avx2": False, "fma": False})


def _target(monkeypatch, host, **env):
    from softxenon.raster import target
    monkeypatch.setattr(target, "_host", lambda: ("somecpu", host))
    environ = dict(env)
    return target.choose_target(environ), environ


def test_predicated_loop_tails_only_for_avx512_kernels(monkeypatch):
    from softxenon.raster.target import MASKED_INTERLEAVE, PREDICATE_TAIL
    t, env = _target(monkeypatch, AVX512_HOST)
    assert (t.isa, t.llvm_options) == ("avx512", (PREDICATE_TAIL, MASKED_INTERLEAVE))
    assert env["NUMBA_CPU_FEATURES"].endswith(",-prefer-256-bit") and "+avx512f" in env["NUMBA_CPU_FEATURES"]
    t, env = _target(monkeypatch, AVX2_HOST)
    assert (t.isa, t.llvm_options, env) == ("avx2", (), {})  # numba's defaults, no LLVM option
    t, env = _target(monkeypatch, SSE_HOST)
    assert (t.isa, t.llvm_options, env) == ("baseline", (), {})


def test_isa_avx2_on_an_avx512_host_compiles_for_avx2_without_the_avx512_options(monkeypatch):
    from softxenon.raster.target import AVX2_CPU
    t, env = _target(monkeypatch, AVX512_HOST, SOFTXENON_ISA="avx2")
    assert (t.isa, t.cpu_name, t.llvm_options) == ("avx2", AVX2_CPU, ())
    assert env["NUMBA_CPU_NAME"] == AVX2_CPU and "avx512" not in env["NUMBA_CPU_FEATURES"]
    native, _ = _target(monkeypatch, AVX512_HOST)
    assert t.tag != native.tag and t.tag.startswith("avx2-") and native.tag.startswith("avx512-")


def test_an_isa_the_cpu_lacks_is_a_clear_error(monkeypatch):
    from softxenon.raster.target import IsaError
    with pytest.raises(IsaError, match="no AVX-512"):
        _target(monkeypatch, AVX2_HOST, SOFTXENON_ISA="avx512")
    with pytest.raises(IsaError, match="no AVX2"):
        _target(monkeypatch, SSE_HOST, SOFTXENON_ISA="avx2")
    with pytest.raises(IsaError, match="must be one of"):
        _target(monkeypatch, AVX2_HOST, SOFTXENON_ISA="avx3")


def test_the_users_own_numba_cpu_settings_win(monkeypatch):
    t, env = _target(monkeypatch, AVX512_HOST, SOFTXENON_ISA="avx2", NUMBA_CPU_FEATURES="+sse2")
    assert env["NUMBA_CPU_FEATURES"] == "+sse2" and (t.isa, t.llvm_options) == ("baseline", ())


ASM_PROBE = """
import numpy as np
from softxenon.raster.jit import TARGET, njit
@njit
def axpy(a, b):
    for i in range(a.size):
        a[i] = a[i] * b[i] + 1.0
a = np.ones(64)
axpy(a, a)
asm = axpy.inspect_asm(axpy.signatures[0])
print(TARGET.isa, "zmm" in asm, "ymm" in asm)
"""


def test_avx2_kernels_use_256_bit_registers_only():
    import llvmlite.binding as llvm
    host = llvm.get_host_cpu_features()
    if not (host.get("avx2") and host.get("fma")):
        pytest.skip("this CPU has no AVX2")
    e = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CPU")}
    e.update(SOFTXENON_ISA="avx2", PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", ASM_PROBE], env=e, capture_output=True, text=True, check=True,
                         timeout=120).stdout.split()
    assert out == ["avx2", "False", "True"]


READ_BACK_PROBE = """
import numpy as np
from softxenon.raster.bands import convert_to_image
from softxenon.raster.jit import TARGET, njit_noalias
k = njit_noalias(nogil=True)(convert_to_image.py_func)  # compiled here: no cached code to inspect
k(np.zeros((4, 8), np.uint32), np.zeros((4, 8, 3), np.uint8), 0, np.array([1, 1, 6, 2]), 0)
asm = k.inspect_asm(k.signatures[0])
print(TARGET.isa, sum(line.split()[0] == "movb" for line in asm.splitlines() if line.strip()))
"""


@pytest.mark.parametrize("isa", ["avx2", "native"])
def test_the_read_back_stores_pixels_in_simd_not_byte_by_byte(isa):
    # 3 bytes a pixel are an interleaved store; with AVX-512's masked loop tails LLVM
    # keeps it SIMD only with MASKED_INTERLEAVE, and otherwise wrote 69 single bytes
    import llvmlite.binding as llvm
    host = llvm.get_host_cpu_features()
    if not (host.get("avx2") and host.get("fma")) or (isa == "native" and not host.get("avx512f")):
        pytest.skip(f"this CPU has no {'AVX2' if isa == 'avx2' else 'AVX-512'}")
    e = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CPU")}
    e.update(SOFTXENON_ISA=isa, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", READ_BACK_PROBE], env=e, capture_output=True, text=True,
                         check=True, timeout=120).stdout.split()
    assert out[0] == ("avx2" if isa == "avx2" else "avx512") and int(out[1]) < 20, out


def test_the_kernel_cache_is_kept_apart_per_target(tmp_path):
    probe = "from softxenon.raster.program import cache_dir; print(cache_dir())"
    e = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CPU")}
    e.update(PYTHONPATH=str(ROOT), SOFTXENON_CACHE_DIR=str(tmp_path))
    dirs = {}
    for isa in ("native", "avx2"):
        dirs[isa] = subprocess.run([sys.executable, "-c", probe], env=dict(e, SOFTXENON_ISA=isa),
                                   capture_output=True, text=True, check=True, timeout=60).stdout.strip()
    assert all(d.startswith(str(tmp_path)) for d in dirs.values())
    assert Path(dirs["avx2"]).name.startswith("avx2-")
    import llvmlite.binding as llvm
    if llvm.get_host_cpu_features().get("avx512f"):
        assert dirs["native"] != dirs["avx2"]


def test_the_command_line_says_when_an_isa_is_wrong():
    e = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CPU")}
    e.update(PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "softxenon", "render", "--isa", "avx3", "-o", "x.png"], env=e,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "--isa must be one of" in p.stderr


def test_compiled_code_is_found_for_exactly_the_types_numba_compiled():
    import numpy as np
    from softxenon.raster.jit import JIT_ENABLED, compiled, fingerprints, njit
    if not JIT_ENABLED:
        pytest.skip("plain Python")

    @njit
    def total(a, scale):
        return a.sum() * scale
    a = np.arange(5, dtype=np.float32)
    assert compiled(total, a, 2) is total  # nothing compiled yet: numba's dispatch
    assert total(a, 2) == 20.0
    code = compiled(total, a, 2)
    assert code is not total and code(np.ones(3, np.float32), 3) == 9.0
    assert compiled(total, a.astype(np.float64), 2) is total  # other types: numba's dispatch
    assert compiled(total, a[::2], 2) is total  # not contiguous: another type too
    assert compiled(total, object(), 2) is total  # no numba type at all
    assert fingerprints(a, 2) != fingerprints(a.astype(np.float64), 2) and fingerprints({}) is None
