#!/usr/bin/env python3
"""How long Ctrl-C / SIGTERM take to end ``gyrobot run``: the seconds from the signal to
the process's end (its files written), median of ``--repeat`` runs, per scenario.

The FMU is the robustness tests' faulty C FMU (tests/robust/faulty_fmu, compiled here
with the system C compiler into a temporary folder), ``stop`` 1000 s at 0.05 s (10^7 s,
a row every 1000 s, for ``stepping``):

- ``single/hang``, ``single/busy``: one system run whose FMU, from t = 0.35 s on, hangs
  in doStep (a sleep loop) or is busy in it (a loop burning the CPU): the signal is
  forwarded to the supervised child, which cannot act on it; it is killed after
  ``GRACE`` (0.5 s) and the rows are written;
- ``single/stepping``: a healthy FMU stepping (the signal is acted on at the next check);
- ``serial/hang``, ``processes/hang`` (and ``dask/hang`` with ``--dask``): a one-case
  experiment on that executor, its case hanging.

SIGTERM is sent to gyrobot alone (``kill``), SIGINT (``--signal INT``) to its process
group (a terminal's Ctrl-C). The signal is sent 0.5 s after the run's partial rows file
appears (written from 1 s after the first rows; the fault fires at t = 0.35 s of
simulated time, within milliseconds of the start). The load average
is printed: under load the figures grow (the writing of the files after the kill is
included).

With ``--base DIR`` (another checkout of gyrobot, e.g. ``git worktree add --detach DIR
main`` with its compiled loop copied in) every scenario alternates a run of that checkout
and a run of this one (each as ``python -m orchestrator.cli`` of this venv's Python with
``PYTHONPATH`` set to its checkout) and prints both medians and their ratio.

Usage::

    python benchmarks/bench_interrupt.py [--repeat 5] [--signal TERM|INT] [--dask]
                                         [--base DIR] [--scenario NAME ...]

(``--scenario single/hang --scenario serial/hang``: only those, in the order above; a
quick check of the script, as tests/test_benchmarks_run.py runs it.)
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
import zipfile
from pathlib import Path

import fmpy

ROOT = Path(__file__).resolve().parents[1]
FAULTY = ROOT / "tests" / "robust" / "faulty_fmu"
EXE = ROOT / ".venv" / "bin" / "gyrobot"
#: faulty.c's modes used here
MODES = {"stepping": 0, "hang": 4, "busy": 11}
#: the scenarios, in the order they run (``dask/hang`` with ``--dask`` only)
SCENARIOS = ("single/hang", "single/busy", "single/stepping", "serial/hang", "processes/hang",
             "dask/hang")


def build(folder: Path) -> Path:
    """The faulty FMU compiled into ``folder`` (as tests/robust/conftest.py does)."""
    cc = shlex.split(os.environ.get("CC", "")) or [shutil.which("cc") or shutil.which("gcc")]
    lib = folder / "faulty.so"
    subprocess.run([*cc, "-std=c99", "-D_DEFAULT_SOURCE", "-O1", "-shared", "-fPIC", "-I",
                    str(Path(fmpy.__file__).parent / "c-code"), "-o", str(lib),
                    str(FAULTY / "faulty.c")], check=True)
    fmu = folder / "faulty.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(FAULTY / "modelDescription.xml", "modelDescription.xml")
        z.write(lib, "binaries/linux64/faulty.so")
    return fmu


def files(folder: Path, fmu: Path, mode: str) -> tuple[Path, Path]:
    """``(system, one-case experiment)`` YAML files of the faulty FMU in ``mode``."""
    system = folder / f"{mode}.yaml"
    stop, every = (1e7, 1000.0) if mode == "stepping" else (1000.0, 0.05)  # 2e8 steps
    system.write_text(textwrap.dedent(f"""\
        name: faulty
        components:
          robot: {{fmu: {fmu}, parameters: {{mode: {MODES[mode]}, at: 0.35}}}}
        simulation: {{start: 0.0, stop: {stop}, step: 0.05, step_timeout: 0}}
        record: {{variables: ["robot.y"], interval: {every}}}
        """))
    exp = folder / f"{mode}_exp.yaml"
    exp.write_text(f"name: stopped\nsystem: {system}\ncases:\n  - name: c\n")
    return system, exp


def command(checkout: Path | None) -> tuple[list[str], dict | None]:
    """The ``gyrobot`` command and its environment: this venv's console script, or
    (``checkout``) ``python -m orchestrator.cli`` on that checkout's code."""
    if checkout is None:
        return [str(EXE)], None
    return [sys.executable, "-m", "orchestrator.cli"], {**os.environ,
                                                        "PYTHONPATH": str(checkout)}


