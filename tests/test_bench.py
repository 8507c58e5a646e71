"""``softxenon bench``: a quick case runs end to end and reports both timings.

No timing asserts: machines are noisy; only that the numbers are there and positive.
"""

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import need_gl
from softxenon import bench
from softxenon.cli import main


def test_uv_sphere_mesh():
    vertices, indices = bench.uv_sphere(10_000)
    assert vertices.dtype == np.float32 and vertices.shape[1] == 8
    assert indices.dtype == np.uint32 and len(indices) % 3 == 0
    assert 9_000 <= len(indices) // 3 <= 11_000
    assert indices.max() < len(vertices)
    r = np.linalg.norm(vertices[:, :3], axis=1)
    assert np.allclose(r, 1.0, atol=1e-5)
    assert np.allclose(vertices[:, 5:8], vertices[:, :3], atol=1e-5)  # normals point outward


def test_case_names_are_unique_and_cover_the_brief():
    names = [c.name for c in bench.all_cases()]
    assert len(names) == len(set(names))
    for n in ("xenon_phong", "xenon_gouraud", "sphere_1k_640", "sphere_1m_1280", "overdraw8_1280"):
        assert n in names
        if not n.startswith("xenon"):  # the ratio target holds in both shadings
            assert f"{n}_gouraud" in names


def test_case_filter_takes_a_whole_name_alone():
    names = {c.name for c in bench.all_cases()}
    assert bench._selected("sphere_1k_640", ["sphere_1k_640"], names)
    assert not bench._selected("sphere_1k_640_gouraud", ["sphere_1k_640"], names)  # a whole name: that case
    assert bench._selected("sphere_1k_640_gouraud", ["sphere_1k"], names)          # a part: every match
    assert bench._selected("sphere_1k_640", ["SPHERE_1K"], names)
    assert bench._selected("viewer", [], names)


def test_gouraud_cases_light_per_vertex():
    cases = {c.name: c for c in bench.all_cases(0.1)}
    for name in ("sphere_1k_640", "overdraw8_1280"):
        scene, _ = cases[name].build(cases[name].size)
        scene_g, _ = cases[f"{name}_gouraud"].build(cases[name].size)
        assert (scene.shading, scene_g.shading) == ("phong", "gouraud")


