"""``softxenon bench``: the CPU pipeline against OpenGL on llvmpipe, case by case.

Each case is one scene and one draw list, rendered by the CPU pipeline
(:class:`softxenon.render.Renderer`) and by the OpenGL reference
(:class:`softxenon.gl.GLRenderer`, Mesa llvmpipe on EGL) with the same size, shading and
texture filter.  After one warm-up frame of each (numba compile or kernel-cache load,
GL shader compile and buffer/texture upload), frames are timed INTERLEAVED -- cpu, gl,
cpu, gl, ... -- so that load from other processes hits both columns alike.  Both times
include the readback into a numpy image; the GL time runs to glFinish.  The table gives
the median ms per frame of each and the ratio CPU / OpenGL (below 1.0: the CPU is faster).
llvmpipe runs as it comes (GALLIVM_PERF unset), the way a user's OpenGL program would
get it; the reference images use ``no_aos_sampling`` instead, which is slower.

Outside the table (selected by ``--case`` like the rest):

``startup_warm``
    wall time of a fresh ``softxenon render --size 64x48 -q`` with the kernel cache as it is;
``startup_cold``
    a fresh process with an empty kernel cache (temporary SOFTXENON_CACHE_DIR and
    NUMBA_CACHE_DIR) starting as the viewer does, headless: the time to its first frame
    (64x48, Phong: the pipeline's stages, Phong and the light marker's unlit program
    compiled) and until every program the viewer can switch to is ready (Gouraud too),
    the compiles running in worker processes (softxenon.warmup);
``memory_1m``
    peak resident memory (VmHWM, else ru_maxrss) of a fresh process rendering the 1M-triangle
    sphere once on the CPU; for comparison, the 1k-triangle sphere (the process's baseline:
    Python, numpy, numba, kernels) and the 1M sphere through OpenGL.

``viewer``
    the viewer's frame rate on the bundled Xenon scene, blit included: a fresh
    ``softxenon view --continuous --frames 300`` with Phong, then with Gouraud (both at
    the scene's 800x600), then Phong at 1280x720, and the
    mean fps it prints when it closes (its first frame, which loads the kernels, is not
    counted).  It needs an X display: ``$DISPLAY``, or else a private Xvfb that the bench
    starts for the measurement and stops afterwards; with neither it says so and skips.

``serve``
    the browser viewer's frame rate at 800x600, Phong, in a local headless Chromium, and its
    encode time as a share of the render (softxenon/servebench.py); beside the ``viewer``
    case's Phong figure when both run.
``load``
    OBJ loading against trimesh (softxenon/loadbench.py).
"""

from __future__ import annotations

import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

SPHERE_TRIANGLES = {"1k": 1_000, "10k": 10_000, "100k": 100_000, "1m": 1_000_000}
SPHERE_SIZES = {"640": (640, 480), "1280": (1280, 720)}
OVERDRAW_LAYERS = 8


# --- the cases ---------------------------------------------------------------------------

@dataclass
class Case:
    name: str
    size: tuple
    build: Callable  # size -> (Scene, [Draw])
    description: str


def uv_sphere(triangles: int, radius: float = 1.0):
    """A UV sphere of about ``triangles`` triangles as (vertices float32 (N, 8), indices
    uint32): ``stacks`` rings by ``2 * stacks`` segments, 2 triangles per grid cell (the
    ones at the poles are degenerate, as in most UV spheres)."""
    stacks = max(2, int(round(math.sqrt(triangles / 4.0))))
    slices = 2 * stacks
    v = np.linspace(0.0, 1.0, stacks + 1)
    u = np.linspace(0.0, 1.0, slices + 1)
    theta = v * math.pi                  # from the north pole down
    phi = u * 2.0 * math.pi
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    sp, cp = np.sin(phi)[None, :], np.cos(phi)[None, :]
    nx, ny, nz = st * sp, np.broadcast_to(ct, (stacks + 1, slices + 1)), st * cp
    verts = np.empty((stacks + 1, slices + 1, 8), dtype=np.float32)
    verts[..., 0], verts[..., 1], verts[..., 2] = radius * nx, radius * ny, radius * nz
    verts[..., 3] = u[None, :]
    verts[..., 4] = 1.0 - v[:, None]
    verts[..., 5], verts[..., 6], verts[..., 7] = nx, ny, nz
    row = slices + 1
    i = np.arange(stacks)[:, None] * row + np.arange(slices)[None, :]
    a, b, c, d = i, i + row, i + row + 1, i + 1  # counter-clockwise seen from outside
    idx = np.stack([a, b, c, a, c, d], axis=-1).astype(np.uint32).ravel()
    return np.ascontiguousarray(verts.reshape(-1, 8)), idx


