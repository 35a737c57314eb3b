"""The FMUs' log sinks (orchestrator/cosim/fmulog.py): one callback per FMI version,
dispatched to each instance's message list by the environment pointer."""

import pytest

from orchestrator.cosim import fmulog


@pytest.fixture
def sinks():
    a, b = [], []
    ka, kb = fmulog.new_sink(a), fmulog.new_sink(b)
    yield (ka, a), (kb, b)
    fmulog.drop_sink(ka)
    fmulog.drop_sink(kb)


def test_each_instance_gets_its_own_messages(sinks):
    (ka, a), (kb, b) = sinks
    assert kb == ka + 1 and ka > 0  # one counter for both FMI versions; 0 is no sink
    fmulog.fmi2_message(ka, b"inst", 3, b"logStatusError", b"wall hit at t=0.3")
    fmulog.fmi3_message(kb, 1, b"logWarning", "z > 1 \u00b5m".encode())
    fmulog.fmi2_message(ka, b"inst", 0, None, None)
    assert a == [(3, "logStatusError", "wall hit at t=0.3"), (0, "", "")]
    assert b == [(1, "logWarning", "z > 1 \u00b5m")]


def test_invalid_utf8_is_replaced_not_raised(sinks):
    (ka, a), _ = sinks
    fmulog.fmi2_message(ka, b"inst", 2, b"cat\xff", b"bad \xe9 byte")
    assert a == [(2, "cat\ufffd", "bad \ufffd byte")]


def test_a_dropped_or_foreign_environment(sinks, capsys):
    (ka, a), _ = sinks
    fmulog.drop_sink(ka)
    fmulog.drop_sink(ka)  # twice: no error
    fmulog.fmi2_message(ka, b"inst", 3, b"logStatusError", b"to nobody")
    fmulog.fmi3_message(ka, 3, b"logStatusError", b"dropped")  # FMI 3.0: ignored
    fmulog.fmi2_message(None, b"inst", 1, b"", b"foreign")
    assert a == []
    assert capsys.readouterr().out == "[ERROR] to nobody\n[WARNING] foreign\n"


def test_one_logger_per_version_for_the_process():
    assert fmulog.fmi2_logger() is fmulog.fmi2_logger()
    assert fmulog.fmi3_logger() is fmulog.fmi3_logger()
    cb = fmulog.fmi2_callbacks(12345)
    assert cb.componentEnvironment == 12345
