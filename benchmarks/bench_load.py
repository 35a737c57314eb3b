#!/usr/bin/env python3
"""Load time of experiments: the structure resolved once per experiment against the old
path, a full resolve per case.

For each experiment (default: ``experiments/mass_montecarlo.yaml`` and
``experiments/paper_table1.yaml``), in one process, after one warm-up load (the imports
and the check that the built-in FMUs are up to date are not counted):

- ``load``: :func:`orchestrator.load_experiment` (one
  :class:`~orchestrator.system.components.ResolveCache` per experiment: FMU reads, fmpy
  validation, connections, graph and record patterns once; each case re-checks its
  values), best of ``--repeat``;
- ``per-case resolve``: the old path, every case's overridden mapping resolved afresh
  through the public :func:`orchestrator.resolve` (every FMU read and its graph built
  again per case; fmpy's validation only for the first case, as the old loader did),
  best of ``--repeat``; its result is compared with the case's system, field by field;
- the ratio of the two.

Usage::

    python benchmarks/bench_load.py [--repeat 3] [EXPERIMENT.yaml ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = [ROOT / "experiments" / "mass_montecarlo.yaml",
           ROOT / "experiments" / "paper_table1.yaml"]


def per_case_resolve(exp) -> float:
    """Seconds to resolve every case of ``exp`` afresh (the old loader's work)."""
    from orchestrator import parse_config, resolve

    t = time.perf_counter()
    for i, case in enumerate(exp.cases):
        s = case.system
        again = resolve(parse_config(s.raw, s.source), raw=s.raw, source=s.source,
                        base_dir=s.base_dir, validate_fmus=None if i == 0 else False)
        for f in dataclasses.fields(s):
            if f.name == "components":
                continue  # 'validated' differs after the first case, by design of the old path
            if getattr(again, f.name) != getattr(s, f.name):
                raise AssertionError(f"case {case.id}: {f.name} differs")
    return time.perf_counter() - t


def best(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiments", nargs="*", type=Path, default=DEFAULT)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)

    t = time.perf_counter()
    from orchestrator import load_experiment

    print(f"import orchestrator: {time.perf_counter() - t:.2f} s")
    load_experiment(args.experiments[0])  # warm-up: built-in FMUs checked / built
    print(f"{'experiment':<22} {'cases':>6} {'load [s]':>9} {'per-case resolve [s]':>21} "
          f"{'ratio':>6}")
    for path in args.experiments:
        new, exp = best(lambda p=path: load_experiment(p), args.repeat)
        old, _ = best(lambda e=exp: per_case_resolve(e), args.repeat)
        print(f"{path.stem:<22} {len(exp.cases):>6} {new:>9.3f} {old:>21.3f} "
              f"{old / new:>6.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
