"""Every user error on the command line is one line on stderr and exit status 2, and a
failed run never leaves a half-written image or a temporary file behind."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from softxenon.cli import main
from conftest import REPO

CORPUS = Path(__file__).resolve().parent / "corpus"
TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def one_error_line(capsys) -> str:
    """The single stderr line of a failed run (and nothing on stdout)."""
    out, err = capsys.readouterr()
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("softxenon: error: ") and "Traceback" not in err
    assert out == ""
    return err[len("softxenon: error: "):-1]


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


@pytest.fixture
def obj(tmp_path):
    path = tmp_path / "tri.obj"
    path.write_text(TRIANGLE)
    return path


# -------------------------------------------------------------------- bad input files

def test_missing_obj(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nope.obj"), "-o", str(tmp_path / "o.png")]) == 2
    assert one_error_line(capsys) == f"{tmp_path / 'nope.obj'}: no such file"


def test_missing_scene(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nope.toml"), "-o", str(tmp_path / "o.png")]) == 2
    assert one_error_line(capsys) == f"{tmp_path / 'nope.toml'}: scene file not found"


def test_bad_toml(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text("[camera\nfov = 45\n")
    assert main(["render", str(scene), "-o", str(tmp_path / "o.png")]) == 2
    assert one_error_line(capsys).startswith(f"{scene}: not valid TOML (")


@pytest.mark.parametrize("toml,message", [
    ("[camera]\nzoom = 2\n", "[camera.zoom] unknown key"),
    ("[camera]\nnear = 1.0\nfar = 1.0\n", "[camera.far] must be greater than near (1.0), not 1.0"),
    ("[camera]\nfov = 0\n", "[camera.fov] must be between 0.01 and 179.0, not 0"),
    ("[render]\nsize = [0, 0]\n", "[render.size] size 0x0 is out of range"),
    ("[[objects]]\nname = 'x'\n", "[objects[0].mesh] is required"),
    ("[[objects]]\nmesh = 'tri.obj'\nscale = 'big'\n", "[objects[0].scale] must be a list of 3"),
])
def test_bad_scene_key(tmp_path, obj, capsys, toml, message):
    scene = tmp_path / "s.toml"
    scene.write_text(toml)
    assert main(["render", str(scene), "-o", str(tmp_path / "o.png")]) == 2
    assert one_error_line(capsys).startswith(f"{scene}: {message}")


def test_broken_obj(tmp_path, capsys):
    assert main(["render", str(CORPUS / "zero_index.obj"), "-o", str(tmp_path / "o.png")]) == 2
    assert one_error_line(capsys) == (f"{CORPUS / 'zero_index.obj'}:4: vertex index 0 in '0' "
                                      "(OBJ indices start at 1)")
    assert not (tmp_path / "o.png").exists() and leftovers(tmp_path) == []


def test_broken_obj_in_a_scene(tmp_path, capsys):
    (tmp_path / "bad.obj").write_text(TRIANGLE.replace("f 1 2 3", "f 1 2 x"))
    scene = tmp_path / "s.toml"
    scene.write_text("[[objects]]\nmesh = 'bad.obj'\n")
    assert main(["render", str(scene), "-o", str(tmp_path / "o.png")]) == 2
    assert one_error_line(capsys) == f"{tmp_path / 'bad.obj'}:4: malformed index 'x' in face vertex 'x'"


# ------------------------------------------------------------------------ bad options

@pytest.mark.parametrize("size,message", [
    ("800by600", "size must look like 800x600, not '800by600'"),
    ("0x0", "size 0x0 is out of range (1..16384 on each side)"),
    ("=-5x5", "size -5x5 is out of range (1..16384 on each side)"),
    ("1x99999", "size 1x99999 is out of range (1..16384 on each side)"),
    ("8x8x8", "size must look like 800x600, not '8x8x8'"),
    ("", "size must look like 800x600, not ''"),
])
def test_bad_size(obj, tmp_path, capsys, size, message):
    args = ["render", str(obj), "-o", str(tmp_path / "o.png")]
    args += [f"--size{size}"] if size.startswith("=") else ["--size", size]
    assert main(args) == 2
    assert one_error_line(capsys) == message
    assert not (tmp_path / "o.png").exists()


@pytest.mark.parametrize("args,message", [
    (["--size", "-5x5"], "argument --size: expected one argument (see 'softxenon render --help')"),
    (["--shading", "flat"], "argument --shading: invalid choice: 'flat' (choose from 'phong', "
                            "'gouraud') (see 'softxenon render --help')"),
    (["--bogus"], "unrecognized arguments: --bogus (see 'softxenon --help')"),
])
def test_usage_errors_are_one_line(obj, tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as info:
        main(["render", str(obj), "-o", str(tmp_path / "o.png")] + args)
    assert info.value.code == 2
    assert one_error_line(capsys) == message


# ----------------------------------------------------------------------- bad outputs

def test_output_into_a_missing_folder(obj, tmp_path, capsys):
    out = tmp_path / "no" / "such" / "o.png"
    assert main(["render", str(obj), "-o", str(out), "--size", "8x6"]) == 2
    assert one_error_line(capsys) == f"{out}: the folder {out.parent} does not exist"
    assert not (tmp_path / "no").exists()


def test_output_under_a_file(obj, tmp_path, capsys):
    out = obj / "o.png"  # tri.obj is a file, not a folder
    assert main(["render", str(obj), "-o", str(out), "--size", "8x6"]) == 2
    assert one_error_line(capsys) == f"{out}: the folder {obj} does not exist"


def test_output_that_is_a_folder(obj, tmp_path, capsys):
    folder = tmp_path / "out.png"
    folder.mkdir()
    assert main(["render", str(obj), "-o", str(folder), "--size", "8x6"]) == 2
    assert one_error_line(capsys) == f"{folder}: is a folder; give the image a file name"
    assert leftovers(tmp_path) == [] and list(folder.iterdir()) == []


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_unwritable_output_folder(obj, capsys):
    # /proc refuses new files even to root (chmod would not stop root)
    assert main(["render", str(obj), "-o", "/proc/softxenon-test.png", "--size", "8x6"]) == 2
    assert one_error_line(capsys).startswith("/proc/softxenon-test.png: cannot write here (")


# ------------------------------------------------------------------- atomic writing

def _existing_png(path: Path) -> bytes:
    Image.fromarray(np.full((2, 3, 3), 77, np.uint8)).save(path)
    return path.read_bytes()


def test_failed_render_leaves_an_existing_output_untouched(tmp_path, capsys):
    out = tmp_path / "o.png"
    before = _existing_png(out)
    stamp = os.stat(out).st_mtime_ns
    assert main(["render", str(CORPUS / "malformed_exponent.obj"), "-o", str(out)]) == 2
    one_error_line(capsys)
    assert out.read_bytes() == before and os.stat(out).st_mtime_ns == stamp
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("failure", [OSError(28, "No space left on device"), KeyboardInterrupt()])
def test_failure_while_writing_leaves_no_file_and_no_temp_file(obj, tmp_path, capsys,
                                                               monkeypatch, failure):
    out = tmp_path / "o.png"
    before = _existing_png(out)

    def save(self, fp, *args, **kwargs):
        fp.write(b"\x89PNG half an image")  # something reaches the disk, then it fails
        raise failure

    monkeypatch.setattr(Image.Image, "save", save)
    code = main(["render", str(obj), "-o", str(out), "--size", "8x6"])
    if isinstance(failure, KeyboardInterrupt):
        assert code == 130
        capsys.readouterr()
    else:
        assert code == 2
        assert one_error_line(capsys).startswith(f"{out}: cannot write the image (")
    assert out.read_bytes() == before  # the old image, whole
    assert leftovers(tmp_path) == []


def test_successful_render_replaces_the_output_and_leaves_no_temp_file(obj, tmp_path, capsys):
    out = tmp_path / "o.png"
    before = _existing_png(out)
    assert main(["render", str(obj), "-o", str(out), "--size", "8x6", "-q"]) == 0
    assert out.read_bytes() != before and Image.open(out).size == (8, 6)
    assert leftovers(tmp_path) == [] and capsys.readouterr().err == ""


# ---------------------------------------------------------- the real command, in a process

def run(*args, cwd):
    return subprocess.run([sys.executable, "-m", "softxenon", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})


@pytest.mark.parametrize("args,message", [
    (["render", "missing.obj"], "{tmp}/missing.obj: no such file"),  # OBJ paths are resolved
    (["render", "tri.obj", "--size", "800by600"], "size must look like 800x600, not '800by600'"),
    (["render", "tri.obj", "--size", "-5x5"],
     "argument --size: expected one argument (see 'softxenon render --help')"),
    (["render", "tri.obj", "-o", "nowhere/o.png", "--size", "4x4"],
     "nowhere/o.png: the folder nowhere does not exist"),
    (["info", "broken.obj"], "broken.obj:4: malformed index 'x' in face vertex 'x'"),
])
def test_in_a_process_errors_are_one_line_and_status_2(tmp_path, args, message):
    (tmp_path / "tri.obj").write_text(TRIANGLE)
    (tmp_path / "broken.obj").write_text(TRIANGLE.replace("f 1 2 3", "f 1 2 x"))
    result = run(*args, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr == f"softxenon: error: {message.format(tmp=tmp_path)}\n"
    assert result.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.obj", "tri.obj"]
