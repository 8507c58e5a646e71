"""softxenon.compare: the figures, the heat-map and the command's exit statuses."""

import json
import math

import numpy as np
import pytest
from PIL import Image

from softxenon.cli import main
from softxenon.compare import compare_images, diff_heatmap, parse_background
from softxenon.errors import SoftxenonError

KEYS = ("psnr", "max_abs", "mean_abs", "frac_over_1", "frac_over_2", "frac_over_8", "coverage_mismatch")


def image(h=10, w=20, colour=(10, 20, 30)):
    a = np.empty((h, w, 3), np.uint8)
    a[...] = colour
    return a


def test_identical_images():
    a = image()
    m = compare_images(a, a.copy())
    assert math.isinf(m["psnr"]) and m["max_abs"] == 0 and m["mean_abs"] == 0.0
    assert m["frac_over_1"] == m["frac_over_2"] == m["frac_over_8"] == m["coverage_mismatch"] == 0.0


def test_figures_on_a_known_difference():
    a, b = image(), image()
    b[0, 0] = (11, 20, 30)        # 1 level: not "over 1"
    b[1, 1] = (10, 23, 30)        # 3 levels: over 1 and 2
    b[2, 2] = (10, 20, 39)        # 9 levels: over 1, 2 and 8
    m = compare_images(a, b, background=(0, 0, 0))
    n = 200
    assert m["max_abs"] == 9 and m["max_abs_per_channel"] == [1, 3, 9]
    assert m["frac_over_1"] == 2 / n and m["frac_over_2"] == 2 / n and m["frac_over_8"] == 1 / n
    mse = (1 + 9 + 81) / (3 * n)
    assert m["psnr"] == pytest.approx(10 * math.log10(255 ** 2 / mse))
    assert m["mean_abs"] == pytest.approx(13 / (3 * n))
    assert m["mean_abs_per_channel"] == pytest.approx([1 / n, 3 / n, 9 / n])


def test_coverage_mismatch_uses_the_background():
    a, b = image(colour=(0, 0, 0)), image(colour=(0, 0, 0))
    a[3:5, 3:5] = 200     # an object in both...
    b[3:5, 3:6] = 200     # ...one column wider in b
    m = compare_images(a, b)  # default background: a's top-left pixel (black)
    assert m["background"] == [0, 0, 0]
    assert m["coverage_mismatch_pixels"] == 2 and m["coverage_mismatch"] == 2 / 200
    # a background colour nothing has: no pixel is background, so nothing mismatches
    assert compare_images(a, b, background=(1, 2, 3))["coverage_mismatch"] == 0.0


def test_different_sizes_are_an_error():
    with pytest.raises(SoftxenonError, match="differ in size"):
        compare_images(image(10, 20), image(10, 21))


def test_rgba_and_grey_inputs():
    a = image()
    rgba = np.concatenate([a, np.full(a.shape[:2] + (1,), 255, np.uint8)], axis=2)
    assert compare_images(a, rgba)["max_abs"] == 0
    assert compare_images(np.zeros((4, 4), np.uint8), np.zeros((4, 4, 3), np.uint8))["max_abs"] == 0


def test_heatmap_marks_the_differing_pixels():
    a, b = image(40, 60), image(40, 60)
    b[5, 5] = (10, 20, 130)  # 100 levels: the top bin
    heat = diff_heatmap(a, b)
    assert heat.shape[0] > 40 and heat.shape[1] >= 60  # the scale bar below
    assert tuple(heat[5, 5]) == (255, 0, 255)
    assert heat[6, 6].max() < 40  # agreeing pixels: dim grey


def test_parse_background():
    assert parse_background("5, 8,23") == (5, 8, 23)
    for bad in ("5,8", "a,b,c", "0,0,256"):
        with pytest.raises(SoftxenonError):
            parse_background(bad)


def _write(path, a):
    Image.fromarray(a).save(path)
    return str(path)


def test_command(tmp_path, capsys):
    a, b = image(), image()
    b[0, 1] = (10, 20, 35)
    pa, pb = _write(tmp_path / "a.png", a), _write(tmp_path / "b.png", b)
    diff = tmp_path / "d.png"
    assert main(["compare", pa, pb, "--json", "--diff", str(diff)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert all(k in out for k in KEYS)
    assert out["max_abs"] == 5 and diff.is_file()
    assert main(["compare", pa, pb, "--tolerance", "5"]) == 0
    assert main(["compare", pa, pb, "--tolerance", "4"]) == 1
    assert "FAIL" in capsys.readouterr().out
    assert main(["compare", pa, pa, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["psnr"] is None  # identical: inf, as JSON null


def test_command_errors(tmp_path, capsys):
    pa = _write(tmp_path / "a.png", image(10, 20))
    pb = _write(tmp_path / "b.png", image(12, 20))
    assert main(["compare", pa, pb]) == 2
    err = capsys.readouterr().err
    assert "20x10" in err and "20x12" in err and err.count("\n") == 1
    assert main(["compare", pa, str(tmp_path / "missing.png")]) == 2
    assert main(["compare", pa, pa, "--background", "1,2"]) == 2