def _sphere_scene(size):
    from softxenon.scene import Camera, Light, Scene
    return Scene(size=size, shading="phong",
                 camera=Camera(position=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov=45.0),
                 light=Light(position=(2.0, 2.0, 2.0)))


_checker = None


def _checker_texture():
    global _checker
    if _checker is None:
        from softxenon.textures import checker_texture
        _checker = checker_texture(256, 8)
    return _checker


def _draw(name, vertices, indices):
    from softxenon.scene import Draw, MaterialParams
    return Draw(name=name, vertices=vertices, indices=indices, model=np.eye(4),
                material=MaterialParams(), texture=_checker_texture(), filter="nearest")


def sphere_case(triangles, shading="phong"):
    def build(size):
        vertices, indices = uv_sphere(triangles)
        return _sphere_scene(size).with_options(shading=shading), [_draw("sphere", vertices, indices)]
    return build


def overdraw_case(size, layers=OVERDRAW_LAYERS, shading="phong"):
    """``layers`` textured quads, each covering the whole screen, drawn back to front
    (every one passes the depth test: every pixel is shaded ``layers`` times)."""
    scene = _sphere_scene(size).with_options(shading=shading)
    aspect = size[0] / size[1]
    t = math.tan(math.radians(scene.camera.fov) / 2.0)
    draws = []
    for k in range(layers):
        z = -0.5 * (layers - 1 - k)        # farthest first
        d = 3.0 - z                        # distance from the camera at z = 3
        hy, hx = 1.05 * d * t, 1.05 * d * t * aspect
        verts = np.array([[-hx, -hy, z, 0, 0, 0, 0, 1], [hx, -hy, z, 4, 0, 0, 0, 1],
                          [hx, hy, z, 4, 4, 0, 0, 1], [-hx, hy, z, 0, 4, 0, 0, 1]], dtype=np.float32)
        draws.append(_draw(f"quad{k}", verts, np.array([0, 1, 2, 0, 2, 3], dtype=np.uint32)))
    return scene, draws


def xenon_case(shading):
    def build(size):
        from softxenon.scene import DEFAULT_SCENE, load_scene, prepare
        scene = load_scene(DEFAULT_SCENE).with_options(size=size, shading=shading)
        return scene, prepare(scene)
    return build


def all_cases(scale: float = 1.0) -> list[Case]:
    def sz(wh):
        return (max(1, int(round(wh[0] * scale))), max(1, int(round(wh[1] * scale))))
    cases = [Case(f"xenon_{s}", sz((800, 600)), xenon_case(s), f"bundled Xenon scene, {s}")
             for s in ("phong", "gouraud")]
    # the ratio target holds in both shadings: the spheres and the quads in Gouraud too
    for shading, suffix in (("phong", ""), ("gouraud", "_gouraud")):
        for tname, tris in SPHERE_TRIANGLES.items():
            for sname, size in SPHERE_SIZES.items():
                cases.append(Case(f"sphere_{tname}_{sname}{suffix}", sz(size), sphere_case(tris, shading),
                                  f"UV sphere ~{tname} triangles, {shading}, checker nearest"))
        cases.append(Case(f"overdraw{OVERDRAW_LAYERS}_1280{suffix}", sz((1280, 720)),
                          lambda size, shading=shading: overdraw_case(size, shading=shading),
                          f"{OVERDRAW_LAYERS} full-screen textured {shading} quads, back to front"))
    return cases


EXTRAS = ("startup_warm", "startup_cold", "memory_1m", "viewer", "serve", "load")


# --- measuring -----------------------------------------------------------------------------

def _ms(f):
    t = time.perf_counter()
    f()
    return (time.perf_counter() - t) * 1000.0


