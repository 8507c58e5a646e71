"""``softxenon compare A.png B.png``: how far apart two renders are.

    from softxenon.compare import compare_images
    m = compare_images(cpu_image, gl_image, background=(5, 8, 23))
    m["psnr"], m["frac_over_2"], m["coverage_mismatch"]

Figures (all over the whole image; a "level" is one step of an 8-bit channel):

psnr                  10 log10(255^2 / MSE) over every channel, in dB; inf when identical
                      (``null`` in --json output)
max_abs, mean_abs     the largest and the mean absolute channel difference
max_abs_per_channel, mean_abs_per_channel   the same for R, G, B
frac_over_1/2/8       the share of pixels whose largest channel difference exceeds 1, 2, 8
coverage_mismatch     the share of pixels that are background in one image and not in the
                      other (a pixel is background when it equals the background colour
                      exactly: both renderers clear to the same bytes).  The background
                      colour is given, or else THE TOP-LEFT PIXEL OF IMAGE A.
pixels, coverage_mismatch_pixels, over_1/2/8_pixels, background, width, height

The diff heat-map (--diff) shows image A dimmed to grey where the images agree, and each
differing pixel in a colour for how far apart it is (1, 2, 3-4, 5-8, 9-16, 17-32, >32
levels), with the scale bar and the headline figures underneath.

Exit status: 0, or 1 when --tolerance N is given and max_abs exceeds N; images of
different sizes, or unreadable files, are a user error (status 2).
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from softxenon.errors import SoftxenonError

# heat-map bins: (lowest difference in the bin, label, colour)
BINS = [
    (1, "1", (40, 90, 255)),
    (2, "2", (0, 200, 220)),
    (3, "3-4", (0, 210, 0)),
    (5, "5-8", (255, 230, 0)),
    (9, "9-16", (255, 130, 0)),
    (17, "17-32", (255, 0, 0)),
    (33, ">32", (255, 0, 255)),
]


def _as_rgb(image) -> np.ndarray:
    a = np.asarray(image)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise SoftxenonError(f"an image must be (H, W, 3) or (H, W, 4), not {a.shape}")
    return np.ascontiguousarray(a[..., :3]).astype(np.uint8, copy=False)


def parse_background(text: str) -> tuple:
    parts = text.split(",")
    try:
        rgb = tuple(int(p.strip()) for p in parts)
    except ValueError:
        rgb = ()
    if len(rgb) != 3 or not all(0 <= c <= 255 for c in rgb):
        raise SoftxenonError(f"--background must be three 0-255 values like 5,8,23, not {text!r}")
    return rgb


def background_bytes(colour) -> tuple:
    """A scene's float background (as Scene.background) as the bytes a renderer clears to."""
    return tuple(int(np.rint(np.clip(float(c), 0.0, 1.0) * 255.0)) for c in colour)


def compare_images(a, b, background=None) -> dict:
    """Compare two (H, W, 3) uint8 images (see the module docstring for the figures).
    ``background`` is an (R, G, B) 0-255 colour; None takes image A's top-left pixel."""
    a, b = _as_rgb(a), _as_rgb(b)
    if a.shape != b.shape:
        raise SoftxenonError(f"the images differ in size: {a.shape[1]}x{a.shape[0]} and {b.shape[1]}x{b.shape[0]}")
    h, w = a.shape[:2]
    n = h * w
    if n == 0:
        raise SoftxenonError("the images are empty")
    diff = np.abs(a.astype(np.int16) - b.astype(np.int16))
    per_pixel = diff.max(axis=2)
    mse = float(np.mean(diff.astype(np.float64) ** 2))
    psnr = math.inf if mse == 0.0 else 10.0 * math.log10(255.0 ** 2 / mse)
    bg = tuple(int(c) for c in (a[0, 0] if background is None else background))
    bg_a = np.all(a == np.array(bg, np.uint8), axis=2)
    bg_b = np.all(b == np.array(bg, np.uint8), axis=2)
    mismatch = int(np.count_nonzero(bg_a != bg_b))
    over = {k: int(np.count_nonzero(per_pixel > k)) for k in (1, 2, 8)}
    return {
        "width": w,
        "height": h,
        "pixels": n,
        "psnr": psnr,
        "mse": mse,
        "max_abs": int(diff.max()),
        "mean_abs": float(diff.mean()),
        "max_abs_per_channel": [int(x) for x in diff.reshape(-1, 3).max(axis=0)],
        "mean_abs_per_channel": [float(x) for x in diff.reshape(-1, 3).mean(axis=0)],
        "frac_over_1": over[1] / n,
        "frac_over_2": over[2] / n,
        "frac_over_8": over[8] / n,
        "over_1_pixels": over[1],
        "over_2_pixels": over[2],
        "over_8_pixels": over[8],
        "background": list(bg),
        "coverage_mismatch": mismatch / n,
        "coverage_mismatch_pixels": mismatch,
    }


