#!/usr/bin/env python3
"""Write the stage captions into docs/pipeline.md, from softxenon/stages/captions.py.

    python tools/stage_captions.py               # the caption blocks of docs/pipeline.md
    python tools/stage_captions.py --pictures    # and docs/stages/*.png, from the same run

Under each stage picture, docs/pipeline.md has a block

    <!-- stage caption 04_clip_space (tools/stage_captions.py) -->
    > **Picture 4: Clip space and clipping.** Clip space after projection * view * ...
    <!-- end of stage caption -->

which this fills with the caption that ``softxenon stages --size 400x300`` gives the picture
on the bundled scene, numbers and all.  tests/test_stages.py checks the blocks' words
against the captions.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

DOC = REPO / "docs" / "pipeline.md"
PICTURES = REPO / "docs" / "stages"
SIZE = (400, 300)  # the size of the pictures in docs/stages
BLOCK = re.compile(r"(<!-- stage caption (\w+) [^>]*-->\n).*?(<!-- end of stage caption -->)", re.S)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pictures", action="store_true", help="also write docs/stages/*.png")
    args = ap.parse_args(argv)

    from softxenon.commands import save_png
    from softxenon.scene import load_scene_or_obj
    from softxenon.stages import make_stage_images
    from softxenon.stages.page import markdown_caption

    stages = make_stage_images(load_scene_or_obj(None).with_options(size=SIZE))
    quotes = {s.filename[:-4]: markdown_caption(i, s) for i, s in enumerate(stages, 1)}
    doc = DOC.read_text(encoding="utf-8")
    named = [m.group(2) for m in BLOCK.finditer(doc)]
    if sorted(named) != sorted(quotes):
        print(f"{DOC}: the caption blocks name {named}, the pictures are {list(quotes)}", file=sys.stderr)
        return 1
    DOC.write_text(BLOCK.sub(lambda m: m.group(1) + quotes[m.group(2)] + "\n" + m.group(3), doc),
                   encoding="utf-8")
    if args.pictures:
        for s in stages:
            save_png(s.image, PICTURES / s.filename)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
