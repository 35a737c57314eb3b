#!/usr/bin/env python3
"""What a user waits for, counted in instructions: whole ``gyrobot`` processes under
valgrind's callgrind, which counts the instructions each process executes, not seconds.

The seconds of ``benchmarks/bench_startup.py`` move with the machine: this machine's
speed drifted by up to 40 % within a day and its whole-process times vary by +-3 % from
run to run, so that a change worth 2-4 % of a 1-step run cannot be shown in seconds.
Instruction counts do not depend on the machine's speed or load: two runs of the same
gyrobot give the same count to within about 1 % (threads that poll with a timeout, the
progress bar and the garbage collector do not do exactly the same work every time), and
a change shows as a ratio against a baseline counted in the same sitting. They are a
proxy for CPU time, not a measure of it: an instruction that waits for memory costs
more than one that does not, and the kernel's work (system time) is not counted.

The job is ``bench_startup.py``'s (the same arguments, from a temporary folder, with
Python's bytecode cache on), with one run per executable first, not counted, so that the
counted run imports compiled ``.pyc`` files. Every process of the tree is counted once:
``--trace-children=yes`` follows the programs a process starts (``ldconfig``, which fmpy
runs, or a sweep's workers) and ``--dump-before=_Fork`` writes a process's counts before
each fork and starts it again from zero, so that a forked child (a run's supervised
child, a plot's process) counts only what it does itself. Python runs with
``PYTHONHASHSEED=0`` (the same dictionary orders every run).

A 1-step run takes about 40 s under callgrind (about 50 times its normal time), the
Table 1 job about 15 minutes. Usage::

    python benchmarks/bench_instructions.py [--job 1-step|table1]
        [--gyrobot now=.venv/bin/gyrobot --gyrobot base=/path/to/other/.venv/bin/gyrobot]
        [--repeat 1]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_startup import ENV, JOBS, ROOT, job_args  # noqa: E402

#: the environment of the counted processes: bench_startup's, with fixed hashing
COUNT_ENV = {**ENV, "PYTHONHASHSEED": "0"}


def read_counts(folder: Path) -> list[tuple[int, str, int]]:
    """``(pid, command, instructions)`` of every callgrind output file in ``folder`` (a
    process writes one file per part: before each fork and at its exit)."""
    rows = []
    for path in sorted(folder.iterdir()):
        pid, cmd, total = None, "", None
        with open(path, errors="replace") as f:
            for line in f:
                if line.startswith("pid:"):
                    pid = int(line.split()[1])
                elif line.startswith("cmd:"):
                    cmd = line[4:].strip()
                elif line.startswith("totals:"):
                    total = int(line.split()[1])
                    break
        if pid is not None and total is not None:
            rows.append((pid, cmd, total))
    return rows


def split_tree(rows: list[tuple[int, str, int]]) -> dict[str, int]:
    """Instructions of the first process (the lowest pid: the ``gyrobot`` process), of
    the other processes running Python (forked children, a sweep's workers) and of the
    programs run by them (``ldconfig``), and the total."""
    first = min(pid for pid, _, _ in rows)
    out = {"gyrobot": 0, "other python": 0, "programs": 0}
    for pid, cmd, total in rows:
        key = "gyrobot" if pid == first else \
            "other python" if "python" in cmd or "gyrobot" in cmd else "programs"
        out[key] += total
    out["total"] = sum(t for _, _, t in rows)
    return out


def count_tree(valgrind: str, argv: list[str], cwd, env) -> list[tuple[int, str, int]]:
    """Run ``argv`` under callgrind (every process of its tree counted once, see above):
    :func:`read_counts` of its output. Raises SystemExit if it fails."""
    folder = Path(tempfile.mkdtemp(prefix="callgrind_"))
    try:
        done = subprocess.run(
            [valgrind, "--tool=callgrind", "--trace-children=yes", "--dump-before=_Fork",
             f"--callgrind-out-file={folder}/%p.out", *argv],
            capture_output=True, text=True, cwd=cwd, env=env)
        if done.returncode != 0:
            raise SystemExit(f"{' '.join(argv)} failed under callgrind "
                             f"({done.returncode}):\n{done.stderr[-2000:]}")
        return read_counts(folder)
    finally:
        shutil.rmtree(folder)


def count_once(valgrind: str, exe: str, args: list[str], tmp: Path) -> dict[str, int]:
    """The instructions of one ``exe args --out ... --overwrite -q`` process tree
    (:func:`split_tree`)."""
    return split_tree(count_tree(valgrind, [exe, *args, "--out", str(tmp / "out"),
                                            "--overwrite", "-q"], tmp, COUNT_ENV))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--job", choices=sorted(j for j in JOBS if "{fmu}" not in JOBS[j]),
                        default="1-step")
    parser.add_argument("--gyrobot", action="append", metavar="LABEL=PATH",
                        help="an executable to count (repeatable; the first is the baseline "
                             "of the ratios) [default: this checkout's .venv/bin/gyrobot]")
    parser.add_argument("--repeat", type=int, default=1,
                        help="counted runs per executable (the median is printed)")
    args = parser.parse_args(argv)
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        raise SystemExit("bench_instructions.py needs valgrind (Debian: apt install valgrind)")
    exes = dict(g.split("=", 1) for g in (args.gyrobot or
                                         [f"now={ROOT / '.venv' / 'bin' / 'gyrobot'}"]))
    exes = {label: str(Path(exe).absolute()) for label, exe in exes.items()}
    print(f"job {args.job}: instructions counted by callgrind over the whole process tree "
          f"(median of {args.repeat} run(s) each)")
    base = None
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for label, exe in exes.items():
            job = job_args(exe, args.job)
            subprocess.run([exe, *job, "--out", str(tmp / "out"), "--overwrite", "-q"],
                           capture_output=True, cwd=tmp, env=COUNT_ENV, check=True)
            runs = [count_once(valgrind, exe, job, tmp) for _ in range(args.repeat)]
            med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
            base = base or med
            parts = "  ".join(f"{k} {med[k] / 1e6:8.1f} M" for k in med if k != "total")
            spread = (f", runs {min(r['total'] for r in runs) / 1e6:.1f}-"
                      f"{max(r['total'] for r in runs) / 1e6:.1f} M" if len(runs) > 1 else "")
            print(f"{args.job:7s}  {label:8s}  total {med['total'] / 1e6:8.1f} M "
                  f"(x{med['total'] / base['total']:.3f}{spread})  {parts}")
    print(f"machine load average {os.getloadavg()[0]:.2f} (does not change the counts)")


if __name__ == "__main__":
    main()
