"""raster/jit.py's configuration of numba, in fresh processes (numba reads it on import)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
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
