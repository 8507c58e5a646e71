"""``softxenon bench --case load``: how fast OBJ files load, against trimesh.

The files are generated in a temporary folder, the same way every run (a UV sphere and
fixed random numbers), then each is loaded by ``softxenon.obj.load_obj`` and by
``trimesh.load(path, process=False)`` in fresh processes, interleaved (ours, trimesh,
ours, ...), so that load from other processes hits both alike.  Each child reports its
load time and its peak resident memory (VmHWM).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


# --- the files -------------------------------------------------------------------------

def _sphere_grid(segments: int, rings: int, bumps: float = 0.0):
    """The (rings + 1) x (segments + 1) grid of a unit UV sphere: positions (N, 3) and uvs
    (N, 2), row by row from the north pole.  ``bumps`` moves each point along its radius
    by up to that fraction (fixed random numbers), which bends every quad out of plane."""
    theta = np.linspace(0.0, np.pi, rings + 1)[:, None]
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)[None, :]
    p = np.stack(np.broadcast_arrays(np.sin(theta) * np.sin(phi), np.cos(theta),
                                     np.sin(theta) * np.cos(phi)), axis=-1).reshape(-1, 3)
    if bumps:
        p *= 1.0 + bumps * np.random.default_rng(7).uniform(-1.0, 1.0, (len(p), 1))
    u = np.linspace(0.0, 1.0, segments + 1)[None, :]
    v = 1.0 - np.linspace(0.0, 1.0, rings + 1)[:, None]
    uv = np.stack(np.broadcast_arrays(u, v), axis=-1).reshape(-1, 2)
    return p, uv


def _quads(segments: int, rings: int) -> np.ndarray:
    """1-based corner numbers (cells, 4) of the grid's cells, counter-clockwise from outside."""
    row = segments + 1
    a = (np.arange(rings)[:, None] * row + np.arange(segments)[None, :]).ravel() + 1
    return np.stack([a, a + row, a + row + 1, a + 1], axis=1)


def _lines(fmt: str, rows: np.ndarray) -> str:
    return "".join(fmt % tuple(r) for r in rows.tolist())


def write_sphere_obj(path, segments: int, rings: int, form: str) -> Path:
    """Write a UV-sphere OBJ with ``%.6f`` numbers.  ``form``: "triangles" (v, vt and vn,
    ``f a/a/a b/b/b c/c/c``), "quads" (v only, ``f a b c d``) or "bumpy_quads" (v and vt,
    ``f a/a b/b c/c d/d``, the points moved off the sphere so that the quads are not planar)."""
    path = Path(path)
    p, uv = _sphere_grid(segments, rings, bumps=0.02 if form == "bumpy_quads" else 0.0)
    q = _quads(segments, rings)
    parts = [_lines("v %.6f %.6f %.6f\n", p)]
    if form in ("triangles", "bumpy_quads"):
        parts.append(_lines("vt %.6f %.6f\n", uv))
    if form == "triangles":
        parts.append(_lines("vn %.6f %.6f %.6f\n", p))
        tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]], axis=1).reshape(-1, 3)
        parts.append(_lines("f %d/%d/%d %d/%d/%d %d/%d/%d\n", np.repeat(tris, 3, axis=1)))
    elif form == "quads":
        parts.append(_lines("f %d %d %d %d\n", q))
    elif form == "bumpy_quads":
        parts.append(_lines("f %d/%d %d/%d %d/%d %d/%d\n", np.repeat(q, 2, axis=1)))
    else:
        raise ValueError(f"unknown form {form!r}")
    path.write_text("".join(parts))
    return path


# name -> (segments, rings, form): the files and two more
FILES = {
    "big.obj": (1000, 500, "triangles"),  # 501,501 v/vt/vn, 1M triangles, ~105 MB
    "bigquad.obj": (1000, 500, "quads"),  # the same positions, 500k quads, ~30 MB
    "bumpy.obj": (1000, 500, "bumpy_quads"),  # 500k non-planar quads, v/vt, ~54 MB
    "sphere100k.obj": (316, 158, "triangles"),  # 99,856 triangles, ~9.6 MB
}
RUNS = 3  # loads of each file by each loader, interleaved


# --- measuring ---------------------------------------------------------------------------

_CHILD = """
import json, sys, time
which, path, warm_up = sys.argv[1], sys.argv[2], sys.argv[3]
if which == "softxenon":
    from softxenon.obj import load_obj as load
    load(warm_up)  # the kernels from their disk cache into memory: not what is timed
else:
    import trimesh
    load = lambda p: trimesh.load(p, process=False)
wall, cpu = time.perf_counter(), time.process_time()
load(path)
wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
with open("/proc/self/status") as f:  # VmHWM: ru_maxrss would include the parent's
    peak = next(int(line.split()[1]) / 1024.0 for line in f if line.startswith("VmHWM:"))
print(json.dumps(dict(seconds=wall, cpu_seconds=cpu, peak_mb=peak)))
"""


