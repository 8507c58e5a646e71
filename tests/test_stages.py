"""``softxenon stages``: one picture per pipeline stage of the bundled scene, an HTML page
that ties them together, and a final picture that is exactly ``softxenon render``'s."""

import re

import numpy as np
import pytest
from PIL import Image

from softxenon import cli
from softxenon.raster.pipeline import Pipeline
from softxenon.scene import load_scene_or_obj
from softxenon.shaders import PHONG
from softxenon.stages import StageImage, clip_draw, make_stage_images
from softxenon.stages.captions import CAPTIONS
from softxenon.stages.page import markdown_caption
from conftest import REPO as ROOT

SIZE = (160, 120)
STAGES = ["01_model_wireframe", "02_world_wireframe", "03_view_wireframe", "04_clip_space",
          "05_screen_triangles", "06_fill_rule_zoom", "07_depth_buffer", "08_perspective_vs_affine",
          "09_normals", "10_texture", "11_mip_levels", "12_ambient", "13_diffuse", "14_specular",
          "15_gouraud_vs_phong", "16_final", "17_buffer_depth", "18_buffer_normals", "19_buffer_uv", "20_buffer_mip",
          "21_buffer_overdraw", "22_buffer_triangles", "23_buffer_wireframe"]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("stages") / "out"   # a new folder: the command creates it
    assert cli.main(["stages", "--size", f"{SIZE[0]}x{SIZE[1]}", "-o", str(d), "-q"]) == 0
    return d


def _image(path):
    return np.asarray(Image.open(path).convert("RGB"))


def test_every_stage_image_is_written_in_pipeline_order(out):
    assert sorted(p.name for p in out.glob("*.png")) == [s + ".png" for s in STAGES]


@pytest.mark.parametrize("name", STAGES)
def test_stage_image_is_not_blank(out, name):
    img = _image(out / f"{name}.png")
    assert img.shape == (SIZE[1], SIZE[0], 3)
    flat = img.reshape(-1, 3)
    colours, counts = np.unique(flat, axis=0, return_counts=True)
    assert len(colours) >= 4                            # more than a background and a label
    assert counts.max() < 0.97 * len(flat)              # no single colour fills the picture
    assert flat.astype(int).std() > 8


def test_the_page_is_written_as_the_pictures_are(out):
    # both through commands.write_file: atomically, and readable as the umask allows
    assert (out / "index.html").stat().st_mode == (out / "16_final.png").stat().st_mode


def test_html_references_every_image_with_a_caption_naming_real_code(out):
    page = (out / "index.html").read_text(encoding="utf-8")
    figures = re.findall(r'<figure id="([^"]+)">.*?<img src="([^"]+)".*?<figcaption>(.*?)</figcaption>',
                         page, re.S)
    assert [f[1] for f in figures] == [s + ".png" for s in STAGES]
    for fig_id, src, caption in figures:
        assert fig_id + ".png" == src
        refs = re.findall(r"<code>(softxenon/[^<:]+\.py)(?:: ([\w.]+))?", caption)
        assert refs, f"{src}: the caption names no module"
        for path, func in refs:
            source = (ROOT / path).read_text(encoding="utf-8")
            if func:  # "clip_triangles", "Renderer.render": each part is defined in that file
                for part in func.split("."):
                    assert re.search(rf"^\s*(def|class) {part}\b", source, re.M), f"{src}: {path}: {func}"
    # the pictures of the stages that the issue lists name the stage functions themselves
    for src, code in [("04_clip_space.png", "softxenon/raster/clip.py: clip_triangles"),
                      ("05_screen_triangles.png", "softxenon/raster/setup.py: setup_triangles"),
                      ("12_ambient.png", "softxenon/shaders/lighting.py: ambient_term"),
                      ("13_diffuse.png", "softxenon/shaders/lighting.py: diffuse_term"),
                      ("14_specular.png", "softxenon/shaders/lighting.py: specular_term")]:
        caption = next(c for _, s, c in figures if s == src)
        assert f"<code>{code}</code>" in caption


