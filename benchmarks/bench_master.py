#!/usr/bin/env python3
"""Master overhead on the 4-FMU closed loop (experiments/closed_loop_circle.yaml).

Runs, in one process, 10 s at h = 1e-3 (10 000 communication steps), best of N:

1. this master with its compiled stepping loop (``orchestrator.cosim.native``, the default),
   us per step; then the same loop compiled with its C timers (``gyro_run_timed``,
   ``compile_plan(..., timed=True)``): the time inside the FMUs' ``fmi2DoStep`` and
   inside their ``fmi2Get*``/``fmi2Set*`` calls, each reading and the run's wall time
   corrected for the timers' own cost (``orchestrator.cosim.native.lib.timer_bias``, see
   bench_native_timed);
2. this master with its reference loop (``run_system(..., native=False)``), us per step;
   then a run whose slaves' ``do_step``, ``push`` (fmi2Set*) and ``pull`` (fmi2Get*)
   are wrapped by Python timers (the timer's own cost, measured on an empty call, is
   subtracted);
3. the plain fmpy loop a user would write: ``FMU2Slave.getReal``/``setReal`` per
   connection per step, ``doStep`` each, in the same Gauss-Seidel order (its doStep time
   is the Python-timed one of 2: the same calls, made from Python);

4. the floor of the FMUs' get/set time: the same calls (same number of values per call,
   same order) made by the compiled loop on do-nothing pythonfmu FMUs
   (``benchmarks/null_fmu``: ``get_real`` returns zeros, ``set_real`` ignores its values),
   i.e. what pythonfmu's C++ layer and one trivial Python call cost whatever the FMU;
   once with empty doSteps, once with doSteps that take about as long as the real ones
   (``NULL_WORK``): the floor inside a real loop, caches disturbed by the steps;

and prints for each the time outside ``fmi2DoStep`` (step minus doStep), its share of
the step (issue 4's target: <= 15 %), how much of it is inside the FMUs' get/set calls,
and the ratio of the plain loop's outside-doStep time to the master's (target >= 5x).
Usage::

    python benchmarks/bench_master.py [--stop 10] [--repeat 5]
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


def bench_master(stop, native=None):
    """us per step of the master's stepping loop (initialisation excluded)."""
    from orchestrator import run_system

    system = load(stop)
    res = run_system(system, native=native)
    assert res.ok, res.message
    assert res.metadata["loop"] == ("python" if native is False else "native")
    return res.loop_time / system.n_steps * 1e6, system


def bench_native_timed(stop):
    """The compiled loop with its C timers (``gyro_run_timed``), each reading corrected by
    the timers' bias (:func:`orchestrator.cosim.native.lib.timer_bias`: what an empty
    timed interval reads; each timed call costs two clock reads, one bias of which falls
    inside its interval). Returns per step, in us: (the step without the timers' cost,
    inside doStep, inside the get/set calls, get/set calls per step)."""
    from orchestrator.cosim.execution import initialised
    from orchestrator.cosim.native import lib
    from orchestrator.cosim.native.loop import compile_plan, run_native
    from orchestrator.cosim.observers import Recorder

    system = load(stop)
    rec = Recorder.of(system)
    with initialised(system, observers=[rec]) as p:
        loop = compile_plan(p, [rec], timed=True)
        assert loop is not None, lib.unavailable_reason()
        n_do = sum(len(range(0, system.n_steps, sp.m)) for sp in p.slave_plans)
        t0 = time.perf_counter()
        run_native(p, loop)
        wall = time.perf_counter() - t0
    bias = lib.timer_bias()
    n = system.n_steps
    c = loop.timers
    return ((wall - 2 * bias * (n_do + c.n_xfer)) / n * 1e6,
            (c.t_step - bias * n_do) / n * 1e6, (c.t_xfer - bias * c.n_xfer) / n * 1e6,
            c.n_xfer / n)


#: sine evaluations per doStep of the null FMUs for the floor "between real-length steps"
#: (their four doSteps then take about as long as the closed loop's: printed alongside)
NULL_WORK = 45


