"""How the captions are shown: the HTML page that ties the stage pictures together, and the
quotes under the pictures of docs/pipeline.md."""

from __future__ import annotations

import html
import re


def stage_html(stages, scene) -> str:
    """index.html: every picture of ``stages`` with its title, caption and code names."""
    w, h = scene.size
    name = html.escape(str(scene.path.name if scene.path else "scene"))
    parts = [f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>softxenon pipeline stages: {name}</title>
<style>
body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em; background: #f6f6f4; color: #222; }}
figure {{ margin: 2.5em 0; }}
img {{ max-width: 100%; image-rendering: pixelated; border: 1px solid #999; background: #000; }}
figcaption {{ margin-top: .5em; line-height: 1.45; }}
code {{ background: #e6e6e0; padding: 0 .25em; }}
nav a {{ margin-right: .8em; white-space: nowrap; }}
</style></head><body>
<h1>The pipeline, stage by stage</h1>
<p>{name} at {w}x{h}, {html.escape(scene.shading)} shading, drawn by <code>softxenon stages</code>:
one picture per stage, in the order the data flows.  Each caption names the module and
function that computed it; <code>docs/pipeline.md</code> has the math.</p>
<nav>"""]
    for i, s in enumerate(stages, 1):
        parts.append(f'<a href="#{s.filename[:-4]}">{i}. {html.escape(s.title)}</a>')
    parts.append("</nav>")
    for i, s in enumerate(stages, 1):
        code = ", ".join(f"<code>{html.escape(c)}</code>" for c in s.code)
        parts.append(f"""<figure id="{s.filename[:-4]}">
<h2>{i}. {html.escape(s.title)}</h2>
<img src="{s.filename}" alt="{html.escape(s.title)}" width="{s.image.shape[1]}" height="{s.image.shape[0]}">
<figcaption>{html.escape(s.caption)}<br>Computed by {code}.</figcaption>
</figure>""")
    parts.append("</body></html>\n")
    return "\n".join(parts)


# a word that would start a list, a heading, a rule or a quote if it began a line
MARKUP = re.compile(r"[-+*]|\d{1,9}[.)]|#{1,6}|=+|-+|>.*")


def markdown_caption(number, stage, width=92) -> str:
    """The caption of picture ``number`` as docs/pipeline.md quotes it: a Markdown block
    quote, wrapped at ``width`` but never inside a code name."""
    code = [f"`{c}`," for c in stage.code]
    code[-1] = code[-1][:-1] + "."
    words = f"**Picture {number}: {stage.title}.** {stage.caption} Computed by".split(" ") + code
    lines = [[]]
    for word in words:
        if lines[-1] and len(" ".join(lines[-1] + [word])) > width - 2 and not MARKUP.fullmatch(word):
            lines.append([])
        lines[-1].append(word)
    return "\n".join("> " + " ".join(line) for line in lines)
