"""The plots drawn at once in forked children (orchestrator/sweep/drawing.py): the same
files, byte for byte, as drawn one after the other in this process; in the order of the
names; recorded in the output folder's manifest by this process too; a plot that raises
or whose process dies is that plot's error while the others are drawn."""

import os
import signal
from pathlib import Path

import pytest

from orchestrator.results import manifest
from orchestrator.sweep import drawing


def _png(folder: Path, name: str, value: float) -> list[str]:
    """A small figure of its own (a line through ``value``) saved by gyrobot's
    save_figure, as every plot is."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from orchestrator.results.figure import save_figure

    fig = Figure(figsize=(2, 1.5))
    ax = fig.add_subplot()
    ax.plot([0, 1, 2], [0, value, 2 * value])
    ax.set_title(f"{name}: {os.getpid()}" if name == "pid" else name)
    return [str(p) for p in save_figure(fig, folder, name, ("png",))]


@pytest.fixture
def two_cores(monkeypatch):
    monkeypatch.setattr(drawing, "_cpus", lambda: 2)


def test_the_children_draw_the_same_files_as_this_process(tmp_path, two_cores, monkeypatch):
    names = ["a", "b", "c"]
    values = {"a": 1.0, "b": -2.0, "c": 3.5}
    par, par_err = drawing.draw_all(names, lambda n: _png(tmp_path / "par", n, values[n]))
    monkeypatch.setattr(drawing, "_cpus", lambda: 1)
    ser, ser_err = drawing.draw_all(names, lambda n: _png(tmp_path / "ser", n, values[n]))
    assert par_err == ser_err == []
    assert [p.name for p in par] == [p.name for p in ser] == ["a.png", "b.png", "c.png"]
    for p, s in zip(par, ser, strict=True):
        assert p.read_bytes() == s.read_bytes()


def test_each_plot_is_drawn_in_a_child_of_this_process(tmp_path, two_cores):
    pids = {}

    def draw(name):
        pids[name] = os.getpid()  # in the child: not seen here
        return _png(tmp_path, name, 1.0) + [f"{tmp_path}/{os.getpid()}.pid"]

    paths, errors = drawing.draw_all(["x", "y"], draw)
    assert errors == [] and pids == {}
    child_pids = {int(p.stem) for p in paths if p.suffix == ".pid"}
    assert len(child_pids) == 2 and os.getpid() not in child_pids


def test_a_plot_that_raises_or_dies_is_its_error_and_the_others_are_drawn(tmp_path, two_cores):
    def draw(name):
        if name == "raises":
            raise ValueError("no data for this plot")
        if name == "dies":
            os.kill(os.getpid(), signal.SIGSEGV)
        return _png(tmp_path, name, 1.0)

    paths, errors = drawing.draw_all(["first", "raises", "dies", "last"], draw)
    assert [p.name for p in paths] == ["first.png", "last.png"]
    assert errors == ["raises: ValueError: no data for this plot",
                      "dies: the process died (SIGSEGV)"]


def test_the_childrens_files_are_in_the_folders_manifest(tmp_path, two_cores, monkeypatch):
    monkeypatch.setattr(manifest, "_OPEN", {})  # this test's manifests only
    here = manifest.open_manifest(tmp_path)
    paths, errors = drawing.draw_all(["p", "q"], lambda n: _png(tmp_path, n, 2.0))
    assert errors == [] and len(paths) == 2
    assert all(here.owns(p) for p in paths)  # this process's record
    again = manifest.open_manifest(tmp_path)  # the record on disk, as the next run reads it
    assert all(again.owns(p) for p in paths)
    assert not manifest.Manifest(tmp_path, "other").foreign(paths)


def test_matplotlib_is_imported_meanwhile_except_for_a_serial_sweep(tmp_path, two_cores,
                                                                   monkeypatch):
    """The import thread starts for an executor in other processes, never for ``serial``
    (this process forks its cases' children), and draw_all waits for it before it forks."""
    started = []
    monkeypatch.setattr(drawing, "_IMPORTING", [])
    monkeypatch.setattr(drawing, "_import_plotting", lambda: started.append("imported"))
    drawing.import_meanwhile("serial")
    assert drawing._IMPORTING == []
    drawing.import_meanwhile("processes")
    drawing.import_meanwhile("processes")  # once
    assert len(drawing._IMPORTING) == 1
    thread = drawing._IMPORTING[0]
    paths, errors = drawing.draw_all(["m", "n"], lambda n: _png(tmp_path, n, 1.0))
    assert errors == [] and len(paths) == 2
    assert not thread.is_alive() and drawing._IMPORTING == []
    assert started == ["imported", "imported"]  # the thread's, then draw_all's own