def diff_heatmap(a, b, metrics: dict | None = None) -> np.ndarray:
    """The heat-map image (uint8 RGB): A dimmed where equal, binned colours where not,
    and a scale bar with the figures below it."""
    from PIL import Image, ImageDraw, ImageFont

    a, b = _as_rgb(a), _as_rgb(b)
    metrics = metrics or compare_images(a, b)
    per_pixel = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)
    grey = a.astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
    out = np.repeat((grey * 0.3)[..., None], 3, axis=2).astype(np.uint8)
    for lo, _, colour in BINS:
        out[per_pixel >= lo] = colour
    h, w = per_pixel.shape
    bar_h = 34
    canvas_w = max(w, 560)
    canvas = Image.new("RGB", (canvas_w, h + bar_h), (24, 24, 24))
    canvas.paste(Image.fromarray(out), (0, 0))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    x, y = 4, h + 3
    draw.text((x, y), "diff:", fill=(220, 220, 220), font=font)
    x += 34
    for _, label, colour in BINS:
        draw.rectangle([x, y + 1, x + 11, y + 11], fill=colour)
        draw.text((x + 14, y), label, fill=(220, 220, 220), font=font)
        x += 20 + 7 * len(label)
    draw.text((x + 4, y), "levels (0: grey image A)", fill=(160, 160, 160), font=font)
    psnr = metrics["psnr"]
    text = (f"PSNR {'inf' if math.isinf(psnr) else f'{psnr:.2f}'} dB   max {metrics['max_abs']}   "
            f">1 {100 * metrics['frac_over_1']:.3f}%   >2 {100 * metrics['frac_over_2']:.3f}%   "
            f">8 {100 * metrics['frac_over_8']:.3f}%   coverage {100 * metrics['coverage_mismatch']:.3f}%")
    draw.text((4, y + 15), text, fill=(220, 220, 220), font=font)
    return np.asarray(canvas)


def load_image(path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            return np.asarray(img.convert("RGB"))
    except FileNotFoundError:
        raise SoftxenonError(f"{path}: no such file") from None
    except UnidentifiedImageError:
        raise SoftxenonError(f"{path}: not an image file") from None
    except OSError as exc:
        raise SoftxenonError(f"{path}: cannot read image ({exc})") from None


def format_report(m: dict, name_a="A", name_b="B") -> str:
    psnr = m["psnr"]
    lines = [
        f"{name_a} vs {name_b}: {m['width']}x{m['height']}",
        f"  PSNR              {'inf (identical)' if math.isinf(psnr) else f'{psnr:.2f} dB'}",
        f"  max abs           {m['max_abs']}  (R G B: {' '.join(str(x) for x in m['max_abs_per_channel'])})",
        f"  mean abs          {m['mean_abs']:.4f}  (R G B: "
        f"{' '.join(f'{x:.4f}' for x in m['mean_abs_per_channel'])})",
    ]
    for k in (1, 2, 8):
        lines.append(f"  pixels > {k:<2} level{'s' if k > 1 else ' '} {100 * m[f'frac_over_{k}']:8.4f}%  "
                     f"({m[f'over_{k}_pixels']})")
    lines.append(f"  coverage mismatch {100 * m['coverage_mismatch']:8.4f}%  ({m['coverage_mismatch_pixels']}; "
                 f"background {','.join(str(c) for c in m['background'])})")
    return "\n".join(lines)


def configure(parser):
    parser.add_argument("a", metavar="A.png", help="the first image (e.g. the CPU render)")
    parser.add_argument("b", metavar="B.png", help="the second image (e.g. the OpenGL reference)")
    parser.add_argument("--diff", metavar="PATH", default=None, help="write the diff heat-map PNG here")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--tolerance", type=int, default=None, metavar="N",
                        help="exit with status 1 when the largest channel difference exceeds N")
    parser.add_argument("--background", default=None, metavar="R,G,B",
                        help="background colour, 0-255 each, for the coverage figure "
                             "(default: the top-left pixel of A)")


def run(args) -> int:
    if args.tolerance is not None and args.tolerance < 0:
        raise SoftxenonError(f"--tolerance must be 0 or more, not {args.tolerance}")
    background = parse_background(args.background) if args.background else None
    a, b = load_image(args.a), load_image(args.b)
    if a.shape != b.shape:
        raise SoftxenonError(f"{args.a} is {a.shape[1]}x{a.shape[0]} but {args.b} is {b.shape[1]}x{b.shape[0]}")
    m = compare_images(a, b, background)
    if args.diff:
        from softxenon.commands import save_png
        save_png(diff_heatmap(a, b, m), args.diff)
    failed = args.tolerance is not None and m["max_abs"] > args.tolerance
    if args.json:
        out = dict(m, psnr=None if math.isinf(m["psnr"]) else m["psnr"])
        if args.tolerance is not None:
            out["tolerance"] = args.tolerance
            out["pass"] = not failed
        print(json.dumps(out, indent=2))
    else:
        print(format_report(m, args.a, args.b))
        if args.tolerance is not None:
            print(f"  tolerance {args.tolerance}: {'FAIL' if failed else 'pass'} (max abs {m['max_abs']})")
    sys.stdout.flush()
    return 1 if failed else 0