def once(args: list[str], cwd: Path, signum: int, partial: Path,
         checkout: Path | None = None) -> float:
    """Seconds from ``signum`` to the end of one ``gyrobot`` process, sent 0.5 s after
    its rows appeared in ``partial`` (the run's, written from 1 s on)."""
    exe, env = command(checkout)
    proc = subprocess.Popen([*exe, *args], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, env=env)
    try:
        deadline = time.monotonic() + 120
        while not partial.exists():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"gyrobot {' '.join(args)} never wrote {partial}")
            time.sleep(0.02)
        time.sleep(0.5)
        watchdog = threading.Timer(60, os.killpg, (proc.pid, signal.SIGKILL))
        watchdog.start()  # a blocking wait (Popen.wait(timeout) polls every 0.05 s)
        t = time.perf_counter()
        if signum == signal.SIGINT:
            os.killpg(proc.pid, signum)
        else:
            proc.send_signal(signum)
        code = proc.wait()
        took = time.perf_counter() - t
        watchdog.cancel()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    if code != 128 + signum:
        raise SystemExit(f"gyrobot {' '.join(args)} exited {code}, not {128 + signum}")
    return took


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--signal", choices=["TERM", "INT"], default="TERM")
    parser.add_argument("--dask", action="store_true", help="also the dask executor")
    parser.add_argument("--base", type=Path, help="a checkout to compare with, alternating")
    parser.add_argument("--scenario", action="append", choices=SCENARIOS,
                        help="run only this scenario (repeatable; dask/hang with --dask) "
                             "[default: all]")
    args = parser.parse_args(argv)
    if "dask/hang" in (args.scenario or ()) and not args.dask:
        parser.error("--scenario dask/hang needs --dask")
    base = args.base.resolve() if args.base else None
    sides = [("base", base), ("this", ROOT)] if base else [("this", None)]
    signum = getattr(signal, f"SIG{args.signal}")
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        fmu = build(folder)
        scenarios = {}
        for mode in ("hang", "busy", "stepping"):
            system, _ = files(folder, fmu, mode)
            scenarios[f"single/{mode}"] = (["run", str(system)], "faulty.partial.arrows")
        _, exp = files(folder, fmu, "hang")
        for ex in ("serial", "processes", *(["dask"] if args.dask else [])):
            scenarios[f"{ex}/hang"] = (["run", str(exp), "--executor", ex, "--workers", "1"],
                                       "cases/c.partial.arrows")
        scenarios = {k: v for k, v in scenarios.items() if k in (args.scenario or scenarios)}
        for name, (cmd, partial) in scenarios.items():
            times = {side: [] for side, _ in sides}
            for i in range(args.repeat):  # alternating: base, this, base, this, ...
                for side, checkout in sides:
                    out = folder / name / side / str(i)
                    times[side].append(once([*cmd, "--out", str(out), "-q"], folder, signum,
                                            out / partial, checkout))
            for side, t in times.items():
                label = f"{name:16s} {side:4s}" if base else f"{name:16s}"
                print(f"{label} SIG{args.signal} -> exit: median "
                      f"{statistics.median(t):.2f} s  (min {min(t):.2f}, max {max(t):.2f}; "
                      f"{args.repeat} runs)")
            if base:
                print(f"{name:16s} this / base: "
                      f"{statistics.median(times['this']) / statistics.median(times['base']):.2f}")
    print(f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
