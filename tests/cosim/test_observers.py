"""The Recorder observer (orchestrator/cosim/observers.py) on a hand-made plan: its time
grid, its rows and its DataFrame, checked against hand-computed values."""

from types import SimpleNamespace

import numpy as np
import pandas as pd

from orchestrator.cosim.observers import Recorder, StepRecorder


def _plan():
    var = {"x": SimpleNamespace(type="Real"), "n": SimpleNamespace(type="Integer"),
           "b": SimpleNamespace(type="Boolean")}
    slave = SimpleNamespace(model=SimpleNamespace(variables=var))
    return SimpleNamespace(
        names=["a"], slaves=[slave], t0=0.5, h=0.1, stop=1.1, n_steps=6,
        real_store=np.zeros(2), int_store=np.zeros(2, dtype=np.int32),
        real_index={("a", "x"): 1}, int_index={("a", "n"): 0, ("a", "b"): 1})


def test_rows_every_third_step_and_the_grid():
    p = _plan()
    rec = Recorder([("a", "b"), ("a", "x"), ("a", "n")], every=3)
    rec.attach(p)
    assert rec.real.shape == (3, 1) and rec.int.shape == (3, 2)  # 6 // 3 + 1 rows
    for n, (x, k, b) in enumerate([(1.5, 7, 1), (2.5, 8, 0), (3.5, 9, 1)]):
        p.real_store[:] = (-1.0, x)
        p.int_store[:] = (k, b)
        rec.observe(3 * n)
    # t_n = t0 + n h at n = 0, 3 and the last point exactly stop
    np.testing.assert_array_equal(rec.times(), [0.5, 0.5 + 3 * 0.1, 1.1])
    df = rec.to_dataframe()
    assert list(df.columns) == ["time", "a.b", "a.x", "a.n"]
    pd.testing.assert_series_equal(df["a.x"], pd.Series([1.5, 2.5, 3.5], name="a.x"))
    assert df["a.n"].dtype == np.int32 and list(df["a.n"]) == [7, 8, 9]
    assert df["a.b"].dtype == bool and list(df["a.b"]) == [True, False, True]


def test_the_dataframe_holds_the_rows_recorded_so_far():
    p = _plan()
    rec = Recorder.of(SimpleNamespace(record=[("a", "x")], record_every=2))
    assert rec.every == 2
    rec.attach(p)
    p.real_store[1] = 4.0
    rec.observe(0)
    df = rec.to_dataframe()
    assert len(df) == 1 and df["time"].tolist() == [0.5] and df["a.x"].tolist() == [4.0]
    assert np.isnan(rec.real[1:]).all()  # rows not reached stay NaN


def test_a_step_recorder_keeps_every_step_of_its_variables():
    """StepRecorder.of_names: split at the first dot, duplicates once, names outside the
    stores left out; a row at every count 0 .. n_steps, the grid t0 + n h."""
    p = _plan()
    rec = StepRecorder.of_names(["a.x", "a.n", "a.x", "a.missing", "nodot"])
    assert rec.every == 1 and rec.record == [("a", "x"), ("a", "n"), ("a", "missing")]
    rec.attach(p)
    assert rec.real.shape == (7, 1) and rec.int.shape == (7, 1)
    for n in range(7):
        p.real_store[:] = (0.0, 10.0 + n)
        p.int_store[:] = (n, 0)
        rec.observe(n)
    cols = rec.columns()
    assert list(cols) == ["time", "a.x", "a.n"]
    np.testing.assert_allclose(cols["time"], 0.5 + 0.1 * np.arange(7), rtol=0, atol=1e-15)
    assert cols["time"][-1] == 1.1 and list(cols["a.x"]) == [10.0 + n for n in range(7)]
    assert list(cols["a.n"]) == list(range(7))
