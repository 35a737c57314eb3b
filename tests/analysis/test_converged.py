"""The analysis scripts of issue 18 (experiments/analysis/converged.py, monolithic.py):
the Richardson estimate on problems of known order, and the monolithic loop against
closed forms."""

import importlib.util
import math
from pathlib import Path

import pytest

ANALYSIS = Path(__file__).resolve().parents[2] / "experiments" / "analysis"


def _script(name):
    spec = importlib.util.spec_from_file_location(f"analysis_{name}", ANALYSIS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


converged = _script("converged")


def _euler(h):
    """Explicit Euler on y' = -y, y(0) = 1, to t = 1: (1 - h)^(1/h), first order in h
    (the exact value 1/e)."""
    return (1.0 - h) ** round(1.0 / h)


def test_richardson_on_explicit_euler_is_first_order_and_extrapolates():
    h = 0.01
    q = [_euler(h), _euler(h / 2), _euler(h / 4)]
    p, q0, err = converged.richardson(*q)
    assert p == pytest.approx(1.0, abs=0.01)
    exact = math.exp(-1.0)
    assert abs(q0 - exact) < 0.02 * abs(q[2] - exact)  # 50x closer than the finest
    assert abs(q0 - exact) <= err  # the estimate covers the true error


def test_richardson_on_a_known_second_order_sequence_is_exact():
    """q(h) = 3 + 5 h^2: p = 2 and q0 = 3 (to rounding), error estimate zero but for the
    first-order comparison term."""
    q = [3 + 5 * h * h for h in (0.1, 0.05, 0.025)]
    p, q0, err = converged.richardson(*q)
    assert p == pytest.approx(2.0, rel=1e-9) and q0 == pytest.approx(3.0, rel=1e-12)
    assert err == pytest.approx(abs(q0 - (q[2] + (q[2] - q[1]))), rel=1e-9)


@pytest.mark.parametrize("q", [(1.0, 1.0, 1.0), (1.0, 2.0, 1.0), (2.0, 1.0, 1.0)])
def test_richardson_without_an_order(q):
    """No difference, a sign change or a vanishing last difference: no order, the finest
    value and its last difference returned."""
    p, q0, err = converged.richardson(*q)
    assert math.isnan(p) and q0 == q[2] and err == abs(q[1] - q[2])


def test_the_monolithic_loop_started_on_the_circle_commands_the_feed_forward():
    """fl started on the unit circle's start pose with xi = v_r: v = w = 1 exactly at
    t = 0 (the closed form of Table 1's 20002 = 2 (N + 1)); the state's derivative is
    the circle's velocity (0, 1), turn rate 1, and xi' = 0."""
    rhs, commands, start = _script("monolithic").loop("fl_circle")
    assert start == [1.0, 0.0, math.pi / 2, 1.0]
    v, w, xr, yr = commands(0.0, start)
    assert (v, w, xr, yr) == pytest.approx((1.0, 1.0, 1.0, 0.0), abs=1e-13)  # rounding
    assert rhs(0.0, start) == pytest.approx([0.0, 1.0, 1.0, 0.0], abs=1e-12)
