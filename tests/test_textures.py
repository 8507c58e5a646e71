"""Textures (softxenon.textures): every format/mode to uint8 RGBA, row 0 = bottom row."""

import struct

import numpy as np
import pytest
from PIL import Image

from conftest import MODELS
from softxenon.errors import TextureError
from softxenon.textures import WHITE_TEXTURE, checker_texture, image_to_texture, load_texture

RED, GREEN, BLUE, WHITE = (255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)


def _two_by_two(mode="RGB"):
    """Top row: red, green.  Bottom row: blue, white."""
    img = Image.new("RGB", (2, 2))
    img.putdata([RED, GREEN, BLUE, WHITE])  # putdata fills row by row from the top
    return img.convert(mode)


def test_row_zero_col_zero_is_the_bottom_left_pixel():
    tex = image_to_texture(_two_by_two())
    assert tex.shape == (2, 2, 4) and tex.dtype == np.uint8 and tex.flags.c_contiguous
    assert tuple(tex[0, 0]) == BLUE + (255,)   # bottom-left
    assert tuple(tex[0, 1]) == WHITE + (255,)  # bottom-right
    assert tuple(tex[1, 0]) == RED + (255,)    # top-left
    assert tuple(tex[1, 1]) == GREEN + (255,)  # top-right


def test_non_power_of_two_size_keeps_its_shape():
    img = Image.new("RGB", (5, 3), (10, 20, 30))
    img.putpixel((4, 0), (200, 100, 50))  # top-right pixel
    tex = image_to_texture(img)
    assert tex.shape == (3, 5, 4)
    assert tuple(tex[2, 4]) == (200, 100, 50, 255)  # the top row is the last row


def test_grey_and_grey_alpha():
    grey = Image.fromarray(np.array([[10, 20], [30, 40]], np.uint8))  # mode L
    assert grey.mode == "L"
    tex = image_to_texture(grey)
    assert tex[0, 0].tolist() == [30, 30, 30, 255] and tex[1, 1].tolist() == [20, 20, 20, 255]
    la = Image.merge("LA", [grey, Image.fromarray(np.array([[1, 2], [3, 4]], np.uint8))])
    tex = image_to_texture(la)
    assert tex[0, 0].tolist() == [30, 30, 30, 3]


def test_palette_with_transparency():
    img = Image.new("P", (2, 1))
    img.putpalette([255, 0, 0, 0, 0, 255] + [0] * 762)
    img.putdata([0, 1])
    img.info["transparency"] = 1  # palette entry 1 (blue) is transparent
    tex = image_to_texture(img)
    assert tex[0, 0].tolist() == [255, 0, 0, 255]
    assert tex[0, 1, 3] == 0


def test_sixteen_bit_grey_keeps_the_top_byte():
    values = np.array([[0, 65535], [0x1234, 0xAB00]], np.uint16)
    img = Image.fromarray(values)
    assert img.mode == "I;16"
    tex = image_to_texture(img)
    # bottom row first: 0x1234 -> 0x12, 0xAB00 -> 0xAB
    assert tex[0, :, 0].tolist() == [0x12, 0xAB] and tex[1, :, 0].tolist() == [0, 255]
    assert tex[..., 3].min() == 255
    tex_i = image_to_texture(img.convert("I"))  # 32-bit integer mode, same 16-bit values
    assert np.array_equal(tex_i, tex)


def test_sixteen_bit_png_file(tmp_path):
    path = tmp_path / "grey16.png"
    Image.fromarray(np.array([[0xFF00, 0x0100]], np.uint16)).save(path)
    assert load_texture(path)[0, :, 0].tolist() == [255, 1]


def test_rgba_alpha_is_kept(tmp_path):
    path = tmp_path / "a.png"
    Image.new("RGBA", (1, 1), (1, 2, 3, 4)).save(path)
    assert load_texture(path).tolist() == [[[1, 2, 3, 4]]]


@pytest.mark.parametrize("fmt,options", [
    ("PNG", {}), ("BMP", {}), ("TGA", {"compression": "tga_rle"}),
    ("JPEG", {"quality": 95}), ("JPEG", {"quality": 95, "progressive": True}),
])
def test_file_formats_keep_orientation(tmp_path, fmt, options):
    # 16x16: the top half red, the bottom half blue (big blocks survive JPEG).
    img = Image.new("RGB", (16, 16), RED)
    img.paste(BLUE, (0, 8, 16, 16))
    path = tmp_path / f"img.{fmt.lower()}"
    img.save(path, fmt, **options)
    tex = load_texture(path)
    assert tex.shape == (16, 16, 4)
    tol = 12 if fmt == "JPEG" else 0
    assert np.abs(tex[2, 2, :3].astype(int) - BLUE).max() <= tol   # row 0 side = bottom = blue
    assert np.abs(tex[13, 13, :3].astype(int) - RED).max() <= tol


