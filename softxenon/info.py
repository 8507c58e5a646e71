"""``softxenon info MODEL.obj [--json]``: what an OBJ file holds.

Counts of records (positions, texture coordinates, normals, vertex colours, faces by
number of corners), what the loader made of them (triangles, unique vertices after
indexing, generated normals, objects/groups, materials and their textures) and what it
skipped or found odd (short faces, ``l``/``p``/unknown records, non-finite numbers).
"""

from __future__ import annotations

import json
import sys


def configure(parser) -> None:
    parser.add_argument("model", help="the Wavefront OBJ file to describe")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object instead of text (warnings included)")
    parser.add_argument("--quiet", "-q", action="store_true",
                        help="no progress line while a big file loads")


def run(args) -> int:
    from softxenon import progress
    from softxenon.obj import load_obj

    progress.show_on_terminal(not args.quiet)  # on a terminal, for loads over a second
    mesh = load_obj(args.model)
    report = dict(mesh.stats)
    report["parts"] = [
        {"name": p.name, "material": p.material, "triangles": p.count // 3}
        for p in mesh.parts
    ]
    if args.json:
        report = {"model": str(mesh.path), **report, "warnings": mesh.warnings}
        print(json.dumps(report, indent=2))
        return 0
    print(_text(str(mesh.path), report))
    for warning in mesh.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return 0


def _text(path: str, s: dict) -> str:
    arity = ", ".join(f"{n} with {k} corners" for k, n in sorted(s["faces_by_arity"].items()))
    lines = [
        path,
        f"  positions        {s['positions']}",
        f"  texcoords        {s['texcoords']}",
        f"  normals          {s['normals']}"
        + (f"  ({s['generated_normals']} corners got generated normals)"
           if s["generated_normals"] else ""),
        f"  vertex colours   {s['colors']}",
        f"  faces            {s['faces']}" + (f"  ({arity})" if arity else ""),
        f"  concave faces    {s['concave_faces']}",
        f"  triangles        {s['triangles']}",
        f"  unique vertices  {s['unique_vertices']}",
        f"  objects          {s['objects']}",
        f"  groups           {s['groups']}",
        f"  materials        {s['materials']}  ({s['usemtl']} usemtl)",
    ]
    for name, texture in s["textures"].items():
        lines.append(f"    {name}: {texture or 'no texture'}")
    lines += [
        f"  skipped          {s['skipped_faces']} short faces, {s['lines']} l, "
        f"{s['points']} p, {s['unknown_records']} unknown records",
        f"  non-finite       {s['nonfinite_values']} values",
    ]
    for part in s["parts"]:
        lines.append(f"  part {part['name'] or '(unnamed)'!s:20} "
                     f"material {part['material'] or '(none)'!s:12} "
                     f"{part['triangles']} triangles")
    return "\n".join(lines)
