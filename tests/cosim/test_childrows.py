"""The rows of a supervised child (orchestrator/cosim/childrows.py): a fixed-step run
records into memory shared with its parent, a variable step and a recorded value-store
type go over the pipe; either way the supervised result is run_system's in this process,
bit for bit (names, order, dtypes, values), and the sink gets every row once, in order.
(tests/robust/test_isolation.py: the rows of runs that crash or hang.)"""

import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator import load_system, run_system
from orchestrator.cosim import childrows
from orchestrator.cosim.childrows import RowBuffer
from orchestrator.cosim.isolated import run_isolated
from tests.systems import REFERENCE_FMUS, loop_system

CLOSED_LOOP = Path(__file__).resolve().parents[2] / "experiments" / "closed_loop_circle.yaml"


def _same_columns(got: dict, ref: dict) -> None:
    assert list(got) == list(ref)
    for c in ref:
        assert got[c].dtype == ref[c].dtype, c
        np.testing.assert_array_equal(got[c], ref[c], err_msg=c)


def _joined(chunks: list[dict]) -> dict:
    return {c: np.concatenate([ch[c] for ch in chunks]) for c in chunks[0]}


@pytest.fixture
def mapped(monkeypatch):
    """The (n_real, n_int) widths each time this process maps a RowBuffer's blocks (the
    parent does, when the child's layout says its rows are shared)."""
    calls, blocks = [], RowBuffer.blocks

    def spy(self, n_real, n_int):
        calls.append((n_real, n_int))
        return blocks(self, n_real, n_int)

    monkeypatch.setattr(RowBuffer, "blocks", spy)
    return calls


def test_a_row_buffer_keeps_its_blocks_apart_and_shares_them_with_a_forked_child():
    buf = RowBuffer(5, 3)
    real, ints = buf.blocks(2, 1)
    assert real.shape == (5, 2) and ints.shape == (5, 1)
    assert real.flags.c_contiguous and ints.flags.c_contiguous  # the compiled loop's rows
    real[:] = np.arange(10.0).reshape(5, 2) * 1.5
    ints[:] = -7
    assert buf.counters() == (0, 0)
    pid = os.fork()
    if pid == 0:  # the child writes a row, then the counters that cover it
        real[4] = (99.0, -99.0)
        ints[4] = 12
        buf.publish(5, 40)
        os._exit(0)
    os.waitpid(pid, 0)
    assert buf.counters() == (5, 40)
    np.testing.assert_array_equal(real[:4], np.arange(8.0).reshape(4, 2) * 1.5)
    np.testing.assert_array_equal(real[4], [99.0, -99.0])
    np.testing.assert_array_equal(ints[:, 0], [-7, -7, -7, -7, 12])
    del real, ints
    buf.close()


def test_a_fixed_step_run_comes_back_through_the_shared_rows_bit_for_bit(fixture_fmu, mapped):
    system = load_system(loop_system(fixture_fmu, stop=1.0, step=0.05,
                                     record={"variables": ["a.y", "g.y", "a.count"]}))
    chunks = []
    res = run_isolated(system, sink=chunks.append)
    ref = run_system(system)
    assert res.ok and ref.ok
    assert mapped == [(2, 1)]  # y and y as float64, count as int32, shared
    _same_columns(res.columns, ref.columns)
    np.testing.assert_allclose(res.columns["a.y"], 0.95 ** np.arange(21), rtol=1e-14)  # Euler
    _same_columns(_joined(chunks), ref.columns)  # the sink: every row once, in order


def test_a_variable_step_run_comes_back_over_the_pipe_bit_for_bit(built_fmu, mapped):
    c = yaml.safe_load(CLOSED_LOOP.read_text())
    for comp in c["components"].values():
        comp["fmu"] = str(built_fmu(comp["fmu"]))
    # 0.01 s: the start of the transient, ~400 accepted steps, each a row and a chunk over
    # the pipe (0.03 s: ~600, 1.6 times the CPU; the equality holds at any horizon)
    c["simulation"].update(stop=0.01, step=1e-2, step_control={"tolerance": 1e-2})
    c["record"] = {"variables": ["robot.x", "robot.y", "controller.singular_steps"]}
    system = load_system(c)
    assert RowBuffer.of(system) is None  # rows not known in advance
    chunks = []
    res = run_isolated(system, sink=chunks.append)
    ref = run_system(system)
    assert res.ok and ref.ok and mapped == []
    assert res.metadata["step_control"] == ref.metadata["step_control"]
    assert res.metadata["step_control"]["accepted"] >= 3 and len(chunks) >= 2
    _same_columns(res.columns, ref.columns)
    _same_columns(_joined(chunks), ref.columns)


@pytest.mark.skipif(not REFERENCE_FMUS.is_dir(), reason=f"no Reference FMUs at {REFERENCE_FMUS}")
def test_a_recorded_float32_comes_back_over_the_pipe_bit_for_bit(mapped):
    ft = str(REFERENCE_FMUS / "fmi3" / "Feedthrough.fmu")
    system = load_system({
        "name": "ft3", "components": {"a": {"fmu": ft, "start": {"Float32_continuous_input":
                                                                 0.1}}},
        "simulation": {"start": 0.0, "stop": 0.5, "step": 0.1},
        "record": {"variables": ["a.Float32_continuous_output", "a.Float64_continuous_output"]},
    })
    res = run_isolated(system)
    ref = run_system(system)
    assert res.ok and ref.ok and mapped == []  # a value-store column: not shared
    assert res.columns["a.Float32_continuous_output"].dtype == np.float32
    assert res.columns["a.Float32_continuous_output"][0] == np.float32(0.1)
    _same_columns(res.columns, ref.columns)


def test_a_child_that_sends_no_layout_leaves_no_rows():
    got = childrows.Received(None, None, RowBuffer(3, 1))
    got.poll()
    got.finish()
    assert not got.shared
    assert list(got.columns()) == ["time"] and got.columns()["time"].size == 0
