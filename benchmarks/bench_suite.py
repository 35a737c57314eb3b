#!/usr/bin/env python3
"""The test suite's CPU time, of the whole process tree (issue 17, 7c), checkouts alternating.

For each ``--tree LABEL=CHECKOUT`` (default: this checkout) it runs the README's test
command, ``CHECKOUT/.venv/bin/python -m pytest`` (with ``-q -p no:cacheprovider``: no
``.pytest_cache`` written, so no run changes the next), from the checkout's folder, and
prints its wall time, the CPU time (user + system) of **the whole process tree**, and
pytest's last line. This script makes itself the subreaper of the run's descendants
(``bench_startup.become_subreaper``), so the processes that nobody waits for are counted
too: multiprocessing's forkserver and the workers of a ``processes`` pool, a Dask
cluster's processes (``/usr/bin/time`` on pytest misses them). With ``--repeat N`` the
trees alternate N times and the medians are printed, each as a ratio to the first tree.
The processes run with Python's bytecode cache on, as on a user's machine (see
``bench_startup.ENV``).

``--per-file N`` also loads the plugin ``benchmarks/suite/cpu_per_test.py`` and prints
the N test files with the most CPU in the last run of each tree (the pytest process and
the children it waited for: a file's share, not the whole tree's).

Usage::

    python benchmarks/bench_suite.py [--tree now=. --tree base=/path/to/other/checkout]
        [--repeat 1] [--per-file 15] [-- PYTEST ARGS ...]

(``-- tests/test_cli.py -k help``: a part of the suite; the default is all of it.)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_startup import ENV, ROOT, _cpu, become_subreaper, reap_orphans  # noqa: E402

PLUGIN = Path(__file__).resolve().parent / "suite"


def run_suite(checkout: Path, args: list[str], per_test: Path | None = None):
    """``(wall, tree cpu, last line, per-test rows or None)`` of one pytest run in
    ``checkout``."""
    env = dict(ENV)
    cmd = [str(checkout / ".venv" / "bin" / "python"), "-m", "pytest", "-q",
           "-p", "no:cacheprovider"]
    if per_test is not None:
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PLUGIN), env.get("PYTHONPATH"))
                                            if p)
        env["GYROBOT_CPU_PER_TEST"] = str(per_test)
        cmd += ["-p", "cpu_per_test"]
    before = os.times()
    t = time.perf_counter()
    done = subprocess.run([*cmd, *args], capture_output=True, text=True, cwd=checkout,
                          env=env)
    wall = time.perf_counter() - t
    reap_orphans(timeout=30.0)
    tree = _cpu(os.times()) - _cpu(before)
    lines = done.stdout.strip().splitlines() or ["(no output)"]
    if done.returncode not in (0, 1):  # 1: some tests failed (reported, still timed)
        raise SystemExit(f"pytest in {checkout} exited {done.returncode}:\n"
                         f"{done.stdout[-2000:]}\n{done.stderr[-2000:]}")
    rows = json.loads(per_test.read_text()) if per_test is not None else None
    return wall, tree, lines[-1], rows


def per_file(rows: dict) -> Counter:
    """CPU [s] per test file of per-test rows ``{nodeid: [own, children, wall]}``."""
    out = Counter()
    for nodeid, (own, children, _wall) in rows.items():
        out[nodeid.split("::", 1)[0]] += own + children
    return out


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    pytest_args = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", action="append", metavar="LABEL=CHECKOUT",
                    help="a checkout with its .venv (repeatable; the first is the baseline "
                         "of the ratios) [default: this checkout]")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--per-file", type=int, default=0, metavar="N",
                    help="print the N test files with the most CPU (0: none)")
    args = ap.parse_args(argv)
    trees = dict(t.split("=", 1) for t in (args.tree or [f"now={ROOT}"]))
    trees = {label: Path(path).absolute() for label, path in trees.items()}
    reaper = become_subreaper()
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; "
          f"tree cpu: {'the whole process tree' if reaper else 'pytest and its children only'}")
    runs = {label: [] for label in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            for label, checkout in trees.items():
                per_test = Path(tmp) / f"{label}.json" if args.per_file else None
                runs[label].append(run_suite(checkout, pytest_args, per_test))
                wall, tree, last, _ = runs[label][-1]
                print(f"  run {i + 1} {label}: {wall:7.1f} s wall, {tree:7.1f} s cpu: {last}",
                      flush=True)
    first = None
    for label, done in runs.items():
        wall = statistics.median(r[0] for r in done)
        tree = statistics.median(r[1] for r in done)
        first = first or (wall, tree)
        print(f"suite {label:10s} wall {wall:7.1f} s  tree cpu {tree:7.1f} s  "
              f"(x{wall / first[0]:.2f} wall, x{tree / first[1]:.2f} cpu; "
              f"{len(done)} run(s), median): {done[-1][2]}")
        if args.per_file:
            for name, cpu in per_file(done[-1][3]).most_common(args.per_file):
                print(f"    {cpu:8.2f} s  {name}")
    print(f"load average {os.getloadavg()[0]:.2f} at end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