def time_case(case: Case, frames: int, renderer, gl):
    scene, draws = case.build(case.size)
    cpu_frame = lambda: renderer.render(scene, draws=draws)  # noqa: E731
    gl_frame = (lambda: gl.render(scene, draws=draws)) if gl is not None else None  # noqa: E731
    cpu_frame()  # warm-up: compile / load the kernels, build the mip chains
    if gl_frame:
        gl_frame()  # warm-up: upload buffers and textures
    cpu, glt = [], []
    for _ in range(frames):
        cpu.append(_ms(cpu_frame))
        if gl_frame:
            glt.append(_ms(gl_frame))
    tris = sum(len(d.indices) // 3 for d in draws)
    row = dict(name=case.name, size=f"{case.size[0]}x{case.size[1]}", shading=scene.shading,
               triangles=tris, draws=len(draws), cpu_ms=statistics.median(cpu), cpu_frames_ms=cpu)
    if glt:
        row.update(gl_ms=statistics.median(glt), gl_frames_ms=glt, ratio=row["cpu_ms"] / statistics.median(glt))
    return row


def _softxenon_cmd(*args):
    return [sys.executable, "-m", "softxenon", *args]


def time_first_frame() -> dict:
    """Wall time of a fresh process rendering one small frame (imports, kernels, draw),
    with the kernel cache as it is."""
    with tempfile.TemporaryDirectory(prefix="softxenon-bench-") as tmp:
        cmd = _softxenon_cmd("render", "--size", "64x48", "-q", "-o", str(Path(tmp) / "out.png"))
        seconds = None
        for _ in range(2):  # the first run makes sure the cache is filled
            t = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True)
            seconds = time.perf_counter() - t
            if proc.returncode != 0:
                return dict(error=(proc.stderr.strip() or f"exit status {proc.returncode}")[-500:])
        return dict(seconds=seconds, message=proc.stderr.strip())


# The viewer's start without a window: its warm-up (the OBJ loader first), the scene read
# once the loader is ready, its first frame, then the rest
_COLD_CHILD = """
from softxenon.render import Renderer, switchable_programs
from softxenon.scene import load_scene_or_obj, planned_draws, prepare, scene_outline
outline = scene_outline(None)
renderer = Renderer()
plans = planned_draws(outline)
wanted = switchable_programs("phong", plans)
renderer.warm_up(wanted, plans, loader=True)
renderer.wait_for_loader()
scene = load_scene_or_obj(None).with_options(size=(64, 48), shading="phong")
draws = prepare(scene, renderer.resources)
renderer.render(scene, draws=draws)
print("first frame", flush=True)
for w in renderer.warmups:
    w.wait([p.name for p in wanted])
print("all ready", ", ".join(p.name for p in wanted), flush=True)
"""


def time_cold_start(child: str = _COLD_CHILD) -> dict:
    """From an empty kernel cache, a fresh process starting as the viewer does: the wall
    time to its first frame and until all the programs it can switch to are ready (the
    moments it prints each, timed here)."""
    with tempfile.TemporaryDirectory(prefix="softxenon-bench-") as tmp:
        env = dict(os.environ, SOFTXENON_CACHE_DIR=str(Path(tmp) / "kernels"), NUMBA_CACHE_DIR=str(Path(tmp) / "numba"))
        times = {}
        with open(Path(tmp) / "stderr.txt", "w+") as err:
            t = time.perf_counter()
            proc = subprocess.Popen([sys.executable, "-c", child], env=env, stdout=subprocess.PIPE, stderr=err,
                                    text=True)
            for line in proc.stdout:
                if line.startswith("first frame"):
                    times["first_frame_seconds"] = time.perf_counter() - t
                elif line.startswith("all ready"):
                    times["all_ready_seconds"] = time.perf_counter() - t
                    times["programs"] = line.split(None, 2)[2].strip().split(", ")
            proc.wait()
            err.seek(0)
            message = err.read().strip()
        if proc.returncode != 0 or len(times) < 3:
            return dict(error=(message or f"exit status {proc.returncode}")[-500:])
        return dict(times, message=message)


_MEMORY_CHILD = """
import json, resource, sys
from softxenon import bench
which, w, h, tris = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
scene, draws = bench.sphere_case(tris)((w, h))
if which == "cpu":
    from softxenon.render import Renderer
    Renderer().render(scene, draws=draws)
else:
    from softxenon.gl import GLRenderer
    GLRenderer("egl", gallivm_perf=None).render(scene, draws=draws)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
try:  # ru_maxrss keeps the parent's high-water mark across fork+exec; VmHWM does not
    with open("/proc/self/status") as f:
        peak = next(int(l.split()[1]) / 1024.0 for l in f if l.startswith("VmHWM:"))
except (OSError, StopIteration):
    pass
print(json.dumps(peak))
"""