def _child(which: str, path: Path, warm_up: Path) -> dict:
    proc = subprocess.run([sys.executable, "-c", _CHILD, which, str(path), str(warm_up)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return dict(error=(proc.stderr.strip() or f"exit status {proc.returncode}")[-500:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _command(args: list[str]) -> dict:
    """Wall time and peak memory (of the child, GNU time's %M) of one softxenon command."""
    time_tool = Path("/usr/bin/time")
    cmd = [sys.executable, "-m", "softxenon", *args]
    if time_tool.exists():
        cmd = [str(time_tool), "-f", "%M", *cmd]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        return dict(error=(proc.stderr.strip() or f"exit status {proc.returncode}")[-500:])
    out = dict(seconds=seconds)
    if time_tool.exists():
        out["peak_mb"] = int(proc.stderr.strip().splitlines()[-1]) / 1024.0
    return out


def _summary(runs: list[dict], key: str):
    values = [r[key] for r in runs if key in r]
    if not values:
        return None
    return dict(median=statistics.median(values), low=min(values), high=max(values))


def trimesh_version() -> str | None:
    try:
        from importlib.metadata import version
        return version("trimesh")
    except Exception:  # not installed (it is in the optional "bench" extra)
        return None


def measure(runs: int = RUNS, files=None, commands: bool = True) -> dict:
    """Generate the files, then load each ``runs`` times with softxenon and trimesh in
    fresh processes, interleaved; also time ``softxenon info`` and ``softxenon render``
    of big.obj.  Everything in a temporary folder, removed afterwards."""
    trimesh = trimesh_version()
    out = dict(runs=runs, trimesh=trimesh, files={})
    with tempfile.TemporaryDirectory(prefix="softxenon-load-") as tmp:
        folder = Path(tmp)
        warm_up = write_sphere_obj(folder / "warm_up.obj", 8, 4, "triangles")
        _child("softxenon", warm_up, warm_up)  # fill the kernel caches if they are empty
        if commands:
            _command(["render", str(warm_up), "--size", "64x48", "-q", "-o",
                      str(folder / "warm_up.png")])
        for name, (segments, rings, form) in (files or FILES).items():
            path = write_sphere_obj(folder / name, segments, rings, form)
            ours, theirs = [], []
            for _ in range(runs):
                ours.append(_child("softxenon", path, warm_up))
                if trimesh:
                    theirs.append(_child("trimesh", path, warm_up))
            row = dict(mb=path.stat().st_size / 1e6, softxenon=ours, trimesh=theirs)
            for who, results in (("softxenon", ours), ("trimesh", theirs)):
                for key in ("seconds", "cpu_seconds", "peak_mb"):
                    row[f"{who}_{key}"] = _summary(results, key)
            out["files"][name] = row
            if commands and name == "big.obj":
                out["info_big"] = _command(["info", str(path), "--json", "-q"])
                out["render_big"] = _command(["render", str(path), "--size", "640x480", "-q",
                                              "-o", str(folder / "big.png")])
            path.unlink()
    return out


def format_load(result: dict) -> str:
    """The load bench as a table: medians, with the range of the runs in brackets."""
    def s(summary, unit="", spec=".2f"):
        if summary is None:
            return "-"
        return (f"{summary['median']:{spec}}{unit} ({summary['low']:{spec}}-"
                f"{summary['high']:{spec}})")

    lines = [f"loading OBJ files, {result['runs']} fresh processes each, interleaved "
             f"(softxenon load_obj, warm kernels; trimesh.load(path, process=False)"
             + (f", trimesh {result['trimesh']}" if result["trimesh"] else
                "; trimesh is not installed: pip install softxenon[bench]") + "):"]
    for name, row in result["files"].items():
        ours, theirs = row["softxenon_seconds"], row["trimesh_seconds"]
        errors = [r["error"] for r in row["softxenon"] + row["trimesh"] if "error" in r]
        if errors:
            lines.append(f"  {name}: failed: {errors[0]}")
            continue
        line = (f"  {name} ({row['mb']:.0f} MB): softxenon {s(ours, ' s')}, "
                f"{row['mb'] / ours['median']:.0f} MB/s, CPU {s(row['softxenon_cpu_seconds'], ' s')}, "
                f"peak {s(row['softxenon_peak_mb'], ' MB', '.0f')}")
        if theirs:
            line += (f"; trimesh {s(theirs, ' s')}, peak {s(row['trimesh_peak_mb'], ' MB', '.0f')}"
                     f"; softxenon / trimesh {ours['median'] / theirs['median']:.2f}")
        lines.append(line)
    for key, label in (("info_big", "softxenon info big.obj --json"),
                       ("render_big", "softxenon render big.obj --size 640x480")):
        if key in result:
            e = result[key]
            lines.append(f"  {label}: " + (f"failed: {e['error']}" if "error" in e else
                         f"{e['seconds']:.2f} s wall" + (f", peak {e['peak_mb']:.0f} MB"
                                                         if "peak_mb" in e else "")))
    return "\n".join(lines)
