"""Table 1's closed loop as one ODE (no co-simulation): its continuous-time tracking
error, and eq 30 read as a sum over the steps of a variable-step solver (issue 18).

Usage::

    python experiments/analysis/monolithic.py [--md OUT.md] [--rtols 1e-3 1e-4 1e-5 1e-6]
        [--atols 1e-3 1e-4 1e-6 1e-8] [--cases fl_circle ...]

The kinematic robot (x' = v cos th, y' = v sin th, th' = w), the law's extension state
(xi for ``fl``, eta for ``fl_chaos``) and, for ``fl_chaos``, the gyroscope (theta_g,
theta_g') are one state, integrated by ``scipy.integrate.solve_ivp``. The right-hand side
uses gyrobot's own model functions (``fmus.controller.controller_model`` for the laws,
with their regularisation sign(d) max(|d|, eps); ``fmus.reference.reference_model``;
``fmus.gyroscope.gyroscope_model``) and Table 1's settings (experiments/paper_table1.yaml:
poles -100 / -150, alpha 0.01, eps 1e-3, 10 s, the robot started on the reference's
start pose, the extension on the reference's feed-forward), so what differs from the
co-simulation is the discretisation alone.

1. ``continuous``: DOP853 at rtol 1e-12, atol 1e-13: the maximum position error
   |(x, y) - (x_r, y_r)| over t >= 2 s, on the solver's own points and a 1e-3 s grid
   (dense output).
2. ``variable-step``: RK45 (Dormand-Prince, Simulink's ode45) at rtol 1e-3 (Simulink's
   default; ``--rtols`` adds tighter ones), atol 1e-6 (Simulink's "auto" starts there;
   ``--atols`` varies it at rtol 1e-3), max step 0.2 s (Simulink's auto
   max step, (stop - start) / 50), output at the solver's steps only (Simulink's Refine
   = 1): eq 30's sum of v^2 + w^2 over those points (t0 and every accepted step), the
   number of points, and the integral (trapezoid over the same points).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from fmus.controller import controller_model as cm
from fmus.gyroscope import gyroscope_model as gm
from fmus.reference import reference_model as rm

#: Table 1's cases: law, reference shape, poles [1/s], start pose (x, y, theta)
CASES = {
    "fl_circle": ("fl", "circle", -100.0, (1.0, 0.0, math.pi / 2)),
    "fl_sine": ("fl", "sine", -100.0, (0.0, 0.0, math.pi / 4)),
    "fl_sinc": ("fl", "sinc", -100.0, (0.0, 1.0, 0.0)),
    "fl_chaos_circle": ("fl_chaos", "circle", -150.0, (1.0, 0.0, math.pi / 2)),
    "fl_chaos_sine": ("fl_chaos", "sine", -150.0, (0.0, 0.0, math.pi / 4)),
    "fl_chaos_sinc": ("fl_chaos", "sinc", -150.0, (0.0, 1.0, 0.0)),
}
ALPHA, EPS, STOP, TRANSIENT = 0.01, 1e-3, 10.0, 2.0
GYRO_START = (1.0, -1.0)  # rad, rad/s (paper section 2)


def loop(case: str):
    """``(rhs, commands, start)`` of a case: ``rhs(t, s)`` the state's derivative,
    ``commands(t, s) -> (v [m/s], w [rad/s], x_r, y_r)``, ``start`` the state at t = 0
    (x, y, th, ext[, theta_g, theta_g'])."""
    law, shape, pole, pose = CASES[case]
    k_d, k_p = cm.gains(pole, pole)
    gp = gm.params()

    def law_at(t, s):
        x, y, th, ext = s[:4]
        r = rm.reference(t, shape)
        c, sn = math.cos(th), math.sin(th)
        if law == "fl":
            ext_dot, v, w, _ = cm.fl_law(ext, x, y, c, sn, r["x_r"], r["y_r"], r["x_r_dot"],
                                         r["y_r_dot"], r["x_r_ddot"], r["y_r_ddot"], k_d,
                                         k_p, EPS)
            return ext_dot, v, w, r, None
        ex, ey, eth = cm.frame_errors(c, sn, x, y, th, r["x_r"], r["y_r"], r["theta_r"])
        g = gm.outputs(t, s[4], s[5], gp)
        ext_dot, v, w, _ = cm.fl_chaos_law(
            ext, ex, ey, eth, math.cos(eth), math.sin(eth), r["v_r"], r["omega_r"],
            r["v_r_dot"], r["omega_r_dot"], *g, ALPHA, k_d, k_p, EPS)
        return ext_dot, v, w, r, g

    def rhs(t, s):
        ext_dot, v, w, _, g = law_at(t, s)
        th = s[2]
        out = [v * math.cos(th), v * math.sin(th), w, ext_dot]
        return out if g is None else out + [g[1], g[2]]

    def commands(t, s):
        _, v, w, r, _ = law_at(t, s)
        return v, w, r["x_r"], r["y_r"]

    r0 = rm.reference(0.0, shape)
    ext0 = cm.initial_extension(law, r0["v_r"], r0["omega_r"], 0.0, 0.0, EPS)
    start = [*pose, ext0] + (list(GYRO_START) if law == "fl_chaos" else [])
    return rhs, commands, start


def _along(commands, t, y):
    """v, w, x_r, y_r at the points (t, y.T)."""
    return np.array([commands(ti, si) for ti, si in zip(t, y.T, strict=True)]).T


def continuous_error(case: str) -> float:
    """The maximum position error [m] over t >= TRANSIENT of the DOP853 solution (its own
    points and a 1e-3 s grid)."""
    rhs, commands, start = loop(case)
    sol = solve_ivp(rhs, (0.0, STOP), start, method="DOP853", rtol=1e-12, atol=1e-13,
                    dense_output=True)
    assert sol.success, sol.message
    grid = np.union1d(np.linspace(TRANSIENT, STOP, 8001), sol.t[sol.t >= TRANSIENT])
    y = sol.sol(grid)
    _, _, xr, yr = _along(commands, grid, y)
    return float(np.max(np.hypot(y[0] - xr, y[1] - yr)))


def variable_step_energy(case: str, rtol: float = 1e-3, atol: float = 1e-6,
                         max_step: float = 0.2):
    """eq 30 over the steps of RK45 (Simulink-like: output at the accepted steps).

    Parameters
    ----------
    case : str
        A key of :data:`CASES`.
    rtol, atol, max_step : float
        solve_ivp's tolerances and maximum step [s].

    Returns
    -------
    tuple
        ``(energy_sum, n_points, integral [m^2/s + rad^2/s], ok)``: the plain sum of
        v^2 + w^2 over the solver's points (t0 included), their number, the trapezoid
        over them, and whether the solver reached STOP.
    """
    rhs, commands, start = loop(case)
    sol = solve_ivp(rhs, (0.0, STOP), start, method="RK45", rtol=rtol, atol=atol,
                    max_step=max_step)
    v, w, _, _ = _along(commands, sol.t, sol.y)
    y = v * v + w * w
    return float(np.sum(y)), len(sol.t), float(np.trapezoid(y, sol.t)), bool(sol.success)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtols", nargs="+", type=float, default=[1e-3, 1e-4, 1e-5, 1e-6])
    ap.add_argument("--atols", nargs="+", type=float, default=[1e-3, 1e-4, 1e-6, 1e-8])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--md", type=Path)
    args = ap.parse_args(argv)
    lines = ["| case | continuous max error t >= 2 s [m] |", "|---|---:|"]
    for case in args.cases:
        if CASES[case][0] == "fl":
            lines.append(f"| {case} | {continuous_error(case):.2e} |")
    lines += ["", "| case | rtol | atol | energy (sum over steps) | points | integral | "
              "reached 10 s |", "|---|---:|---:|---:|---:|---:|---|"]
    tolerances = [(r, 1e-6) for r in args.rtols] + [(1e-3, a) for a in args.atols
                                                    if a != 1e-6]
    for case in args.cases:
        for rtol, atol in tolerances:
            e, n, integral, ok = variable_step_energy(case, rtol, atol)
            lines.append(f"| {case} | {rtol:g} | {atol:g} | {e:.4g} | {n} | {integral:.4g}"
                         f" | {'yes' if ok else 'no'} |")
    text = "\n".join(lines)
    print(text)
    if args.md:
        args.md.write_text(text + "\n")


if __name__ == "__main__":
    main()