def bench_accessor_floor(stop, work=0):
    """(get/set us/step, doStep us/step, calls per step) of the closed loop's
    fmi2Get*/fmi2Set* calls (as many calls, as many values each, in the same order) on
    do-nothing pythonfmu FMUs, made by the compiled loop; ``work``: the null FMUs'
    doStep work (NullSlave.work)."""
    import ctypes
    import tempfile

    import numpy as np
    from pythonfmu import FmuBuilder

    from orchestrator.cosim.execution import initialised
    from orchestrator.cosim.fmi2 import FMUSlave
    from orchestrator.cosim.native import lib
    from orchestrator.cosim.native.loop import NEVER
    from orchestrator.system.modelinfo import read_model_info

    system = load(stop)
    with initialised(system) as p:  # per slot in stepping order: values per push, per pull
        calls = [p.slaves[i].native_calls() for i in p.order]
        pattern = [([c[2] for c in nat["push"]], [c[2] for c in nat["pull"]]) for nat in calls]
    keep, nulls, slots = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        fmu = FmuBuilder.build_FMU(str(ROOT / "benchmarks" / "null_fmu" / "nullslave.py"),
                                   dest=tmp)
        model = read_model_info(fmu)
        try:
            for j, (pushes, pulls) in enumerate(pattern):
                s = FMUSlave(f"null{j}", fmu, model)
                nulls.append(s)
                s.instantiate()
                s.setup_experiment(0.0, stop)
                s.enter_initialization_mode()
                s.set_value("work", float(work))
                s.exit_initialization_mode()

                def calls(verb, counts, s=s):
                    out = []
                    for n in counts:
                        vrs, vals = (ctypes.c_uint * n)(), (ctypes.c_double * n)()
                        keep.extend([vrs, vals])
                        out.append(lib.Call(
                            ctypes.cast(s._raw(f"fmi2{verb}Real"), ctypes.c_void_p).value,
                            ctypes.addressof(vrs), n, ctypes.addressof(vals)))
                    arr = (lib.Call * max(1, len(out)))(*out)
                    keep.append(arr)
                    return len(out), arr

                n_push, push = calls("Set", pushes)
                n_pull, pull = calls("Get", pulls)
                slots.append(lib.Slot(
                    index=j, m=1, hm=system.h, comp=s._handle,
                    step=ctypes.cast(s._raw("fmi2DoStep"), ctypes.c_void_p).value,
                    n_push=n_push, push=push, n_pull=n_pull, pull=pull))
            seq = (lib.Slot * len(slots))(*slots)
            store = np.zeros(1)
            plan = lib.CPlan(n_seq=len(slots), seq=seq, refresh=(lib.Slot * 1)(),
                             t0=0.0, h=system.h, rs=store.ctypes.data,
                             ints=store.ctypes.data, every=system.n_steps + 1,
                             every2=NEVER, rec_real=store.ctypes.data,
                             rec_int=store.ctypes.data)
            c = lib.Timers()
            n = system.n_steps
            assert lib.load().gyro_run_timed(ctypes.byref(plan), ctypes.byref(c), 0, n) == n
        finally:
            for s in nulls:
                s.terminate()
                s.free()
    bias = lib.timer_bias()
    return ((c.t_xfer - bias * c.n_xfer) / n * 1e6, (c.t_step - bias * n * len(slots)) / n
            * 1e6, c.n_xfer / n)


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
    """The reference loop with every slave's do_step, push (fmi2Set*) and pull (fmi2Get*)
    timed: returns us/step of the loop (the timers' own cost subtracted), inside doStep,
    inside the get/set calls, and get/set calls per step."""
    from orchestrator import run_system
    from orchestrator.cosim.execution import cleanup, make_slaves
    from orchestrator.cosim.slave import SIDES, ok

    system = load(stop)
    slaves = make_slaves(system)
    acc = dict.fromkeys(("do_step", *SIDES), 0.0)
    calls = dict.fromkeys(("do_step", *SIDES), 0)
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

        def bind(*args, _s=s, _orig=orig_bind, **kwargs):
            _orig(*args, **kwargs)
            for key in acc:
                fn = getattr(_s, key)
                if fn is not ok:  # a slave without such calls: no FMI call is made
                    setattr(_s, key, wrap(fn, key))

        s.bind = bind
    try:
        res = run_system(system, slaves=slaves, native=False)
    finally:
        cleanup(slaves, None)
    assert res.ok, res.message
    cost = _timer_cost()
    n = system.n_steps
    out = {k: max(0.0, acc[k] - calls[k] * cost) / n * 1e6 for k in acc}
    get_set = SIDES
    n_timed = sum(calls.values())
    return (max(0.0, res.loop_time - n_timed * cost) / n * 1e6, out["do_step"],
            sum(out[k] for k in get_set), sum(calls[k] for k in get_set) / n)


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


