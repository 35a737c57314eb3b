"""Converged values of Table 1 and Fig 7 (issue 18): every figure at the communication
steps h, h/2, h/4 and under each coupling scheme, with a Richardson estimate of its
h -> 0 value.

Usage::

    python experiments/analysis/converged.py [--h 1e-3] [--workers 2] [--md OUT.md]
        [--schemes gauss-seidel jacobi jacobi-libcosim] [--files paper_table1 paper_fig7]
        [--stop T]

Each experiment file (``experiments/<file>.yaml``, its horizon and settings unchanged) is
run at ``simulation.step`` = h, h/2, h/4 (``record.interval`` = the step, so the plain
sums run over every step, as Table 1's) under every scheme of ``--schemes``:
``gauss-seidel`` (the files' own), ``jacobi`` and ``jacobi-libcosim`` (libcosim's
fixed-step algorithm, which gyrobot reproduces to 1e-9 relative on Table 1's cases:
``tests/interop/test_libcosim.py``). The figures, per case:

- ``energy``: eq 30's plain sum of v^2 + w^2 over the steps, scaled to the 1e-3 s spacing
  of Table 1 (``energy_sum * h / 1e-3``: a Riemann sum, so that the three steps estimate
  one quantity; at h = 1e-3 it is Table 1's figure);
- ``torque``: the same for (tau1, tau2) (Fig 7's torque laws);
- ``max_err``, ``rms_err``: the position errors over the file's transient window [m].

For each figure the three steps give the observed order
``p = log2((q_h - q_h/2) / (q_h/2 - q_h/4))`` and the extrapolation
``q_0 = q_h/4 + (q_h/4 - q_h/2) / (2^p - 1)`` (:func:`richardson`); its error estimate is
``|q_0 - (2 q_h/4 - q_h/2)|`` (the three-level against the first-order two-level
extrapolation) plus ``|q_h/4 - q_h/2| / (2^p - 1)`` when the order is not close to a
whole number. Where the differences do not shrink monotonically (rounding-level
errors, a singular step that moves) no order is given and the table says so.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCHEMES = ("gauss-seidel", "jacobi", "jacobi-libcosim")
FILES = ("paper_table1", "paper_fig7")
#: figure -> (summary column, scaled by h / H_PAPER)
FIGURES = {"energy": ("energy_sum", True), "torque": ("torque_energy_sum", True),
           "max_err": ("max_position_error", False), "rms_err": ("rms_position_error", False)}
H_PAPER = 1e-3  # s: Table 1's spacing, which the plain sums are scaled to


def richardson(q1: float, q2: float, q4: float, ratio: float = 2.0):
    """The Richardson extrapolation of a quantity computed at steps h, h/r, h/r^2.

    Parameters
    ----------
    q1, q2, q4 : float
        The quantity at h, h / ratio and h / ratio^2.
    ratio : float
        The step ratio r (2: h, h/2, h/4).

    Returns
    -------
    p : float
        The observed order ``log_r((q1 - q2) / (q2 - q4))``; NaN when the differences
        are zero or change sign (not in the asymptotic range).
    q0 : float
        The extrapolated h -> 0 value ``q4 + (q4 - q2) / (r^p - 1)``; ``q4`` when p is NaN.
    err : float
        The error estimate of ``q0``: ``|q0 - q0_1| + |q4 - q2| / (r^p - 1) * d`` with
        ``q0_1 = q4 + (q4 - q2) / (r - 1)`` the first-order extrapolation and ``d`` = 0
        when p is within 0.1 of a whole number, else 1; ``|q4 - q2|`` when p is NaN.
    """
    d1, d2 = q1 - q2, q2 - q4
    if d1 == 0 or d2 == 0 or (d1 > 0) != (d2 > 0) or not math.isfinite(d1 / d2):
        return math.nan, q4, abs(d2)
    p = math.log(d1 / d2) / math.log(ratio)
    if p <= 0:
        return math.nan, q4, abs(d2)
    q0 = q4 - d2 / (ratio ** p - 1)
    q0_first = q4 - d2 / (ratio - 1)
    off_whole = abs(p - round(p)) > 0.1
    return p, q0, abs(q0 - q0_first) + off_whole * abs(d2) / (ratio ** p - 1)


def run_grid(files, schemes, h, workers, stop=None):
    """Summaries by (file, scheme, step): ``{(file, scheme, step): DataFrame}`` (each
    file's horizon, or ``stop`` [s])."""
    from orchestrator import load_experiment, run_experiment

    out = {}
    extra = {} if stop is None else {"simulation.stop": stop}
    for name in files:
        for scheme in schemes:
            for step in (h, h / 2, h / 4):
                exp = load_experiment(ROOT / "experiments" / f"{name}.yaml", overrides={
                    "simulation.step": step, "record.interval": step,
                    "simulation.algorithm": scheme, **extra})
                res = run_experiment(exp, executor="processes" if workers > 1 else "serial",
                                     workers=workers, plots=False)
                if not res.ok:
                    raise SystemExit(f"{name} {scheme} h={step:g}: a case failed")
                out[name, scheme, step] = res.summary.set_index("case")
                print(f"  ran {name} {scheme} h={step:g}", file=sys.stderr)
    return out


def figure_values(summary, case, figure, step) -> float:
    """One figure of one case at one step (the plain sums scaled to H_PAPER)."""
    column, scaled = FIGURES[figure]
    value = float(summary.loc[case, column])
    return value * step / H_PAPER if scaled else value


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{x:.4g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"


def tables(grid, files, schemes, h) -> str:
    """The Markdown tables: per file, per scheme, one row per case and figure."""
    lines = []
    for name in files:
        first = grid[name, schemes[0], h]
        figures = [f for f in FIGURES if first[FIGURES[f][0]].notna().any()]
        lines += [f"### {name}", "",
                  "| case | figure | scheme | h | h/2 | h/4 | order p | h -> 0 | +- |",
                  "|---|---|---|---:|---:|---:|---:|---:|---:|"]
        for case in first.index:
            for fig in figures:
                for scheme in schemes:
                    q = [figure_values(grid[name, scheme, s], case, fig, s)
                         for s in (h, h / 2, h / 4)]
                    p, q0, err = richardson(*q)
                    lines.append(f"| {case} | {fig} | {scheme} | " + " | ".join(
                        _fmt(v) for v in q) + f" | {_fmt(p) if math.isfinite(p) else 'n/a'}"
                        f" | {_fmt(q0)} | {_fmt(err)} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=1e-3, help="the coarsest step [s]")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--schemes", nargs="+", default=list(SCHEMES), choices=SCHEMES)
    ap.add_argument("--files", nargs="+", default=list(FILES), choices=FILES)
    ap.add_argument("--stop", type=float, help="a shorter horizon [s] (a quick check)")
    ap.add_argument("--md", type=Path, help="also write the tables to this file")
    args = ap.parse_args(argv)
    grid = run_grid(args.files, args.schemes, args.h, args.workers, args.stop)
    text = tables(grid, args.files, args.schemes, args.h)
    print(text)
    if args.md:
        args.md.write_text(text + "\n")


if __name__ == "__main__":
    main()
