#!/usr/bin/env python3
"""The cost of FMI itself: the 4-FMU co-simulation against the same loop without FMI.

experiments/closed_loop_circle.yaml (fl law, circle, kinematic robot), 10 s at
h = 1e-3 (10 000 steps), in one process, best of N repeats, initialisation excluded:

(a) gyrobot's master on the four FMUs (``run_system``'s stepping loop, as in
    ``benchmarks/bench_master.py``): its compiled loop (the default) and its Python loop;
(b) the plain monolithic loop of ``benchmarks/monolithic_loop.py``: the FMUs' own model
    functions called directly, with the co-simulation's exact semantics (bit for bit the
    same trajectory: tests/cosim/test_monolithic_equivalence.py);

printed in us/step with the ratio (a)/(b) (best of N each, and the median and range of
the ratios of the rounds' pairs, (a) and (b) taken in the same round); and the floor that
pythonfmu's dispatch leaves: the loop's FMI calls made by the compiled loop on the
do-nothing FMUs of ``benchmarks/null_fmu`` (``bench_master.bench_accessor_floor``, empty
doSteps), with the best ratio an FMU loop could reach, ((b) + floor) / (b). Where the
difference goes is measured by two more runs without a profiler, each removing one layer:

(c) the four slave classes (``fmus/*/*_fmu.py`` on ``fmus/runtime/fmi2.py``, pythonfmu's
    Python ``Fmi2Slave``) instantiated in this interpreter and driven by a Python loop
    with the calls pythonfmu's C++ layer makes per FMI call (``set_real(vrs, values)``,
    ``do_step(t, h)``, ``get_real(vrs)``, ``get_integer(vrs)``, then ``_get_log_queue()``),
    in the master's order; the same loop on empty stand-in slaves gives its own glue;
(d) the master's own code: for the compiled loop, its C-timed step minus the time inside
    the FMUs' doStep and get/set calls (``bench_master.bench_native_timed``); for the
    Python loop, the loop on the real, initialised FMUs with every raw fmi2* ctypes
    function replaced by an empty Python function (the cost of calling that, measured
    alone, is subtracted).

Attribution per step: model functions = (b); slave base (pythonfmu's Python side and
gyrobot's slave classes: get/set, the do_step wrapper, output checks, the controller's
input dict) = (c) - its glue - (b) (the slave classes run the model functions); master =
(d); pythonfmu's C++ boundary + ctypes (not
visible to cProfile) = (a) - (b) - slave base - master, the remainder, for each loop.
Then cProfile tables (sorted by tottime) of the co-simulation's Python loop (the
profiler does not see inside the compiled one) and of the plain loop, and the
profiled co-simulation's tottime grouped by layer (built-ins counted with their callers).
Usage::

    python benchmarks/bench_fmi_cost.py [--stop 10] [--repeat 3] [--top 15]
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import io
import os
import pstats
import sys
import time
from pathlib import Path
from statistics import median

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # benchmarks/ is not a package

import bench_master  # noqa: E402
import monolithic_loop as ml  # noqa: E402

EXAMPLE = ml.EXAMPLE
#: raw FMI calls the master makes per step on this system (pushes, doSteps, pulls)
RAW_CALLS = ("fmi2SetReal", "fmi2GetReal", "fmi2GetInteger", "fmi2DoStep")


# -- (a) and (b) ---------------------------------------------------------------------------
def bench_cosim(stop, native=None):
    """us/step of the master's stepping loop on the FMUs (bench_master's helper): the
    compiled loop (default) or the Python loop (``native=False``)."""
    return bench_master.bench_master(stop, native=native)[0]


def bench_native_own(stop):
    """us/step of the compiled loop's own code: its step minus the time inside the FMUs'
    doStep and get/set calls (bench_master's C-timed run)."""
    step, inside, getset, _calls = bench_master.bench_native_timed(stop)
    return step - inside - getset


def bench_mono(stop):
    cols, loop = ml.run(EXAMPLE, stop)
    return loop / ml.setup(EXAMPLE, stop)["n_steps"] * 1e6, cols


# -- (c) the slave classes without FMI -----------------------------------------------------
class _Stub:
    """An empty stand-in with a slave's methods (for the driver's own glue)."""

    def __init__(self, n_real, n_int=0):
        self._r, self._i, self._q = [0.0] * n_real, [0] * n_int, []

    def set_real(self, vrs, values):
        pass

    def exit_initialization_mode(self):
        pass

    def do_step(self, t, h):
        return True

    def get_real(self, vrs):
        return self._r

    def get_integer(self, vrs):
        return self._i

    def _get_log_queue(self):
        return self._q


def _direct_slaves(system):
    """The four slave classes, instantiated here and initialised like the master does;
    returns {name: (slave, {variable: vr})}."""
    from fmus.controller.controller_fmu import Controller
    from fmus.gyroscope.gyroscope_fmu import Gyroscope
    from fmus.reference.reference_fmu import Reference
    from fmus.robot.robot_fmu import Robot

    classes = {"reference": Reference, "gyroscope": Gyroscope, "robot": Robot,
               "controller": Controller}
    out = {}
    for name, cls in classes.items():
        s = cls(instance_name=name)
        vr = {v.name: k for k, v in s.vars.items()}
        s.setup_experiment(system.t0, system.stop, None)
        s.enter_initialization_mode()
        for key, value in system.components[name].parameters.items():
            if isinstance(value, str):
                s.set_string([vr[key]], [value])
            else:
                s.set_real([vr[key]], [float(value)])
        out[name] = (s, vr)
    return out


def _pulled(system):
    """name -> the Real variables the master pulls (connected or recorded), in its order."""
    pulled = {n: [] for n in ml.ORDER}
    for inst, var in [(c.src, c.src_var) for c in system.connections] + list(system.record):
        model = system.components[inst].model
        if model.variables[var].type == "Real" and var not in pulled[inst]:
            pulled[inst].append(var)
    return pulled


def drive(system, slaves, record=True):
    """Step ``slaves`` (real slave classes or stubs, {name: (slave, vr)}) in the master's
    Gauss-Seidel order with the calls pythonfmu's C++ layer makes; returns (us/step,
    robot.x at the end)."""
    pulled = _pulled(system)
    src = {}  # (name, var) -> (source name, index into its pulled list)
    for c in system.connections:
        src.setdefault(c.dst, []).append((c.dst_var, c.src, pulled[c.src].index(c.src_var)))
    vals = {n: None for n in ml.ORDER}
    plan = []
    for n in ml.ORDER:
        s, vr = slaves[n]
        ins = src.get(n, [])
        plan.append((n, s, [vr[d] for d, _, _ in ins], [(sn, j) for _, sn, j in ins],
                     [vr[v] for v in pulled[n]],
                     [vr["singular_steps"]] if n == "controller" else None))
    # initialisation: provisional outputs, one propagation, then inputs, exit, outputs in
    # dependency order, then once more (the master's initialise(), to its fixed point)
    for n, s, _iv, _is, out_vrs, _ints in plan:
        vals[n] = s.get_real(out_vrs)
    for n, s, in_vrs, in_src, out_vrs, _ints in plan:
        if in_vrs:
            s.set_real(in_vrs, [vals[sn][j] for sn, j in in_src])
        vals[n] = s.get_real(out_vrs)
    for n, s, in_vrs, in_src, out_vrs, _ints in plan:
        if in_vrs:
            s.set_real(in_vrs, [vals[sn][j] for sn, j in in_src])
        s.exit_initialization_mode()
        vals[n] = s.get_real(out_vrs)
    for n, s, in_vrs, in_src, out_vrs, _ints in plan:
        if in_vrs:
            s.set_real(in_vrs, [vals[sn][j] for sn, j in in_src])
        vals[n] = s.get_real(out_vrs)
    t0, h, steps, every = system.t0, system.h, system.n_steps, system.record_every
    rows = []
    t_start = time.perf_counter()
    for k in range(steps):
        t = t0 + k * h
        for n, s, in_vrs, in_src, out_vrs, int_vrs in plan:
            if in_vrs:
                s.set_real(in_vrs, [vals[sn][j] for sn, j in in_src])
                s._get_log_queue().clear()
            if not s.do_step(t, h):
                raise RuntimeError(f"{n}: step at t={t} refused")
            s._get_log_queue().clear()
            vals[n] = s.get_real(out_vrs)
            s._get_log_queue().clear()
            if int_vrs:
                s.get_integer(int_vrs)
                s._get_log_queue().clear()
        if record and (k + 1) % every == 0:
            rows.append(vals["robot"])
    wall = time.perf_counter() - t_start
    return wall / steps * 1e6, vals["robot"][0]


def bench_direct(system):
    us, x = drive(system, _direct_slaves(system))
    pulled = _pulled(system)
    stubs = {n: (_Stub(len(pulled[n]), n == "controller"),
                 _AnyVr()) for n in ml.ORDER}
    glue, _ = drive(system, stubs)
    return us, glue, x


class _AnyVr(dict):
    def __missing__(self, key):
        return 0


# -- (d) the master without the FMUs' calls ------------------------------------------------
def _noop(*args):
    return 0


def _call_cost(n=200_000):
    """Seconds per call of functools.partial(_noop, 4 arguments)(), the stand-in's cost."""
    f = functools.partial(_noop, 1, 2, 3, 4)
    t = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t) / n


