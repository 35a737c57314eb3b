"""Python's garbage collector while the ``gyrobot`` command starts.

The objects a command's start-up builds (its imports and the loaded description: a
1-step run of ``experiments/closed_loop_circle.yaml`` allocates about 64 000 before it
forks its child) live until the process ends, and at Python's default thresholds the
collector traversed them again and again: about 100 young and 9 middle-generation
collections, 30-45 ms, before that run forked (counted with ``gc.callbacks``, load
1.5).

:func:`pause` (the console script only, :func:`orchestrator.cli.main.main`) raises the
collector's first threshold to :data:`STARTUP_THRESHOLD` for the start-up;
:func:`resume` freezes what was built (``gc.freeze``: never traversed again) and puts
the thresholds back. :func:`resume` runs before any fork of this process (the
supervised child of a run, a pool's workers, a plot's child: none starts with the
raised threshold) and where a command starts its work in this process (``run`` and
``simulate`` once the description is loaded: an in-process run steps at the default
thresholds). Commands that only load (``validate``, ``info``, ``export``), ``build`` and
``plot`` keep the raised threshold: the collector still runs, every
:data:`STARTUP_THRESHOLD` allocations.
"""

from __future__ import annotations

import gc
import os

#: the collector's first threshold while a command starts [allocations; Python's
#: default: 700]: above what a run's start-up allocates (about 64 000, above), so that it
#: does not collect at all, and a bound on what a long start-up leaves uncollected
STARTUP_THRESHOLD = 200_000

_SAVED: list[tuple[int, ...]] = []  # the thresholds pause() replaced, until resume()
_HOOKED = [False]  # resume() registered to run before every fork (once per process)


def pause() -> None:
    """Raise the collector's first threshold to :data:`STARTUP_THRESHOLD` until
    :func:`resume` (which the next fork runs); nothing if paused already, or if the
    collector is off (the caller's choice)."""
    if _SAVED or not gc.isenabled():
        return
    if not _HOOKED[0]:
        _HOOKED[0] = True
        os.register_at_fork(before=resume)
    _SAVED.append(gc.get_threshold())
    gc.set_threshold(STARTUP_THRESHOLD, *_SAVED[0][1:])


def resume() -> None:
    """After :func:`pause`: freeze every object tracked now and put the thresholds back;
    otherwise nothing."""
    if _SAVED:
        gc.freeze()
        gc.set_threshold(*_SAVED.pop())


__all__ = ["STARTUP_THRESHOLD", "pause", "resume"]