def _tga_header(width, height, descriptor, image_type=2, bpp=24):
    return struct.pack("<BBBHHBHHHHBB", 0, 0, image_type, 0, 0, 0, 0, 0,
                       width, height, bpp, descriptor)


def test_hand_written_top_left_origin_tga(tmp_path):
    # Uncompressed 24-bit BGR, descriptor bit 5 set: the first stored row is the TOP row.
    top_row = bytes([0, 0, 255, 0, 255, 0])       # red, green (stored as BGR)
    bottom_row = bytes([255, 0, 0, 255, 255, 255])  # blue, white
    path = tmp_path / "top_left.tga"
    path.write_bytes(_tga_header(2, 2, 0x20) + top_row + bottom_row)
    tex = load_texture(path)
    assert tuple(tex[0, 0, :3]) == BLUE and tuple(tex[1, 1, :3]) == GREEN


def test_hand_written_bottom_left_origin_tga(tmp_path):
    # Same picture, descriptor 0: the first stored row is the BOTTOM row.
    bottom_row = bytes([255, 0, 0, 255, 255, 255])
    top_row = bytes([0, 0, 255, 0, 255, 0])
    path = tmp_path / "bottom_left.tga"
    path.write_bytes(_tga_header(2, 2, 0x00) + bottom_row + top_row)
    tex = load_texture(path)
    assert tuple(tex[0, 0, :3]) == BLUE and tuple(tex[1, 1, :3]) == GREEN


def _decode_rle_tga(data: bytes) -> tuple[np.ndarray, int]:
    """A minimal, independent RLE 32-bit TGA decoder: pixels in FILE order, + descriptor."""
    id_len, _, image_type = data[0], data[1], data[2]
    width, height, bpp, descriptor = struct.unpack("<HHBB", data[12:18])
    assert image_type == 10 and bpp == 32
    pos, out, need = 18 + id_len, bytearray(), width * height * 4
    while len(out) < need:
        head = data[pos]
        pos += 1
        count = (head & 0x7F) + 1
        if head & 0x80:
            out += data[pos:pos + 4] * count
            pos += 4
        else:
            out += data[pos:pos + 4 * count]
            pos += 4 * count
    bgra = np.frombuffer(bytes(out), np.uint8).reshape(height, width, 4)
    return bgra[..., [2, 1, 0, 3]], descriptor


def test_tinyrenderer_floor_tga_rle_bottom_up():
    path = MODELS / "tinyrenderer" / "floor_diffuse.tga"
    file_rows, descriptor = _decode_rle_tga(path.read_bytes())
    assert descriptor & 0x20 == 0  # bottom-left origin: the file's first row is the bottom
    tex = load_texture(path)
    assert tex.shape == (600, 600, 4)
    # The file stores the bottom row first, and so does a texture: no net flip.
    assert np.array_equal(tex, file_rows)
    assert not np.array_equal(tex[0], tex[-1])  # the check could tell a flip apart


def test_errors_are_texture_errors(tmp_path):
    with pytest.raises(TextureError, match=r"missing\.png: no such file"):
        load_texture(tmp_path / "missing.png")
    with pytest.raises(TextureError, match="directory"):
        load_texture(tmp_path)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"this is not an image")
    with pytest.raises(TextureError, match=r"junk\.png: "):
        load_texture(junk)
    good = tmp_path / "good.png"
    Image.new("RGB", (64, 64), RED).save(good)
    truncated = tmp_path / "truncated.png"
    truncated.write_bytes(good.read_bytes()[:60])
    with pytest.raises(TextureError, match=r"truncated\.png: "):
        load_texture(truncated)


def test_checker_texture():
    tex = checker_texture(8, 2)
    assert tex.shape == (8, 8, 4) and tex.dtype == np.uint8
    assert tex[0, 0].tolist() == [255, 255, 255, 255]
    assert tex[0, 4].tolist() == [0, 0, 0, 255] and tex[4, 0].tolist() == [0, 0, 0, 255]
    assert tex[7, 7].tolist() == [255, 255, 255, 255]
    assert (tex[..., 0] == 255).sum() == 32  # half the texels are white


def test_white_texture():
    assert WHITE_TEXTURE.shape == (1, 1, 4) and WHITE_TEXTURE.dtype == np.uint8
    assert WHITE_TEXTURE.min() == 255
    with pytest.raises(ValueError):
        WHITE_TEXTURE[0, 0, 0] = 0  # shared by every untextured object: read-only