def bench_master_python(system):
    """us/step of the master's loop with every raw fmi2* call an empty Python function,
    that function's call cost subtracted; and the raw calls per step."""
    from orchestrator.cosim.execution import initialised
    from orchestrator.cosim.loop import run_loop

    with initialised(system) as p:
        calls = [0]

        def counted(*args):
            calls[0] += 1
            return 0

        for i, s in enumerate(p.slaves):  # rebind: the same partials, on a Python no-op
            raw = s._raw
            s._raw = lambda fname, _raw=raw: counted if fname in RAW_CALLS else _raw(fname)
            s.bind(*p.slave_plans[i].bind_args)
        n = system.n_steps
        t = time.perf_counter()
        assert run_loop(p) == "python"  # the stand-ins are Python functions
        wall = time.perf_counter() - t
    per_step = calls[0] / n
    return max(0.0, wall / n - per_step * _call_cost()) * 1e6, per_step


# -- profiles -----------------------------------------------------------------------------------
def _layer(filename):
    f = filename.replace(os.sep, "/")
    if f.endswith("_model.py"):
        return "model functions"
    if (f.endswith("_fmu.py") or "/fmus/runtime/" in f or "slavebase" in f
            or "slavecore" in f or "slavevars" in f or "/pythonfmu/" in f):
        return "slave base"
    if "/orchestrator/" in f or "/numpy/" in f:
        return "master (+ hidden C++/ctypes)"
    if f.endswith("monolithic_loop.py"):
        return "plain loop glue"
    return "other"


