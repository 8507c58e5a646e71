"""numba's disk cache is kept per compile target and per version of the kernels' sources
(softxenon/raster/jit.py): numba checks only a kernel's own file for changes, so an edit
to a helper inlined from another file must still reach the machine code."""

import os
import re
import subprocess
import sys
from pathlib import Path

from softxenon.raster.jit import KERNEL_SOURCES, kernel_sources_digest

PACKAGE = Path(__file__).resolve().parent.parent / "softxenon"
NUMBA_CODE = re.compile(r"@(njit|njit_noalias|shader_function|intrinsic|generated_jit|vectorize)\b|cache=True")


def test_every_module_with_kernels_is_hashed():
    covered = {p for pattern in KERNEL_SOURCES for p in PACKAGE.glob(pattern)}
    with_kernels = {p for p in PACKAGE.rglob("*.py") if NUMBA_CODE.search(p.read_text())}
    assert with_kernels, "the pattern finds no kernels at all"
    assert with_kernels <= covered, sorted(str(p.relative_to(PACKAGE)) for p in with_kernels - covered)


def test_the_digest_follows_the_kernel_sources_only(tmp_path):
    for name in ("raster/rasterize.py", "raster/conventions.py", "cli.py"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(f"# {name}\n")
    first = kernel_sources_digest(tmp_path)
    (tmp_path / "cli.py").write_text("# the command line, edited\n")
    assert kernel_sources_digest(tmp_path) == first  # no kernel there: the cache stays
    (tmp_path / "raster/conventions.py").write_text("SUBPIXEL = 16  # a helper's file, edited\n")
    assert kernel_sources_digest(tmp_path) != first


def _cache_dir(env) -> str:
    code = "import numba, softxenon.raster.jit as j; print(numba.config.CACHE_DIR); print(j.TARGET.tag)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_numba_caches_under_the_target_and_the_digest(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["SOFTXENON_CACHE_DIR"] = str(tmp_path)
    where, tag = _cache_dir(env)
    assert Path(where) == tmp_path / f"numba-{tag}-{kernel_sources_digest()}"
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")  # the user's choice wins
    assert _cache_dir(env)[0] == str(tmp_path / "mine")
