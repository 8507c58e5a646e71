"""Where the bundled data is: the Xenon scene, the light's marker (``assets/``).

In a checkout (and an editable install) it is ``assets/`` at the top of the repository;
an installed wheel carries the same folder as ``softxenon/assets`` (pyproject.toml maps
the package ``softxenon.assets`` to ``assets/``).  The GLSL sits inside the package
(``softxenon/gl/shaders``) and needs no lookup.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def asset(*parts: str) -> Path:
    """The bundled file ``assets/<parts...>`` (the folder itself with no ``parts``)."""
    installed = _PACKAGE / "assets"
    base = installed if installed.is_dir() else _PACKAGE.parent / "assets"
    return base.joinpath(*parts)