def layers(stats):
    """tottime [s] per layer; a built-in's time goes to its callers' layers, pro rata."""
    out = {}
    for (fname, _line, _fn), (_cc, _nc, tt, _ct, callers) in stats.stats.items():
        if fname != "~":
            key = _layer(fname)
            out[key] = out.get(key, 0.0) + tt
            continue
        total = sum(v[2] for v in callers.values()) or 1.0
        for (cf, _cl, _cfn), v in callers.items():
            key = _layer(cf) if cf != "~" else "other"
            out[key] = out.get(key, 0.0) + tt * v[2] / total
    return out


def by_function(stats, layer):
    """{function: tottime [s]} of ``layer``'s functions, each with the built-ins it calls."""
    out = {}
    for (fname, line, fn), (_cc, _nc, tt, _ct, callers) in stats.stats.items():
        if fname != "~":
            if _layer(fname) == layer:
                key = f"{Path(fname).name}:{line}({fn})"
                out[key] = out.get(key, 0.0) + tt
            continue
        total = sum(v[2] for v in callers.values()) or 1.0
        for (cf, cl, cfn), v in callers.items():
            if cf != "~" and _layer(cf) == layer:
                key = f"{Path(cf).name}:{cl}({cfn})"
                out[key] = out.get(key, 0.0) + tt * v[2] / total
    return out


def profile_cosim(stop):
    """cProfile of the master's stepping loop on the FMUs (initialisation outside)."""
    from orchestrator.cosim.execution import initialised
    from orchestrator.cosim.loop import run_loop

    system = bench_master.load(stop)
    prof = cProfile.Profile()
    with initialised(system) as p:
        t = time.perf_counter()
        prof.enable()
        run_loop(p, native=False)  # the profiler sees Python frames only
        prof.disable()
        wall = time.perf_counter() - t
    return pstats.Stats(prof), wall, system.n_steps


def profile_mono(stop):
    prof = cProfile.Profile()
    prof.enable()
    _, loop = ml.run(EXAMPLE, stop)
    prof.disable()
    return pstats.Stats(prof), loop, ml.setup(EXAMPLE, stop)["n_steps"]


def table(stats, top):
    buf = io.StringIO()
    stats.stream = buf
    stats.sort_stats("tottime").print_stats(top)
    lines = buf.getvalue().splitlines()
    start = next(i for i, line in enumerate(lines) if "ncalls" in line)
    return "\n".join("    " + line.replace(str(Path.cwd()) + "/", "")
                     for line in lines[start:] if line.strip())


