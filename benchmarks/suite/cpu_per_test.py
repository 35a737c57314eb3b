"""A pytest plugin of ``benchmarks/bench_suite.py`` (not part of gyrobot's tests): loaded
with ``-p cpu_per_test`` and this folder on ``PYTHONPATH``, it records each test's CPU
time (user + system [s], of the pytest process and of the children it waited for, over
the test's set-up, call and tear-down) and its wall time, and writes them as JSON
``{nodeid: [own, children, wall]}`` to the file ``$GYROBOT_CPU_PER_TEST`` at the end."""

import json
import os
import resource
import time

import pytest

_ROWS: dict[str, tuple[float, float, float]] = {}


def _cpu() -> tuple[float, float]:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    own, children = _cpu()
    wall = time.perf_counter()
    yield
    own2, children2 = _cpu()
    _ROWS[item.nodeid] = (own2 - own, children2 - children, time.perf_counter() - wall)


def pytest_sessionfinish(session):
    out = os.environ.get("GYROBOT_CPU_PER_TEST")
    if out:
        with open(out, "w") as f:
            json.dump(_ROWS, f)
