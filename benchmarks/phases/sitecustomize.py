"""The tracer of ``benchmarks/bench_phases.py`` (not part of gyrobot): loaded by every
Python process started with this folder on ``PYTHONPATH`` and ``GYROBOT_PHASES`` set to a
file, it wraps the functions named in :data:`TARGETS` once their modules are imported and
appends ``<unix time> <CPU time of the process> <pid> <event>`` lines to that file on
entry (``> module.function [name]``) and exit (``< module.function [name]``; ``name``: the
first argument when it is a name, e.g. a plot's); a forked child inherits the wrapped
functions and its own CPU clock starts at zero."""

import functools
import importlib.abc
import importlib.util
import os
import sys
import time

OUT = os.environ.get("GYROBOT_PHASES")

#: module -> the functions whose entry and exit are logged
TARGETS = {
    "orchestrator.sweep.cases": ["load_experiment"],
    "orchestrator.sweep.runner": ["run_experiment", "_run_pending", "run_case", "_plot",
                                  "draw_plot"],
    "orchestrator.cosim.execution": ["run_system"],
    "orchestrator.cosim.loop": ["run_loop"],
}


def log(event: str) -> None:
    with open(OUT, "a") as f:
        f.write(f"{time.time():.4f} {time.process_time():.4f} {os.getpid()} {event}\n")


def _wrap(module, name: str) -> None:
    fn = getattr(module, name, None)
    if fn is None:
        return
    label = f"{module.__name__.rsplit('.', 1)[-1]}.{name}"

    @functools.wraps(fn)
    def traced(*args, **kwargs):
        # a first argument that is a name (a plot's) is logged after the label
        arg = f" {args[0]}" if args and isinstance(args[0], str) and args[0].isidentifier() \
            else ""
        log(f"> {label}{arg}")
        try:
            return fn(*args, **kwargs)
        finally:
            log(f"< {label}{arg}")

    setattr(module, name, traced)


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path, target=None):
        if fullname not in TARGETS:
            return None
        sys.meta_path.remove(self)
        try:
            spec = importlib.util.find_spec(fullname)
        finally:
            sys.meta_path.insert(0, self)
        if spec is None:
            return None
        load = spec.loader.exec_module

        def exec_module(module):
            load(module)
            for name in TARGETS[fullname]:
                _wrap(module, name)

        spec.loader.exec_module = exec_module
        return spec


if OUT:
    log("start")
    import atexit

    atexit.register(log, "exit")
    sys.meta_path.insert(0, _Finder())
