"""Packaging: `softxenon --version`, requirements.lock against pyproject.toml, and a wheel
built from this checkout that works installed in a fresh virtual environment."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from PIL import Image

import softxenon
from softxenon.cli import main
from softxenon.scene import DEFAULT_SCENE, load_scene

REPO = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))


def test_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert re.fullmatch(r"softxenon \d+\.\d+\.\d+\n", out), out
    assert out == f"softxenon {softxenon.__version__}\n"


def test_the_package_version_is_pyprojects():
    assert softxenon.__version__ == PYPROJECT["project"]["version"]


def test_every_folder_of_the_package_and_the_assets_is_packaged():
    """pyproject.toml lists the packages (for the assets mapping): a new folder must be added."""
    def folders(root: Path, name: str) -> set[str]:
        return {".".join((name, *p.relative_to(root).parts)) for p in [root, *root.rglob("*")]
                if p.is_dir() and p.name != "__pycache__" and any(f.is_file() for f in p.iterdir())}

    expected = folders(REPO / "softxenon", "softxenon") | folders(REPO / "assets", "softxenon.assets")
    assert set(PYPROJECT["tool"]["setuptools"]["packages"]) == expected


def _lock() -> dict[str, str]:
    pins = {}
    for line in (REPO / "requirements.lock").read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and version and ";" not in version, f"not an exact pin: {line!r}"
            pins[canonicalize_name(name)] = version
    return pins


def test_the_lock_pins_every_requirement_within_pyprojects_ranges():
    project = PYPROJECT["project"]
    requirements = [Requirement(r) for r in project["dependencies"]]
    requirements += [Requirement(r) for extra in project["optional-dependencies"].values() for r in extra]
    pins = _lock()
    for req in requirements:
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} is not in requirements.lock: run scripts/lock"
        assert req.specifier.contains(pins[name], prereleases=True), \
            f"requirements.lock has {req.name}=={pins[name]}, outside {req}: run scripts/lock"


# ----------------------------------------------------------------------- the wheel

def _run(cmd, **kwargs):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600, **kwargs)
    assert proc.returncode == 0, f"{cmd} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.mark.slow
def test_the_wheel_renders_the_bundled_scene_installed_outside_the_checkout(tmp_path):
    if importlib.util.find_spec("pip") is None or importlib.util.find_spec("ensurepip") is None:
        pytest.skip("needs pip and venv (Debian: python3-venv)")
    # a process that sees neither this checkout nor the suite's virtual environment
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}

    # built from a copy, so that the build leaves nothing in the checkout
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis"))
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", tmp_path / "dist", src], env=env)
    (wheel,) = (tmp_path / "dist").glob("softxenon-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    data = [f"softxenon/assets/{p.relative_to(REPO / 'assets').as_posix()}"
            for p in (REPO / "assets").rglob("*") if p.is_file()]
    data += [f"softxenon/{p.relative_to(REPO / 'softxenon').as_posix()}"
             for pattern in ("*.glsl", "*.html", "*.js") for p in (REPO / "softxenon").rglob(pattern)]
    assert "softxenon/assets/xenon/scene.toml" in data and "softxenon/assets/light.obj" in data
    assert "softxenon/serve/page.html" in data and "softxenon/serve/viewer.js" in data  # softxenon serve's page
    assert sorted(set(data) - names) == []

    # its dependencies at the versions this suite runs with (requirements.lock's, under
    # scripts/test), so that pip takes them from its cache
    pins = tmp_path / "pins.txt"
    pins.write_text("".join(f"{d.metadata['Name']}=={d.version}\n" for d in importlib.metadata.distributions()
                            if d.metadata["Name"] and canonicalize_name(d.metadata["Name"]) != "softxenon"))
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", venv], env=env)
    _run([venv / "bin" / "python", "-m", "pip", "install", "-q", "--disable-pip-version-check",
          "-c", pins, wheel], env=env)

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    command = venv / "bin" / "softxenon"
    assert _run([command, "--version"], cwd=elsewhere, env=env).stdout == f"softxenon {softxenon.__version__}\n"
    where = _run([venv / "bin" / "python", "-c", "from softxenon.paths import asset; print(asset())"],
                 cwd=elsewhere, env=env).stdout.strip()
    assert Path(where).is_relative_to(venv), where  # the wheel's own copy of the assets

    _run([command, "render", "-o", "x.png", "--size", "64x48"], cwd=elsewhere, env=env)
    image = np.asarray(Image.open(elsewhere / "x.png").convert("RGB"))
    assert image.shape == (48, 64, 3)
    background = np.round(np.array(load_scene(DEFAULT_SCENE).background) * 255)
    assert np.any(image != background, axis=2).mean() > 0.5
    # the scene itself, not only its backdrop: the same picture as this checkout renders
    here = softxenon.render(load_scene(DEFAULT_SCENE), size=(64, 48))
    assert np.abs(image.astype(int) - here).max() <= 2