def peak_memory(which: str, size, triangles: int = 1_000_000) -> dict:
    proc = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, which, str(size[0]), str(size[1]), str(triangles)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return dict(error=(proc.stderr.strip() or f"exit status {proc.returncode}")[-500:])
    return dict(peak_mb=float(proc.stdout.strip().splitlines()[-1]))


VIEWER_FRAMES = 300  # frames per viewer run (about 3-6 s at the frame rates seen here)
# (the JSON key, shading, window size: None for the scene's, 800x600)
VIEWER_RUNS = (("phong", "phong", None), ("gouraud", "gouraud", None), ("phong_1280x720", "phong", "1280x720"))
# the line `softxenon view` prints on exit (viewer/app.py)
_VIEWER_SUMMARY = re.compile(r"(\d+) frames rendered, ([0-9.]+) fps \(\d+ ms per frame, last size (\d+x\d+), (\w+)\)")


def parse_viewer_summary(text: str) -> dict | None:
    """The viewer's exit line as numbers, or None when there is none."""
    found = _VIEWER_SUMMARY.findall(text)
    if not found:
        return None
    frames, fps, size, shading = found[-1]
    return dict(frames=int(frames), fps=float(fps), size=size, shading=shading)


def start_xvfb(*extra, attempts: int = 5):
    """A private Xvfb on a free display number (with ``extra`` server arguments):
    (display, process), or (None, why not).  The viewer's Xvfb tests use it too."""
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        return None, "no DISPLAY and no Xvfb"
    free = (n for n in range(90, 200)
            if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists())
    for _, n in zip(range(attempts), free):  # another process may take the same number
        proc = subprocess.Popen([xvfb, f":{n}", "-screen", "0", "1920x1080x24", "-nolisten", "tcp", *extra],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 10.0
        while proc.poll() is None and time.monotonic() < deadline:
            if Path(f"/tmp/.X11-unix/X{n}").exists():
                return f":{n}", proc
            time.sleep(0.05)
        stop_xvfb(proc)
    return None, "could not start Xvfb on a free display"


def stop_xvfb(proc):
    proc.terminate()
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def time_viewer(frames: int = VIEWER_FRAMES) -> dict:
    """The viewer's mean frame rate on the bundled Xenon scene, Phong and Gouraud, each in
    a fresh process, on $DISPLAY or on an Xvfb started for it."""
    display, how, xvfb = os.environ.get("DISPLAY"), "DISPLAY", None
    if not display:
        display, xvfb = start_xvfb()
        if display is None:
            return dict(skipped=xvfb)
        how = f"Xvfb {display}, started for this run"
    try:
        out = dict(display=how)
        env = dict(os.environ, DISPLAY=display)
        for key, shading, size in VIEWER_RUNS:
            cmd = _softxenon_cmd("view", "--continuous", "--frames", str(frames), "--shading", shading,
                                 *(["--size", size] if size else []))
            try:
                proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
            except subprocess.TimeoutExpired:
                out[key] = dict(error="no exit within 300 s")
                continue
            summary = parse_viewer_summary(proc.stderr)
            if proc.returncode != 0 or summary is None:
                out[key] = dict(error=(proc.stderr.strip() or f"exit status {proc.returncode}")[-500:])
            else:
                out[key] = summary
        return out
    finally:
        if xvfb is not None:
            stop_xvfb(xvfb)


def cpu_model() -> str:
    """The processor's marketing name (Linux's /proc/cpuinfo), else what platform says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def llvmpipe_vector_width(renderer: str) -> int:
    """The SIMD width llvmpipe compiles for: what its GL_RENDERER says ("llvmpipe (LLVM
    15.0.6, 256 bits)"), else LP_NATIVE_VECTOR_WIDTH, else Mesa's default (the CPU's
    widest vectors, capped at 256 bits)."""
    said = re.search(r"(\d+) bits", renderer)
    if said:
        return int(said.group(1))
    if os.environ.get("LP_NATIVE_VECTOR_WIDTH", "").isdigit():
        return int(os.environ["LP_NATIVE_VECTOR_WIDTH"])
    from softxenon.raster.target import host_vector_bits
    return min(host_vector_bits(), 256)


# --- the command --------------------------------------------------------------------------------

def configure(parser):
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    parser.add_argument("--frames", type=int, default=5, metavar="N",
                        help="timed frames per renderer and case, after one warm-up frame (default 5)")
    parser.add_argument("--case", action="append", default=None, metavar="NAME",
                        help="run only the cases whose name contains NAME, or the one case named NAME "
                             "(repeatable); "
                             "'--case list' lists them")
    parser.add_argument("--size-scale", type=float, default=1.0, metavar="F",
                        help="multiply every case's image size by F (default 1.0; e.g. 0.25 for a quick run)")


def _selected(name, filters, names=()):
    """Whether --case picks this case: a filter that is some case's whole name picks that
    case alone (``sphere_1k_640``, not also ``sphere_1k_640_gouraud``), any other the
    cases whose name contains it."""
    return not filters or any(f.lower() == name.lower() if f.lower() in names else f.lower() in name.lower()
                              for f in filters)


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def format_table(result) -> str:
    rows = [("case", "size", "shading", "triangles", "cpu ms", "gl ms", "cpu/gl")]
    for r in result["cases"]:
        rows.append((r["name"], r["size"], r.get("shading", "-"), str(r["triangles"]), _fmt(r["cpu_ms"], ".1f"),
                     _fmt(r.get("gl_ms"), ".1f"), _fmt(r.get("ratio"), ".2f")))
    if not any("gl_ms" in r for r in result["cases"]):
        rows = [row[:5] for row in rows]  # no OpenGL: the CPU column alone
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = []
    for j, row in enumerate(rows):
        lines.append("  ".join(c.ljust(widths[i]) if i < 3 else c.rjust(widths[i]) for i, c in enumerate(row)))
        if j == 0:
            lines.append("  ".join("-" * w for w in widths))
    m = result["machine"]
    kernels = m["kernels"]
    out = [f"softxenon bench: median of {result['frames']} interleaved frames after warm-up; "
           f"{m['cpus']} CPUs, load {m['load_before']}",
           f"CPU: {m['cpu_model']}; kernels compiled for {kernels['isa']} (LLVM CPU {kernels['cpu_name']})",
           f"GL: {result['gl'].get('renderer', 'unavailable')}"
           + (f", {result['gl']['vector_width']}-bit vectors" if result["gl"].get("vector_width") else "")]
    if result["gl"].get("note"):
        out.append(f"note: {result['gl']['note']}")
    if result["cases"]:
        out += [""] + lines
    extra = result.get("extra", {})
    if extra:
        out.append("")
    if "startup_warm" in extra:
        e = extra["startup_warm"]
        out.append("first frame, fresh process, warm kernel cache: "
                   + (f"{e['seconds']:.2f} s" if "seconds" in e else f"failed: {e['error']}"))
    if "startup_cold" in extra:
        e = extra["startup_cold"]
        out.append("fresh process, cold kernel cache: "
                   + (f"first frame {e['first_frame_seconds']:.1f} s, {', '.join(e['programs'])} all ready "
                      f"{e['all_ready_seconds']:.1f} s" if "all_ready_seconds" in e else f"failed: {e['error']}"))
    if "memory_1m" in extra:
        mem = extra["memory_1m"]
        labels = {"cpu_1m": "1M-triangle sphere, CPU", "cpu_1k": "1k-triangle sphere, CPU (baseline)",
                  "gl_1m": "1M-triangle sphere, OpenGL (comparison)"}
        for which, label in labels.items():
            if which not in mem:
                continue
            e = mem[which]
            out.append(f"peak RSS of a fresh process, {label}, {mem['size']}: "
                       + (f"{e['peak_mb']:.0f} MB" if "peak_mb" in e else f"failed: {e['error']}"))
    if "viewer" in extra:
        out.append(format_viewer(extra["viewer"], result["cases"]))
    if "serve" in extra:
        from softxenon.servebench import format_serve
        out.append(format_serve(extra["serve"], extra.get("viewer")))
    if "load" in extra:
        from softxenon.loadbench import format_load
        out.append(format_load(extra["load"]))
    return "\n".join(out)


def format_viewer(v, cases) -> str:
    if "skipped" in v:
        return (f"viewer frame rate: not measured ({v['skipped']}); "
                f"`softxenon view --continuous --frames {VIEWER_FRAMES}` prints it")
    lines = [f"viewer, bundled Xenon scene, every frame rendered and shown ({v['display']}):"]
    gl = {r["name"]: r.get("gl_ms") for r in cases}
    for key, shading, size in VIEWER_RUNS:
        e = v.get(key)
        if e is None:
            continue
        if "error" in e:
            lines.append(f"  {shading}: failed: {e['error']}")
            continue
        line = f"  {shading}: {e['fps']:.1f} fps ({e['frames']} frames at {e['size']}, blit included)"
        if size is None and gl.get(f"xenon_{shading}"):
            ms = gl[f"xenon_{shading}"]
            line += f"; llvmpipe draws this scene in {ms:.1f} ms ({1000.0 / ms:.0f} fps, without a window)"
        lines.append(line)
    return "\n".join(lines)


def run(args) -> int:
    from softxenon.errors import SoftxenonError

    if args.frames < 1:
        raise SoftxenonError("--frames must be at least 1")
    if not args.size_scale > 0:
        raise SoftxenonError("--size-scale must be positive")
    cases = all_cases(args.size_scale)
    if args.case and [c.lower() for c in args.case] == ["list"]:
        width = max(len(c.name) for c in cases)
        for c in cases:
            print(f"{c.name:{width}s}  {f'{c.size[0]}x{c.size[1]}':9s} {c.description}")
        for e in EXTRAS:
            print(e)
        return 0
    names = {c.name.lower() for c in cases} | set(EXTRAS)
    chosen = [c for c in cases if _selected(c.name, args.case, names)]
    extras = [e for e in EXTRAS if _selected(e, args.case, names)]
    if not chosen and not extras:
        raise SoftxenonError(f"no case matches {' '.join(args.case)} (try --case list)")

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    from softxenon.raster.jit import TARGET
    result = dict(frames=args.frames, size_scale=args.size_scale,
                  machine=dict(cpus=os.cpu_count(), cpu_model=cpu_model(), platform=platform.platform(),
                               python=platform.python_version(), load_before=f"{load[0]:.2f}",
                               kernels=dict(isa=TARGET.isa, cpu_name=TARGET.cpu_name,
                                            llvm_options=list(TARGET.llvm_options))),
                  gl={}, cases=[], extra={})

    gl = None
    if chosen:
        from softxenon.gl import GLUnavailable
        from softxenon.gl.context import configure_llvmpipe
        try:
            configure_llvmpipe()
            from softxenon.gl import GLRenderer
            gl = GLRenderer("egl", gallivm_perf=None)
            result["gl"] = dict(renderer=gl.info.get("GL_RENDERER", "?"), version=gl.info.get("GL_VERSION", "?"),
                                threads=os.environ.get("LP_NUM_THREADS", "default (all cores)"),
                                vector_width=llvmpipe_vector_width(gl.info.get("GL_RENDERER", "")))
        except (GLUnavailable, ImportError) as exc:
            result["gl"] = dict(note=f"OpenGL unavailable, CPU column only: {exc}")
        from softxenon.render import Renderer
        renderer = Renderer()
        result["cpu_threads"] = None
        try:
            for case in chosen:
                if not args.json:
                    print(f"  {case.name} ...", file=sys.stderr, flush=True)
                result["cases"].append(time_case(case, args.frames, renderer, gl))
                result["cpu_threads"] = renderer.pipeline.threads
        finally:
            if gl is not None:
                gl.release()
    for e in extras:
        if not args.json:
            print(f"  {e} ...", file=sys.stderr, flush=True)
        if e == "startup_warm":
            result["extra"][e] = time_first_frame()
        elif e == "startup_cold":
            result["extra"][e] = time_cold_start()
        elif e == "memory_1m":
            size = SPHERE_SIZES["1280"]
            mem = {"size": f"{size[0]}x{size[1]}", "cpu_1m": peak_memory("cpu", size),
                   "cpu_1k": peak_memory("cpu", size, 1_000)}
            if gl is not None or "renderer" in result["gl"] or not chosen:
                mem["gl_1m"] = peak_memory("gl", size)
            result["extra"][e] = mem
        elif e == "viewer":
            result["extra"][e] = time_viewer()
        elif e == "serve":
            from softxenon.servebench import time_serve
            result["extra"][e] = time_serve()
        elif e == "load":
            from softxenon.loadbench import measure
            result["extra"][e] = measure()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    result["machine"]["load_after"] = f"{load[0]:.2f}"
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(format_table(result))
    return 0
