"""The CPU pipeline against the committed OpenGL images in reference/ (no GL needed).

Every case must meet its tolerance (reference/cases.toml [defaults], measured figures
in reference/README.md): at least 99.9% of pixels within 2 levels, coverage mismatch at
most 0.05% of pixels, PSNR at least 45 dB.
"""

import numpy as np
import pytest

from softxenon.compare import background_bytes, compare_images, load_image
from softxenon.gl.cases import load_cases

CASES = load_cases()


def test_cases_file_is_sane():
    names = [c.name for c in CASES]
    assert len(names) == len(set(names)) >= 15
    for c in CASES:
        assert c.size in ((640, 480), (800, 600)), c.name
        assert c.image_path.is_file(), f"{c.name}: run tools/make_reference.py"


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_cpu_matches_the_opengl_reference(case):
    from softxenon.render import render

    scene = case.scene()
    reference = load_image(case.image_path)
    bg = background_bytes(scene.background)
    # the reference itself must show something: a wrong, empty image must not pass
    assert reference.shape == (case.size[1], case.size[0], 3)
    drawn = np.any(reference != np.array(bg, np.uint8), axis=2).mean()
    assert drawn > 0.05, f"{case.name}: the reference is almost all background ({drawn:.1%})"
    assert len(np.unique(reference.reshape(-1, 3), axis=0)) > 50, f"{case.name}: the reference is nearly flat"

    cpu = render(scene)
    m = compare_images(cpu, reference, background=bg)
    tol = case.tolerance
    summary = (f"{case.name}: psnr {m['psnr']:.2f} dB, >2 {100 * m['frac_over_2']:.4f}%, "
               f"coverage {100 * m['coverage_mismatch']:.4f}%, max {m['max_abs']}")
    assert m["frac_over_2"] <= tol["frac_over_2"], summary
    assert m["coverage_mismatch"] <= tol["coverage"], summary
    assert m["psnr"] >= tol["psnr"], summary
