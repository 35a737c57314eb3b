"""The master's coupling semantics, pinned down with mock slaves and closed forms.

Reference values are written from the documented semantics (docs/system.md), not from
the master: e.g. for a ramp source y = t feeding a delay, the delay's output at t_{k+1}
is the source value its input saw during step k, i.e. t_{k+1} (source earlier in the
Gauss-Seidel order) or t_k (Jacobi, or source later in the order).
"""

import numpy as np
import pytest

from tests import mocks
from tests.mocks import run


@pytest.mark.parametrize("algorithm, order, lag", [
    ("gauss-seidel", None, 0),              # derived order: ramp before delay
    ("gauss-seidel", ["ramp", "delay"], 0),  # source earlier: sees t_{k+1}
    ("gauss-seidel", ["delay", "ramp"], 1),  # source later: sees t_k
    ("jacobi", None, 1),                    # every input sees t_k
])
def test_one_step_delay(algorithm, order, lag):
    h, n = 0.1, 10
    _, res = run({"ramp": mocks.Ramp("ramp"), "delay": mocks.Delay("delay")},
                 ["ramp.y -> delay.u"], algorithm, order, stop=n * h, step=h)
    assert res.ok, res.message
    df = res.dataframe
    k = np.arange(1, n + 1)
    expected = (k - lag) * h  # delay.y(t_k) = ramp(t_{k-lag})
    np.testing.assert_allclose(df["delay.y"].to_numpy()[1:], expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(df["ramp.y"], df["time"], rtol=0, atol=1e-12)
    # at t0 the delay shows its initial output (no step done yet)
    assert df["delay.y"].iloc[0] == -1.0


@pytest.mark.parametrize("algorithm, order, lag", [
    ("jacobi", None, 1),                         # feedthrough refreshed: only the delay lags
    ("gauss-seidel", None, 0),                   # ramp, gain, delay
    ("gauss-seidel", ["delay", "ramp", "gain"], 1),
    ("gauss-seidel", ["gain", "ramp", "delay"], 0),  # gain before its source: refreshed
])
def test_feedthrough_chain(algorithm, order, lag):
    """ramp -> gain (y = 2u, direct feedthrough) -> delay."""
    h, n = 0.1, 8
    comps = {"ramp": mocks.Ramp("ramp"), "gain": mocks.Gain("gain"),
             "delay": mocks.Delay("delay")}
    system, res = run(comps, ["ramp.y -> gain.u", "gain.y -> delay.u"], algorithm, order,
                      stop=n * h, step=h)
    assert res.ok, res.message
    df = res.dataframe
    # the feedthrough output is consistent with its source at every recorded time
    np.testing.assert_allclose(df["gain.y"], 2 * df["time"], rtol=0, atol=1e-12)
    k = np.arange(1, n + 1)
    np.testing.assert_allclose(df["delay.y"].to_numpy()[1:], 2 * (k - lag) * h, atol=1e-12)
    if order is None:
        assert system.order == (["ramp", "gain", "delay"] if algorithm == "gauss-seidel"
                                else system.order)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_feedback_through_feedthrough_gain(algorithm):
    """x' = -x as an Euler integrator and a feedthrough gain k = -1: both schemes give
    x_k = (1 - h)^k exactly, since the gain adds no delay."""
    h, n = 0.05, 40
    comps = {"plant": mocks.Euler("plant", x0=1.0), "gain": mocks.Gain("gain", k=-1.0)}
    _, res = run(comps, ["plant.y -> gain.u", "gain.y -> plant.u"], algorithm,
                 stop=n * h, step=h)
    assert res.ok, res.message
    np.testing.assert_allclose(res.dataframe["plant.y"], (1 - h) ** np.arange(n + 1),
                               rtol=1e-13)


@pytest.mark.parametrize("algorithm, order, matrix", [
    # x1' = x2, x2' = -x1 by two Euler integrators; one step is x_{k+1} = M x_k
    ("jacobi", None, lambda h: np.array([[1.0, h], [-h, 1.0]])),
    # a stepped first: b sees a(t_{k+1}) = x1 + h x2 (symplectic Euler)
    ("gauss-seidel", ["a", "b"], lambda h: np.array([[1.0, h], [-h, 1.0 - h * h]])),
    # b stepped first: a sees b(t_{k+1}) = x2 - h x1
    ("gauss-seidel", ["b", "a"], lambda h: np.array([[1.0 - h * h, h], [-h, 1.0]])),
])
def test_oscillator_closed_form(algorithm, order, matrix):
    h, n = 0.1, 30
    comps = {"a": mocks.Euler("a", x0=1.0), "b": mocks.Euler("b", x0=0.0)}
    # b integrates -a: a negating gain would add a component, so b's input is -x1 via k
    comps["neg"] = mocks.Gain("neg", k=-1.0)
    conns = ["b.y -> a.u", "a.y -> neg.u", "neg.y -> b.u"]
    full_order = None if order is None else (
        ["a", "neg", "b"] if order == ["a", "b"] else ["b", "a", "neg"])
    _, res = run(comps, conns, algorithm, full_order, stop=n * h, step=h)
    assert res.ok, res.message
    M = matrix(h)
    expected = np.array([np.linalg.matrix_power(M, k) @ [1.0, 0.0] for k in range(n + 1)])
    np.testing.assert_allclose(res.dataframe["a.y"], expected[:, 0], atol=1e-13)
    np.testing.assert_allclose(res.dataframe["b.y"], expected[:, 1], atol=1e-13)
    if algorithm == "jacobi":  # explicit Euler's amplitude grows like (1 + h^2)^(k/2)
        r2 = res.dataframe["a.y"] ** 2 + res.dataframe["b.y"] ** 2
        np.testing.assert_allclose(r2, (1 + h * h) ** np.arange(n + 1), rtol=1e-12)


@pytest.mark.parametrize("algorithm, m, expected", [
    # delay with step_multiple m steps at k = 0, m, 2m, ... from t_k with m h and input
    # held; its output is published at t_{k+m}, holding the previous value in between.
    # GS (ramp first): input = ramp(t_{k+1}); Jacobi: input = ramp(t_k).
    ("gauss-seidel", 2, lambda j, h: np.where(j >= 2, (2 * (j // 2) - 1) * h, -1.0)),
    ("jacobi", 2, lambda j, h: np.where(j >= 2, (2 * (j // 2) - 2) * h, -1.0)),
    ("gauss-seidel", 3, lambda j, h: np.where(j >= 3, (3 * (j // 3) - 2) * h, -1.0)),
    ("jacobi", 1, lambda j, h: np.where(j >= 1, (j - 1) * h, -1.0)),
])
def test_decimation(algorithm, m, expected):
    h, n = 0.1, 12
    comps = {"ramp": mocks.Ramp("ramp"), "delay": mocks.Delay("delay")}
    _, res = run(comps, ["ramp.y -> delay.u"], algorithm, stop=n * h, step=h,
                 multiples={"delay": m})
    assert res.ok, res.message
    j = np.arange(n + 1)
    np.testing.assert_allclose(res.dataframe["delay.y"], expected(j, h), atol=1e-12)
    # the slave saw only its own communication points
    steps = [c for c in comps["delay"].calls if isinstance(c, tuple)]
    assert steps == [("setup_experiment", 0.0, n * h)]


@pytest.mark.parametrize("start, stop, step, interval, n_rows", [
    (0.0, 1.0, 0.1, None, 11),
    (0.1, 0.7, 0.1, None, 7),        # 0.1 + 6 * 0.1 = 0.7000000000000001 in floats
    (0.0, 10.0, 1e-3, 1e-2, 1001),
    (2.5, 3.0, 0.05, 0.25, 3),
    (0.0, 3.0, 0.1, 0.3, 11),
])
def test_time_grid(start, stop, step, interval, n_rows):
    comps = {"ramp": mocks.Ramp("ramp")}
    system, res = run(comps, [], start=start, stop=stop, step=step, interval=interval)
    t = res.dataframe["time"].to_numpy()
    assert len(t) == n_rows == system.n_steps // system.record_every + 1
    assert t[0] == start and t[-1] == stop  # exactly
    every = system.record_every
    # t_k = t0 + k h computed, never accumulated
    k = np.arange(n_rows - 1) * every
    assert list(t[:-1]) == [start + kk * step for kk in k]
    # the ramp recorded its own time: same grid (to rounding of t + h inside the mock)
    np.testing.assert_allclose(res.dataframe["ramp.y"], t, rtol=0, atol=1e-12)


def test_accumulated_time_would_differ():
    """The grid is not a running sum: 0.1 added 1000 times is not 100.0."""
    acc = 0.0
    for _ in range(1000):
        acc += 0.1
    assert acc != 100.0
    _, res = run({"ramp": mocks.Ramp("ramp")}, [], stop=100.0, step=0.1, interval=10.0)
    assert res.dataframe["time"].iloc[-1] == 100.0
    assert list(res.dataframe["time"]) == [10.0 * j for j in range(11)]


def test_integer_and_boolean_connections():
    comps = {"count": mocks.Counter("count"), "sink": mocks.IntSink("sink")}
    _, res = run(comps, ["count.n -> sink.i", "count.odd -> sink.b"], "jacobi",
                 stop=0.5, step=0.1)
    assert res.ok, res.message
    df = res.dataframe
    assert df["count.n"].tolist() == [0, 1, 2, 3, 4, 5]
    assert df["sink.i_seen"].tolist() == [-1, 0, 1, 2, 3, 4]  # Jacobi: one step late
    assert df["sink.b_seen"].tolist() == [False, False, True, False, True, False]
    assert df["count.n"].dtype.kind == "i" and df["sink.b_seen"].dtype == bool
