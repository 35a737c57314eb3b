"""orchestrator.interrupt: within handle_signals a SIGINT / SIGTERM is recorded, not
raised; the handlers are restored after the block."""

from __future__ import annotations

import signal
import threading

import pytest

from orchestrator import interrupt


@pytest.fixture(autouse=True)
def _no_pending():
    """No recorded signal, and Python's default SIGINT handler, around each test."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    interrupt.clear()
    yield
    interrupt.clear()
    signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_is_recorded_not_raised(signum):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with interrupt.handle_signals():
        assert interrupt.requested() is None
        signal.raise_signal(signum)  # no KeyboardInterrupt, no exit
        assert interrupt.requested() == signum
    assert interrupt.requested() == signum  # kept after the block
    assert {s: signal.getsignal(s) for s in before} == before
    interrupt.clear()
    assert interrupt.requested() is None


def test_the_first_signal_wins_and_entry_clears_it():
    with interrupt.handle_signals():
        signal.raise_signal(signal.SIGTERM)
        signal.raise_signal(signal.SIGINT)
    assert interrupt.requested() == signal.SIGTERM
    with interrupt.handle_signals():
        assert interrupt.requested() is None  # a new block starts clean


def test_only_the_signals_given_are_handled():
    with interrupt.handle_signals(signals=(signal.SIGTERM,)):
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
        assert interrupt.requested() is None


def test_outside_the_main_thread_nothing_changes():
    seen = {}

    def worker():
        with interrupt.handle_signals():
            seen["handler"] = signal.getsignal(signal.SIGINT)

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    assert seen["handler"] is signal.default_int_handler


def test_signal_names():
    assert interrupt.signal_name(2) == "SIGINT"
    assert interrupt.signal_name(15) == "SIGTERM"
    assert interrupt.signal_name(12345) == "signal 12345"
    assert interrupt.CHECK_EVERY == 1000
