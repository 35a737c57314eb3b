#!/usr/bin/env python3
"""The compiled loop's CPU time per step, for comparing trees on a loaded machine.

closed_loop_circle (``--stop`` s at 1e-3 s) initialised in this process, compiled
(``compile_plan``) and stepped (``run_native``), timed by ``time.process_time`` (the
CPU time of this process: what other processes on the machine disturb least; the wall
clock of ``bench_master.py`` scattered by a factor 2 at a load average of 8), best of
``--repeat``. Run it in each tree with ``PYTHONPATH`` on that tree, alternating::

    PYTHONPATH=/path/to/tree python /path/to/tree/benchmarks/bench_loop_cpu.py
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cpu_per_step(stop: float = 10.0, repeat: int = 3) -> float:
    """The best CPU time per step [us] of ``repeat`` compiled runs."""
    from orchestrator import load_system
    from orchestrator.cosim.execution import initialised
    from orchestrator.cosim.native.loop import compile_plan, run_native
    from orchestrator.cosim.observers import Recorder

    system = load_system(ROOT / "experiments" / "closed_loop_circle.yaml",
                         overrides={"simulation.stop": stop})
    best = float("inf")
    for _ in range(repeat):
        rec = Recorder.of(system)
        with initialised(system, observers=[rec]) as p:
            loop = compile_plan(p, [rec])
            c0 = time.process_time()
            run_native(p, loop)
            best = min(best, (time.process_time() - c0) / p.n_steps * 1e6)
    return best


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"compiled loop: {cpu_per_step(args.stop, args.repeat):.2f} us/step (CPU time)")


if __name__ == "__main__":
    main()