def test_final_image_is_exactly_what_render_makes(out, tmp_path):
    rendered = tmp_path / "render.png"
    assert cli.main(["render", "--size", f"{SIZE[0]}x{SIZE[1]}", "-o", str(rendered), "-q"]) == 0
    assert np.array_equal(_image(out / "16_final.png"), _image(rendered))


def test_captions_report_what_the_stages_did():
    # through the API, smaller still: the numbers behind the captions
    scene = load_scene_or_obj(None).with_options(size=(96, 72))
    stages = {s.filename: s for s in make_stage_images(scene)}
    clip = stages["04_clip_space.png"].extra
    assert clip["real"]["made"] == 0                       # nothing in the bundled scene is clipped
    assert clip["demo"]["cut"] > 0 and clip["demo"]["pieces"] > 0 and clip["demo"]["dropped"] > 0
    fill = stages["06_fill_rule_zoom.png"].extra
    assert min(fill["covered"]) > 0 and fill["overlap"] == 0  # a shared edge's pixels are drawn once
    screen = stages["05_screen_triangles.png"].extra
    assert screen["stats"].triangles_set_up == screen["setup"]["kept"]
    assert 0 < screen["setup"]["back"] < screen["setup"]["kept"]
    depth = stages["07_depth_buffer.png"].extra
    assert 0.0 < depth["lo"] < depth["hi"] < 1.0
    assert stages["15_gouraud_vs_phong.png"].extra["differ"] > 0
    assert stages["08_perspective_vs_affine.png"].extra["differ"] > 0


def test_clip_draw_leaves_the_triangles_the_pipeline_rasterizes():
    scene = load_scene_or_obj(None).with_options(size=(64, 48))
    from softxenon.scene import prepare
    from softxenon.shaders import make_uniforms
    from softxenon.raster.texture import build_texture
    cam = scene.camera
    view, proj = cam.view_matrix(), cam.projection_matrix(64 / 48)
    pipe = Pipeline(64, 48)
    tex = build_texture(np.full((1, 1, 4), 255, np.uint8), "nearest")
    for d in prepare(scene)[:4]:
        _, tris, _ = clip_draw(proj @ view @ d.model, d)
        u = make_uniforms(d.model, view, proj, cam.position, scene.light, d.material)
        assert pipe.draw(PHONG, d.vertices, d.indices, u, tex).triangles_clipped == len(tris)


def test_a_missing_parent_folder_is_one_line(tmp_path, capsys):
    assert cli.main(["stages", "--size", "16x12", "-o", str(tmp_path / "no" / "such")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not exist" in err


def test_an_object_of_several_parts_is_drawn_whole():
    # prepare() gives each material part of a mesh only the vertices it uses: the pictures
    # that show whole objects take every part's vertices, each with its own indices
    scene = load_scene_or_obj(ROOT / "tests/data/models/tinyobjloader/cornell_box.obj").with_options(size=(64, 48))
    from softxenon.scene import prepare
    assert len(prepare(scene)) > 1
    stages = {s.filename: s for s in make_stage_images(scene)}
    assert sorted(stages) == [s + ".png" for s in STAGES]


def test_pipeline_md_quotes_the_captions():
    # tools/stage_captions.py writes these blocks; where a caption has a placeholder, the
    # block may have any number or name
    doc = (ROOT / "docs" / "pipeline.md").read_text(encoding="utf-8")
    blocks = re.findall(r"<!-- stage caption (\w+) [^>]*-->\n(.*?)<!-- end of stage caption -->", doc, re.S)
    assert [name for name, _ in blocks] == STAGES
    assert sorted(CAPTIONS) == sorted(name[3:] for name in STAGES)
    mark = "\x00"
    for name, quote in blocks:
        words = CAPTIONS[name[3:]]
        blank = StageImage(name + ".png", words.title, [re.sub(r"{[^{}]*}", mark, c) for c in words.code],
                           re.sub(r"{[^{}]*}", mark, words.template), None)
        expected = " ".join(markdown_caption(int(name[:2]), blank).replace("\n> ", " ").split())
        pattern = ".+?".join(re.escape(part) for part in expected.split(mark))
        assert re.fullmatch(pattern, " ".join(quote.replace("\n> ", " ").split())), name
