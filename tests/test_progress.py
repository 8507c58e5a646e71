"""The progress line of long loads (softxenon.progress): only on a terminal, only after a
second, erased when done; pausing the scanner to report changes nothing it reads."""

from __future__ import annotations

import io

import numpy as np
import pytest

from conftest import MODELS
from softxenon import objscan, progress
from softxenon.cli import main
from softxenon.obj import load_obj

SPOT = MODELS / "spot" / "spot_quadrangulated.obj"


class Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def terminal(monkeypatch):
    """A terminal that shows every task at once, the scanner pausing every 4 kB."""
    stream = Terminal()
    monkeypatch.setattr(progress, "DELAY", 0.0)
    monkeypatch.setattr(objscan, "_PAUSE_EVERY", 4096)
    progress.show_on_terminal(True, stream)
    yield stream
    progress.show_on_terminal(False)


def test_a_long_load_shows_one_line_and_erases_it(terminal):
    load_obj(SPOT)
    text = terminal.getvalue()
    steps = text.split("\r")[1:-2]  # each rewrite starts with a carriage return
    assert steps and all(s.startswith("softxenon: loading spot_quadrangulated.obj: ") for s in steps)
    assert "\n" not in text and text.endswith("\r" + " " * len(steps[0].rstrip()) + "\r")
    percents = [int(s.split(":")[-1].strip().rstrip("%")) for s in steps]
    assert percents == sorted(percents) and percents[-1] == 80


def test_pausing_to_report_changes_nothing(terminal):
    paused = load_obj(SPOT)
    progress.show_on_terminal(False)
    once = load_obj(SPOT)
    assert np.array_equal(paused.vertices, once.vertices)
    assert np.array_equal(paused.indices, once.indices)
    assert paused.stats == once.stats


def test_nothing_is_shown_off_a_terminal_with_q_or_for_quick_loads(monkeypatch):
    monkeypatch.setattr(progress, "DELAY", 0.0)
    for stream, enabled in ((io.StringIO(), True), (Terminal(), False)):
        progress.show_on_terminal(enabled, stream)
        load_obj(SPOT)
        assert stream.getvalue() == ""
    monkeypatch.setattr(progress, "DELAY", 60.0)
    stream = Terminal()
    progress.show_on_terminal(True, stream)
    load_obj(SPOT)
    progress.show_on_terminal(False)
    assert stream.getvalue() == ""


def test_info_takes_q(capsys):
    assert main(["info", "-q", str(SPOT)]) == 0
    assert "spot_quadrangulated.obj" in capsys.readouterr().out


def test_a_first_compile_of_the_loader_is_announced_once(monkeypatch, capsys):
    from softxenon import obj
    monkeypatch.setattr(objscan, "on_disk", lambda: False)
    monkeypatch.setattr(obj, "_compiling_said", False)
    load_obj(SPOT)
    load_obj(SPOT)
    assert capsys.readouterr().err.count("compiling the OBJ loader (first run only") == 1


def test_the_scanner_knows_its_disk_cache():
    load_obj(SPOT)  # compiled or loaded by now, so cached on disk (cache=True)
    assert objscan.on_disk()