@pytest.mark.gl
def test_bench_json_quick_case(capsys):
    need_gl("egl")
    assert main(["bench", "--case", "sphere_1k_640", "--frames", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    [row] = result["cases"]
    assert row["name"] == "sphere_1k_640" and row["size"] == "640x480"
    assert row["cpu_ms"] > 0 and row["gl_ms"] > 0
    assert row["ratio"] == pytest.approx(row["cpu_ms"] / row["gl_ms"])
    assert len(row["cpu_frames_ms"]) == len(row["gl_frames_ms"]) == 2
    assert result["extra"] == {}  # startup and memory runs are not selected by this filter
    from softxenon.raster.jit import TARGET
    machine = result["machine"]  # what it ran on: the CPU, the kernels' ISA, llvmpipe's vectors
    assert machine["cpu_model"] and machine["kernels"]["isa"] == TARGET.isa
    assert machine["kernels"]["cpu_name"] == TARGET.cpu_name
    assert result["gl"]["vector_width"] in (128, 256, 512)


def test_llvmpipes_vector_width_is_read_from_its_renderer_string():
    from softxenon.bench import llvmpipe_vector_width
    assert llvmpipe_vector_width("llvmpipe (LLVM 15.0.6, 128 bits)") == 128
    assert llvmpipe_vector_width("llvmpipe (LLVM 19.1.7, 256 bits)") == 256


def test_bench_table_header_names_the_cpu_the_isa_and_llvmpipes_vectors():
    from softxenon.bench import format_table
    result = dict(frames=3, cases=[], extra={}, gl=dict(renderer="llvmpipe (LLVM 15.0.6, 256 bits)", vector_width=256),
                  machine=dict(cpus=2, cpu_model="AMD EPYC 7B13", load_before="0.10",
                               kernels=dict(isa="avx2", cpu_name="x86-64-v3", llvm_options=[])))
    head = format_table(result).splitlines()
    assert head[1] == "CPU: AMD EPYC 7B13; kernels compiled for avx2 (LLVM CPU x86-64-v3)"
    assert head[2] == "GL: llvmpipe (LLVM 15.0.6, 256 bits), 256-bit vectors"


def test_cold_start_times_the_first_frame_and_all_programs_ready():
    # the plumbing, with a child that only says its two lines (the real one compiles for
    # tens of seconds: test_render and test_viewer_xvfb run cold starts)
    child = ("import os, time; assert 'bench' in os.environ['SOFTXENON_CACHE_DIR']; "
             "print('first frame', flush=True); time.sleep(0.2); print('all ready phong, unlit, gouraud', flush=True)")
    e = bench.time_cold_start(child)
    assert 0 < e["first_frame_seconds"] < e["all_ready_seconds"] and e["programs"] == ["phong", "unlit", "gouraud"]
    assert "error" in bench.time_cold_start("raise SystemExit('no kernels today')")
    machine = dict(cpus=2, cpu_model="x", load_before="0.00", kernels=dict(isa="avx2", cpu_name="x86-64-v3"))
    text = bench.format_table(dict(frames=1, machine=machine, gl={}, cases=[],
                                   extra={"startup_cold": e, "startup_warm": dict(seconds=1.25)}))
    assert "first frame, fresh process, warm kernel cache: 1.25 s" in text
    assert "fresh process, cold kernel cache: first frame " in text and "phong, unlit, gouraud all ready" in text


def test_bench_unknown_case_is_a_user_error(capsys):
    assert main(["bench", "--case", "no_such_case"]) == 2
    assert "no case matches" in capsys.readouterr().err


def test_bench_without_gl_prints_the_cpu_column_alone(monkeypatch, capsys):
    from softxenon.gl import GLUnavailable, renderer

    def no_gl(backend, gallivm_perf=None):
        raise GLUnavailable("no OpenGL egl stack (test)")

    monkeypatch.setattr(renderer, "create_context", no_gl)
    assert main(["bench", "--case", "sphere_1k_640", "--frames", "1", "--size-scale", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "CPU column only" in out
    assert "cpu ms" in out and "gl ms" not in out
    assert main(["bench", "--case", "sphere_1k_640", "--frames", "1", "--size-scale", "0.1", "--json"]) == 0
    [row] = json.loads(capsys.readouterr().out)["cases"]
    assert row["cpu_ms"] > 0 and "gl_ms" not in row and "ratio" not in row


# --- the viewer's frame rate ---------------------------------------------------------------

def test_viewer_summary_line_is_parsed():
    text = ("softxenon: viewer on llvmpipe ...; press H for help\n"
            "softxenon: 300 frames rendered, 62.3 fps (16 ms per frame, last size 800x600, phong)\n")
    assert bench.parse_viewer_summary(text) == dict(frames=300, fps=62.3, size="800x600", shading="phong")
    assert bench.parse_viewer_summary("softxenon: cannot open the viewer window: no display") is None


def test_bench_viewer_without_a_display_says_so(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr(bench.shutil, "which", lambda name: None)  # no Xvfb either
    assert main(["bench", "--case", "viewer", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["extra"] == {"viewer": {"skipped": "no DISPLAY and no Xvfb"}}
    assert main(["bench", "--case", "viewer"]) == 0
    assert "viewer frame rate: not measured (no DISPLAY and no Xvfb)" in capsys.readouterr().out


def test_viewer_line_puts_llvmpipe_beside_it():
    v = {"display": "DISPLAY", "phong": dict(frames=300, fps=62.5, size="800x600", shading="phong"),
         "gouraud": dict(error="exit status 1")}
    text = bench.format_viewer(v, [{"name": "xenon_phong", "gl_ms": 25.0}])
    assert "phong: 62.5 fps (300 frames at 800x600, blit included); llvmpipe draws this scene in 25.0 ms (40 fps" in text
    assert "gouraud: failed: exit status 1" in text


@pytest.mark.xvfb
def test_bench_viewer_starts_and_stops_its_own_xvfb(monkeypatch):
    import shutil
    if shutil.which("Xvfb") is None:
        if os.environ.get("CI"):
            pytest.fail("CI must have Xvfb")
        pytest.skip("Xvfb not installed (apt-get install xvfb)")
    monkeypatch.delenv("DISPLAY", raising=False)
    before = set(os.listdir("/tmp/.X11-unix")) if os.path.isdir("/tmp/.X11-unix") else set()
    v = bench.time_viewer(frames=12)
    assert v["display"].startswith("Xvfb :") and v["display"].endswith("started for this run")
    for shading in ("phong", "gouraud"):
        assert v[shading]["frames"] == 12 and v[shading]["size"] == "800x600", v[shading]
        assert v[shading]["shading"] == shading and v[shading]["fps"] > 0
    display = v["display"].split()[1]
    assert f"X{display[1:]}" not in set(os.listdir("/tmp/.X11-unix")) - before  # stopped again


# --- the browser viewer's frame rate ------------------------------------------------------

def test_serve_case_reports_its_rate_beside_the_window(monkeypatch):
    from softxenon import servebench
    s = dict(fps=45.0, size="800x600", shading="phong", format="jpeg", render_ms=20.0, encode_ms=3.0,
             encode_share=0.15)
    line = servebench.format_serve(s, {"phong": {"fps": 50.0}})
    assert "45.0 fps at 800x600" in line and "15 % of the render" in line and "90 % of the window's 50.0 fps" in line
    cpu = dict(server=18.04, browser=0.8, renderer=4.75, **{"gpu-process": 1.0})
    line = servebench.format_serve(dict(s, cpu_ms=cpu), None)
    assert line.endswith("\n  CPU ms per frame drawn: server 18.0, renderer 4.8, gpu-process 1.0, browser 0.8")
    monkeypatch.setattr(servebench.shutil, "which", lambda name: None)
    assert servebench.time_serve() == {"skipped": "needs Debian's chromium and chromium-driver "
                                                  "(scripts/test installs them)"}
    assert "not measured (needs Debian's chromium" in servebench.format_serve(servebench.time_serve(), None)

def test_cpu_seconds_sums_a_process_tree_by_chromium_type():
    from softxenon import servebench
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        seconds = servebench.cpu_seconds(os.getpid())
    finally:
        child.kill()
        child.wait()
    # this process and its child (neither Chromium): this one is "server", the child "other"
    assert {"server", "other"} <= set(seconds)
    assert 0 < seconds["server"] <= time.process_time() + 0.1  # its own CPU time, in seconds


def test_the_serve_case_stops_its_server_with_sigint_even_as_a_background_job():
    # a shell's background job ignores SIGINT, and so would the server it starts, which then
    # never prints its summary: the child started inside must take SIGINT again
    probe = ("import signal, subprocess, sys; from softxenon import servebench; "
             "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
             "with servebench._interruptible_children():\n"
             "    child = subprocess.run([sys.executable, '-c', 'import signal; print(signal.getsignal(signal.SIGINT))'],"
             " capture_output=True, text=True)\n"
             "print(child.stdout.strip(), signal.getsignal(signal.SIGINT) is signal.SIG_IGN)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["<built-in", "function", "default_int_handler>", "True"]  # the child's, this one's
