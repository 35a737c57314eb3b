"""An experiment's plots, drawn at once: each in a child process forked from this one
(:func:`orchestrator.cosim.supervise.run_child`) once matplotlib and the plot code are
imported, so that on several cores the plot phase takes about its longest plot instead
of their sum (the Table 1 job: three plots of 0.26, 0.55 and 0.83 s of CPU). The children
write into the output folder as this process would (its manifest records their files:
:mod:`orchestrator.results.manifest` appends each entry to the file on disk, and this
process records the files again as they come back). A plot that raises, or whose process
dies, is that plot's error; the others are drawn all the same.

With one plot, one CPU, or no ``fork`` (not POSIX), they are drawn one after the other
in this process.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from pathlib import Path

from orchestrator.sweep.executors import default_workers as _cpus  # the CPUs we may use

#: the thread importing matplotlib while the cases run (:func:`import_meanwhile`)
_IMPORTING: list[threading.Thread] = []


def _import_plotting() -> None:
    import matplotlib.pyplot  # noqa: F401

    import orchestrator.results.plots  # noqa: F401


def import_meanwhile(executor) -> None:
    """Import matplotlib and the plot code from a background thread while the cases run
    in other processes (any executor but ``serial``: this process forks no case's child
    meanwhile), so that the plot phase does not start with it (about 0.5 s);
    :func:`draw_all` waits for the thread before it forks."""
    if getattr(executor, "name", executor) != "serial" and not _IMPORTING:
        thread = threading.Thread(target=_import_plotting, daemon=True,
                                  name="gyrobot-import-plots")
        _IMPORTING.append(thread)
        thread.start()


def draw_all(names: list[str], draw: Callable[[str], list[str]]) -> tuple[list[Path], list[str]]:
    """Draw every plot ``name`` by ``draw(name)`` (which returns the files it wrote).

    Parameters
    ----------
    names : list of str
        The plots, in the order their files are listed.
    draw : callable
        ``draw(name) -> list of str``: draws one plot, returns its files.

    Returns
    -------
    paths : list of pathlib.Path
        The files written, in the order of ``names``.
    errors : list of str
        ``"<name>: <ExceptionType>: <message>"`` for a plot that raised, or
        ``"<name>: the process died (SIGSEGV)"`` and the like for one whose process ended
        before it came back.
    """
    while _IMPORTING:  # never fork while another thread imports
        _IMPORTING.pop().join()
    if len(names) < 2 or _cpus() < 2 or not hasattr(os, "fork"):
        return _serial(names, draw)
    _import_plotting()  # imported once here, inherited by each child
    from orchestrator.cosim.supervise import run_child
    from orchestrator.results import manifest

    ends = {}

    def one(name):
        got = []
        ends[name] = (run_child(lambda send: send(draw(name)), got.append), got)

    threads = [threading.Thread(target=one, args=(n,), name=f"gyrobot-plot-{n}")
               for n in names]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    paths, errors = [], []
    for name in names:
        end, got = ends[name]
        if end.kind == "ok" and got:
            for p in got[0]:
                manifest.wrote(p)  # this process's record of the folder, too
                paths.append(Path(p))
        else:
            errors.append(f"{name}: {end.text}")
    return paths, errors


def _serial(names, draw):
    paths, errors = [], []
    for name in names:
        try:
            paths += [Path(p) for p in draw(name)]
        except Exception as exc:  # a broken plot must not lose the results written
            errors.append(f"{name}: {type(exc).__name__}: {exc}")
    return paths, errors


__all__ = ["draw_all"]