def _report(label, step, timed_step, inside, getset, calls, plain_outside):
    """``step``: the untimed run; ``timed_step``, ``inside``, ``getset``: the timed run
    with the timers' own cost taken out (bench_native_timed, bench_master_timed), from
    which the shares are computed, so that both come from one run."""
    out = timed_step - inside
    own = out - getset
    print(f"  {label}")
    print(f"    step                           : {step:8.2f} us/step "
          f"(timed run, the timers' cost taken out: {timed_step:.2f})")
    print(f"    inside the FMUs' fmi2DoStep    : {inside:8.2f} us/step")
    print(f"    outside doStep                 : {out:8.2f} us/step = "
          f"{100 * out / timed_step:5.1f} % of the step (issue target <= 15 %)")
    print(f"      in the FMUs' get/set calls   : {getset:8.2f} us/step "
          f"({calls:.1f} calls per step)")
    print(f"      the master's own code        : {own:8.2f} us/step = "
          f"{100 * own / timed_step:5.1f} % of the step")
    print(f"    outside-doStep ratio plain/this: {plain_outside / out:8.1f} x "
          f"(issue target >= 5 x)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=5, help="best of N runs for each figure")
    args = ap.parse_args(argv)
    cfg = yaml.safe_load(EXAMPLE.read_text())
    assert cfg["simulation"]["step"] == 1e-3
    runs = {k: [] for k in ("native", "native_timed", "python", "python_timed", "plain",
                            "floor", "floor_work")}
    system = None
    for _ in range(args.repeat):
        runs["native"].append(bench_master(args.stop)[0])
        runs["native_timed"].append(bench_native_timed(args.stop))
        us, system = bench_master(args.stop, native=False)
        runs["python"].append(us)
        runs["python_timed"].append(bench_master_timed(args.stop))
        runs["plain"].append(bench_plain_fmpy(args.stop, system)[0])
        runs["floor"].append(bench_accessor_floor(args.stop))
        runs["floor_work"].append(bench_accessor_floor(args.stop, NULL_WORK))
    nat = min(runs["native"])
    nat_t, nat_in, nat_gs, nat_calls = min(runs["native_timed"], key=lambda r: r[0])
    py = min(runs["python"])
    py_t, py_in, py_gs, py_calls = min(runs["python_timed"], key=lambda r: r[0])
    plain = min(runs["plain"])
    plain_out = plain - py_in  # the plain loop makes the reference loop's calls
    print(f"closed loop {EXAMPLE.name}: {system.n_steps} steps of {system.h:g} s, "
          f"{len(system.components)} FMUs, {len(system.connections)} connections, "
          f"best of {args.repeat}")
    _report("master, compiled loop (default)", nat, nat_t, nat_in, nat_gs, nat_calls,
            plain_out)
    _report("master, Python loop (native=False)", py, py_t, py_in, py_gs, py_calls, plain_out)
    print("  plain fmpy loop")
    print(f"    step                           : {plain:8.2f} us/step")
    print(f"    outside doStep                 : {plain_out:8.2f} us/step = "
          f"{100 * plain_out / plain:5.1f} % of the step")
    floor, _, floor_calls = min(runs["floor"])
    wfloor, wstep, _ = min(runs["floor_work"])
    own = nat_t - nat_in - nat_gs
    print(f"  floor of the get/set time (the same {floor_calls:.1f} calls per step on "
          f"do-nothing pythonfmu FMUs): {floor:.2f} us/step = {100 * floor / nat:.1f} % of "
          f"the compiled loop's step")
    print(f"    between null doSteps of {wstep:.2f} us/step (the closed loop's: "
          f"{nat_in:.2f}): {wfloor:.2f} us/step; with the master's own code that is "
          f"{100 * (wfloor + own) / (wstep + wfloor + own):.1f} % of such a step")
    print(f"  whole-step speed-up plain/compiled : {plain / nat:8.2f} x")
    print(f"  whole-step speed-up Python/compiled: {py / nat:8.2f} x")


if __name__ == "__main__":
    main()
