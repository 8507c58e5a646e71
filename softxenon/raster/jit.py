"""The one place numba is configured.

``SOFTXENON_NO_JIT=1`` (or the CLI's ``--no-jit``) runs the whole pipeline as plain
Python through numba's own NUMBA_DISABLE_JIT, so a student can step through any stage
in a debugger; the images are the same.
"""

import os

if os.environ.get("SOFTXENON_NO_JIT") == "1":
    os.environ["NUMBA_DISABLE_JIT"] = "1"

import numba  # noqa: E402

njit = numba.njit
JIT_ENABLED = not numba.config.DISABLE_JIT
