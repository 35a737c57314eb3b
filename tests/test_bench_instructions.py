"""benchmarks/bench_instructions.py counts each process of a tree once: its reading of
callgrind's files, and (one real callgrind run of a shell that forks, about 1 s of CPU)
that a forked child counts only what it does itself, not what its parent did before the
fork (without ``--dump-before=_Fork`` callgrind gives the child the parent's counts too,
and the tree's total would count them twice). The benchmark itself (a gyrobot run under
callgrind, about 40 s) is not run here: docs/benchmarks.md gives its figures."""

import importlib.util
import os
import shutil
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def bench():
    """The benchmark as a module; afterwards this process's ``sys.path`` and modules are
    as before (the script puts the benchmarks' folder on ``sys.path`` and imports
    bench_startup from there)."""
    path = list(sys.path)
    spec = importlib.util.spec_from_file_location("_bench_instructions",
                                                  BENCHMARKS / "bench_instructions.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
    sys.path[:] = path
    sys.modules.pop("bench_startup", None)


def _write(folder: Path, name: str, pid: int, cmd: str, total: int, part=1):
    (folder / name).write_text(f"# callgrind format\nversion: 1\ncreator: callgrind-3.19.0\n"
                               f"pid: {pid}\ncmd:  {cmd}\npart: {part}\n\nevents: Ir\n"
                               f"summary: {total}\ntotals: {total}\n\nfl=(1) x.c\n")


def test_the_parts_of_each_process_are_summed_and_grouped(bench, tmp_path):
    _write(tmp_path, "100.out.1", 100, "/v/bin/gyrobot run x.yaml", 1000, part=1)
    _write(tmp_path, "100.out", 100, "/v/bin/gyrobot run x.yaml", 300, part=2)
    _write(tmp_path, "107.out", 107, "/sbin/ldconfig -p", 8)
    _write(tmp_path, "112.out", 112, "/v/bin/gyrobot run x.yaml", 50)  # forked child
    _write(tmp_path, "130.out", 130, "/usr/bin/python3 -c pass", 20)  # a worker
    (tmp_path / "131.out").write_text("")  # a process killed before it wrote anything
    rows = bench.read_counts(tmp_path)
    assert sorted(rows) == [(100, "/v/bin/gyrobot run x.yaml", 300),
                            (100, "/v/bin/gyrobot run x.yaml", 1000),
                            (107, "/sbin/ldconfig -p", 8),
                            (112, "/v/bin/gyrobot run x.yaml", 50),
                            (130, "/usr/bin/python3 -c pass", 20)]
    assert bench.split_tree(rows) == {"gyrobot": 1300, "other python": 70, "programs": 8,
                                      "total": 1378}


def test_a_forked_child_counts_only_its_own_instructions(bench, tmp_path):
    # the shell loops 1000 times (about 11.6 M instructions), then forks a subshell that
    # exits at once: that child runs a few thousand instructions of its own
    script = "i=0; while [ $i -lt 1000 ]; do i=$((i+1)); done; (exit 0) & wait"
    valgrind = shutil.which("valgrind")
    assert valgrind, "valgrind is not installed (Debian: apt install valgrind)"
    rows = bench.count_tree(valgrind, ["/bin/sh", "-c", script], tmp_path,
                            dict(os.environ))
    pids = sorted({pid for pid, _, _ in rows})
    assert len(pids) == 2
    parent = sum(t for pid, _, t in rows if pid == pids[0])
    child = sum(t for pid, _, t in rows if pid == pids[1])
    assert len([r for r in rows if r[0] == pids[0]]) == 2  # before the fork, and after
    assert parent > 2_000_000
    assert 0 < child < 0.01 * parent
