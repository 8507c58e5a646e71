"""Coverage-guided fuzzing of the OBJ and MTL parsers with atheris (libFuzzer), for long
runs by hand; pytest does not collect this file (its name does not start with test_).

    pip install atheris
    mkdir -p /tmp/obj-corpus && cp assets/*.obj assets/xenon/*.obj assets/xenon/*.mtl \\
        tests/data/models/*/*.obj tests/data/models/*/*.mtl /tmp/obj-corpus/
    python tests/fuzz_obj_atheris.py /tmp/obj-corpus -max_total_time=3600 -max_len=65536

libFuzzer adds the inputs it finds interesting to the first corpus folder (hence the
copy) and writes a crashing input to ./crash-<sha1>; replay one with
``python tests/fuzz_obj_atheris.py crash-<sha1>``.  Every input is parsed as an OBJ and
as an MTL; the property is the one tests/test_fuzz_obj.py checks.
"""

import sys
import warnings
from pathlib import Path

import atheris

sys.path.insert(0, str(Path(__file__).resolve().parent))

with atheris.instrument_imports():
    from softxenon.errors import ObjError
    from softxenon.obj import _decode, parse_mtl, parse_obj

from test_fuzz_obj import _physical_lines, check_error, check_material, check_mesh  # noqa: E402

BASE = Path(__file__).resolve().parent.parent / "assets" / "xenon"  # mtllib finds real MTLs


def TestOneInput(data: bytes):
    try:
        text = _decode(data, "f.obj")
    except ObjError as exc:
        check_error(exc, {"f.obj": _physical_lines(data.decode("utf-8", "replace"))})
        return
    lines = {"f.obj": _physical_lines(text), "f.mtl": _physical_lines(text)}
    lines.update({str(p): _physical_lines(p.read_text()) for p in BASE.glob("*.mtl")})
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            check_mesh(parse_obj(text, path="f.obj", base_dir=BASE))
        except ObjError as exc:
            check_error(exc, lines)
        try:
            for mat in parse_mtl(text, path="f.mtl", base_dir=BASE, warnings=[]).values():
                check_material(mat)
        except ObjError as exc:
            check_error(exc, lines)


if __name__ == "__main__":
    atheris.Setup(sys.argv, TestOneInput)
    atheris.Fuzz()
