#!/usr/bin/env python3
"""Master overhead on the 4-FMU closed loop (experiments/closed_loop_circle.yaml).

Runs, in one process, 10 s at h = 1e-3 (10 000 communication steps):

1. this master (``orchestrator.run_system``), us per step;
2. the plain fmpy loop a user would write: ``FMU2Slave.getReal``/``setReal`` per
   connection per step, ``doStep`` each, in the same Gauss-Seidel order;
3. the time spent inside the FMUs' ``fmi2DoStep`` alone, measured by a run of the
   master in which each slave's ``do_step`` is wrapped by a timer (the timer's own cost,
   measured on an empty call, is subtracted);

and prints the master's overhead per step (step time minus doStep time), its share of
the step, and the ratio of the plain loop's overhead to the master's. Usage::

    python benchmarks/bench_master.py [--stop 10] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "experiments" / "closed_loop_circle.yaml"


def load(stop):
    from orchestrator import load_system

    return load_system(EXAMPLE, overrides={"simulation.stop": stop})


def bench_master(stop):
    """us per step of the master's stepping loop (initialisation excluded)."""
    from orchestrator import run_system

    system = load(stop)
    res = run_system(system)
    assert res.ok, res.message
    return res.loop_time / system.n_steps * 1e6, system


def _timer_cost(n=200000):
    """Seconds that one timed call adds when the call itself costs nothing."""
    perf = time.perf_counter

    def empty(*args):
        return 0

    acc = 0.0
    for _ in range(n):
        a = perf()
        empty(0.0, 0.0, 1)
        acc += perf() - a
    return acc / n


def bench_master_timed(stop):
    """The master with every slave's do_step, push (fmi2Set*) and pull (fmi2Get*) timed:
    returns us/step inside doStep, us/step inside the get/set calls, calls per step."""
    from orchestrator import run_system
    from orchestrator.execution import _cleanup, make_slaves

    system = load(stop)
    slaves = make_slaves(system)
    acc = {"do_step": 0.0, "push": 0.0, "pull": 0.0, "pull_recorded": 0.0}
    calls = {"do_step": 0, "push": 0, "pull": 0, "pull_recorded": 0}
    perf = time.perf_counter

    def wrap(fn, key):
        def timed(*args):
            t0 = perf()
            st = fn(*args)
            acc[key] += perf() - t0
            calls[key] += 1
            return st
        return timed

    for s in slaves.values():
        orig_bind = s.bind

        def bind(*args, _s=s, _orig=orig_bind):
            _orig(*args)
            for key in acc:
                setattr(_s, key, wrap(getattr(_s, key), key))

        s.bind = bind
    try:
        res = run_system(system, slaves=slaves)
    finally:
        _cleanup(slaves, None)
    assert res.ok, res.message
    cost = _timer_cost()
    n = system.n_steps
    out = {k: max(0.0, acc[k] - calls[k] * cost) / n * 1e6 for k in acc}
    get_set = ("push", "pull", "pull_recorded")
    return (out["do_step"], sum(out[k] for k in get_set),
            sum(calls[k] for k in get_set) / n)


def bench_plain_fmpy(stop, system):
    """What a user writes with fmpy: per step, per connection getReal + setReal."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    fmus, dirs = {}, []
    for name, comp in system.components.items():
        md = read_model_description(str(comp.fmu))
        d = extract(str(comp.fmu))
        dirs.append(d)
        f = FMU2Slave(guid=md.guid, unzipDirectory=d,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        f.instantiate()
        f.setupExperiment(startTime=0.0, stopTime=stop)
        f.enterInitializationMode()
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        for key, value in comp.parameters.items():
            if isinstance(value, str):
                f.setString([vrs[key]], [value])
            else:
                f.setReal([vrs[key]], [float(value)])
        fmus[name] = (f, vrs)
    conns = [(fmus[c.src][0], fmus[c.src][1][c.src_var], fmus[c.dst][0],
              fmus[c.dst][1][c.dst_var], c.dst) for c in system.connections]
    order = system.order
    by_dst = {n: [c for c in conns if c[4] == n] for n in order}
    for n in order:  # initialisation: inputs, exit, in order
        for (sf, svr, df, dvr, _) in by_dst[n]:
            df.setReal([dvr], sf.getReal([svr]))
        fmus[n][0].exitInitializationMode()
    for n in order:
        for (sf, svr, df, dvr, _) in by_dst[n]:
            df.setReal([dvr], sf.getReal([svr]))
    h = system.h
    steps = system.n_steps
    t_start = time.perf_counter()
    for k in range(steps):
        t = k * h
        for n in order:
            for (sf, svr, df, dvr, _) in by_dst[n]:
                df.setReal([dvr], sf.getReal([svr]))
            fmus[n][0].doStep(t, h)
    wall = time.perf_counter() - t_start
    x = fmus["robot"][0].getReal([fmus["robot"][1]["x"]])[0]
    for f, _ in fmus.values():
        f.terminate()
        f.freeInstance()
    import shutil

    for d in dirs:
        shutil.rmtree(d, ignore_errors=True)
    return wall / steps * 1e6, x


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs for each figure")
    args = ap.parse_args(argv)
    cfg = yaml.safe_load(EXAMPLE.read_text())
    assert cfg["simulation"]["step"] == 1e-3
    master, plain, inside, getset = [], [], [], []
    system, per_step_calls = None, 0
    for _ in range(args.repeat):
        us, system = bench_master(args.stop)
        master.append(us)
        d, gs, per_step_calls = bench_master_timed(args.stop)
        inside.append(d)
        getset.append(gs)
        plain.append(bench_plain_fmpy(args.stop, system)[0])
    m, p, d, g = min(master), min(plain), min(inside), min(getset)
    out_m, out_p = m - d, p - d
    print(f"closed loop {EXAMPLE.name}: {system.n_steps} steps of {system.h:g} s, "
          f"{len(system.components)} FMUs, {len(system.connections)} connections, "
          f"best of {args.repeat}")
    print(f"  master (orchestrator) loop       : {m:8.2f} us/step")
    print(f"  plain fmpy loop                  : {p:8.2f} us/step")
    print(f"  inside the FMUs' fmi2DoStep      : {d:8.2f} us/step")
    print(f"  master, outside doStep           : {out_m:8.2f} us/step = "
          f"{100 * out_m / m:5.1f} % of the step (issue target <= 15 %)")
    print(f"    of which in the FMUs' get/set  : {g:8.2f} us/step "
          f"({per_step_calls:.1f} slave get/set calls per step)")
    print(f"    of which the master's Python   : {out_m - g:8.2f} us/step = "
          f"{100 * (out_m - g) / m:5.1f} % of the step")
    print(f"  plain fmpy, outside doStep       : {out_p:8.2f} us/step = "
          f"{100 * out_p / p:5.1f} % of the step")
    print(f"  outside-doStep ratio plain/master: {out_p / out_m:8.1f} x (issue target >= 5 x)")
    print(f"  whole-step speed-up plain/master : {p / m:8.2f} x")


if __name__ == "__main__":
    main()