def _print_pairs_and_floor(cosim, mono, floor):
    """The ratio of each round's pair (a_i / b_i) and the floor of the dispatch [us/step]."""
    a, b, f = min(cosim), min(mono), min(floor)
    pairs = sorted(x / y for x, y in zip(cosim, mono, strict=True))
    print(f"  paired rounds (a_i / b_i)                      : median {median(pairs):.2f} x "
          f"(range {pairs[0]:.2f}-{pairs[-1]:.2f}); medians (a) {median(cosim):.2f}, "
          f"(b) {median(mono):.2f} us/step")
    print(f"  floor: pythonfmu's dispatch on do-nothing FMUs (benchmarks/null_fmu), the same "
          f"calls (compiled loop, empty doSteps): {f:.2f} us/step")
    print(f"    best possible ratio (b + floor) / b          : {(b + f) / b:8.2f} x; "
          f"(a) - (b) = {a - b:.2f} us/step = {(a - b) / f:.2f} x the floor")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs for each figure")
    ap.add_argument("--top", type=int, default=15, help="rows of each cProfile table")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    system = bench_master.load(args.stop)
    cosim, cosim_py, own_native, mono, direct, glue, master_py = [], [], [], [], [], [], []
    floor = []
    x_mono = x_direct = None
    for _ in range(args.repeat):
        cosim.append(bench_cosim(args.stop))
        getset, dostep, _calls = bench_master.bench_accessor_floor(args.stop)
        floor.append(getset + dostep)
        cosim_py.append(bench_cosim(args.stop, native=False))
        own_native.append(bench_native_own(args.stop))
        us, cols = bench_mono(args.stop)
        mono.append(us)
        x_mono = cols["robot.x"][-1]
        d, g, x_direct = bench_direct(system)
        direct.append(d)
        glue.append(g)
        mp, raw_per_step = bench_master_python(system)
        master_py.append(mp)
    a, b, c, g, d = min(cosim), min(mono), min(direct), min(glue), min(master_py)
    a_py, d_nat = min(cosim_py), min(own_native)
    slave = c - g - b  # (c) runs the model functions too: they are (b)
    print(f"closed loop {EXAMPLE.name}: {system.n_steps} steps of {system.h:g} s, "
          f"{len(system.components)} FMUs, {len(system.connections)} connections, best of "
          f"{args.repeat}; load average before {load0[0]:.2f}")
    print(f"  (a) co-simulation, gyrobot's master on 4 FMUs : {a:8.2f} us/step "
          f"(compiled loop; Python loop {a_py:.2f})")
    print(f"  (b) plain monolithic loop, same model functions: {b:8.2f} us/step")
    print(f"  ratio co-simulation / monolithic               : {a / b:8.2f} x "
          f"(Python loop {a_py / b:.2f} x)")
    print(f"  (c) slave classes driven without FMI          : {c:8.2f} us/step "
          f"(driver glue {g:.2f}; final robot.x equal to (b): {x_direct == x_mono})")
    _print_pairs_and_floor(cosim, mono, floor)
    print(f"  (d) master's own code                         : {d_nat:8.2f} us/step "
          f"(compiled loop, C-timed); Python loop with empty fmi2* calls {d:.2f} "
          f"({raw_per_step:.0f} raw fmi2* calls per step)")
    for title, total, own in (("compiled loop", a, d_nat), ("Python loop", a_py, d)):
        print(f"  where a co-simulation step goes, {title} (no profiler):")
        for label, us in (("model functions (b)", b),
                          ("slave base: pythonfmu Python + slave classes (c-glue-b)",
                           slave),
                          ("pythonfmu C++ boundary + ctypes (remainder)",
                           total - b - slave - own),
                          ("master's own code (d)", own)):
            print(f"    {label:<56}: {us:7.2f} us/step = {100 * us / total:5.1f} %")
    st, wall, n = profile_cosim(args.stop)
    print(f"\ncProfile, co-simulation, Python loop ({wall / n * 1e6:.1f} us/step under the "
          f"profiler),"
          f" top {args.top} by tottime:")
    print(table(st, args.top))
    shares = layers(st)
    total = sum(shares.values())
    print("  profiled tottime by layer (built-ins with their callers; the C++/ctypes time "
          "is inside the master's frames):")
    for key, tt in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f"    {key:<34}: {tt / n * 1e6:7.2f} us/step = {100 * tt / total:5.1f} %")
    print("  slave base, its heaviest functions (with the built-ins they call), profiled:")
    slave_fns = by_function(st, "slave base")
    for key, tt in sorted(slave_fns.items(), key=lambda kv: -kv[1])[:8]:
        print(f"    {key:<56}: {tt / n * 1e6:7.2f} us/step")
    st, wall, n = profile_mono(args.stop)
    print(f"\ncProfile, monolithic loop ({wall / n * 1e6:.1f} us/step under the profiler), "
          f"top {args.top} by tottime:")
    print(table(st, args.top))
    shares = layers(st)
    total = sum(shares.values())
    for key, tt in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f"    {key:<34}: {tt / n * 1e6:7.2f} us/step = {100 * tt / total:5.1f} %")
    print(f"\nload average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
