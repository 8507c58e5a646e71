#!/usr/bin/env python3
"""Regenerate reference/: the fixtures, every case's OpenGL image, and the measured
agreement of the CPU pipeline with each (reference/measured.json, and the table in
reference/README.md between the MEASURED markers).

    python tools/make_reference.py                 # everything, EGL backend
    python tools/make_reference.py --only NAME ... # some cases
    python tools/make_reference.py --fixtures      # only rewrite reference/fixtures/
    python tools/make_reference.py --measure       # only re-measure (no new GL images)

The reference images are rendered with GALLIVM_PERF=no_aos_sampling (set by
softxenon.gl.context before Mesa loads; see reference/README.md).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

FIXTURES = REPO / "reference" / "fixtures"

PLANE_OBJ = """\
# A 40 x 40 ground plane in y = 0, uv 0..20 across it (REPEAT tiles the checker 20 times).
# Written by tools/make_reference.py.
v -20 0 20
v 20 0 20
v 20 0 -20
v -20 0 -20
vt 0 0
vt 20 0
vt 20 20
vt 0 20
vn 0 1 0
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""

PLANE_SCENE = """\
# A checkered ground plane seen at a grazing angle: the far rows minify hard, so every
# mip level and the LOD calculation come in.  Written by tools/make_reference.py.
[render]
size = [640, 480]
shading = "phong"
background = [0.2, 0.3, 0.5]

[camera]
position = [0.0, 1.0, 6.0]
target = [0.0, 0.0, -10.0]
fov = 50.0
near = 0.1
far = 60.0

[light]
position = [2.0, 3.0, 2.0]

[[objects]]
name = "plane"
mesh = "plane.obj"
texture = "checker.png"
filter = "mipmap"
material = { ambient = [0.2, 0.2, 0.2], diffuse = [0.8, 0.8, 0.8], specular = [0.4, 0.4, 0.4], shininess = 16.0 }
"""


def write_fixtures():
    from PIL import Image

    from softxenon.textures import checker_texture

    FIXTURES.mkdir(parents=True, exist_ok=True)
    (FIXTURES / "plane.obj").write_text(PLANE_OBJ, encoding="utf-8")
    (FIXTURES / "checker_plane.toml").write_text(PLANE_SCENE, encoding="utf-8")
    tex = checker_texture(256, 8)
    tex[..., 0] = np.where(tex[..., 0] > 0, 255, 40)  # a tint, so channel mistakes show
    tex[..., 2] = np.where(tex[..., 2] > 0, 230, 0)
    Image.fromarray(np.ascontiguousarray(tex[::-1, :, :3])).save(FIXTURES / "checker.png")  # row 0 = v 0


def measure(case, gl_image):
    from softxenon.compare import background_bytes, compare_images
    from softxenon.render import render

    scene = case.scene()
    cpu = render(scene)
    m = compare_images(cpu, gl_image, background=background_bytes(scene.background))
    return {k: m[k] for k in ("psnr", "max_abs", "mean_abs", "frac_over_1", "frac_over_2", "frac_over_8",
                              "coverage_mismatch", "over_2_pixels", "coverage_mismatch_pixels")}


def readme_table(measured: dict) -> str:
    rows = ["| case | size | PSNR dB | max | >1 | >2 | >8 | coverage |", "|---|---|---|---|---|---|---|---|"]
    for name, m in measured.items():
        psnr = "inf" if m["psnr"] is None else f"{m['psnr']:.2f}"
        rows.append(f"| {name} | {m['size']} | {psnr} | {m['max_abs']} | {100 * m['frac_over_1']:.3f}% | "
                    f"{100 * m['frac_over_2']:.4f}% | {100 * m['frac_over_8']:.4f}% | "
                    f"{100 * m['coverage_mismatch']:.4f}% |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--fixtures", action="store_true")
    ap.add_argument("--measure", action="store_true")
    ap.add_argument("--backend", default="egl")
    args = ap.parse_args(argv)
    write_fixtures()
    if args.fixtures:
        return 0
    from softxenon.commands import save_png
    from softxenon.compare import load_image
    from softxenon.gl.cases import REFERENCE_DIR, load_cases
    from softxenon.gl.renderer import GLRenderer

    cases = [c for c in load_cases() if args.only is None or c.name in args.only]
    measured_path = REFERENCE_DIR / "measured.json"
    measured = json.loads(measured_path.read_text()) if measured_path.exists() else {}
    gl = None if args.measure else GLRenderer(args.backend)
    for case in cases:
        if gl is not None:
            image = gl.render(case.scene())
            save_png(image, case.image_path)
        else:
            image = load_image(case.image_path)
        m = measure(case, image)
        m["psnr"] = None if math.isinf(m["psnr"]) else round(m["psnr"], 3)
        m["size"] = f"{case.size[0]}x{case.size[1]}"
        measured[case.name] = m
        print(f"{case.name:28s} psnr {m['psnr']}  max {m['max_abs']:3d}  >2 {100 * m['frac_over_2']:.4f}%  "
              f"cov {100 * m['coverage_mismatch']:.4f}%", file=sys.stderr)
    if gl is not None:
        info = gl.info
        gl.release()
        print(f"renderer: {info['GL_RENDERER']} / {info['GL_VERSION']}", file=sys.stderr)
    order = [c.name for c in load_cases()]
    measured = {k: measured[k] for k in order if k in measured}
    measured_path.write_text(json.dumps(measured, indent=1) + "\n")
    readme = REFERENCE_DIR / "README.md"
    if readme.exists():
        text = readme.read_text()
        start, end = "<!-- MEASURED:START -->", "<!-- MEASURED:END -->"
        if start in text and end in text:
            head, rest = text.split(start, 1)
            _, tail = rest.split(end, 1)
            readme.write_text(head + start + "\n" + readme_table(measured) + "\n" + end + tail)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
