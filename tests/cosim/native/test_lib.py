"""The compiled library's loading and the field-by-field check of its ctypes mirror
(orchestrator/cosim/native/lib.py against the gyro_field table of _stepper.c)."""

import ctypes

import pytest

from orchestrator.cosim.native import lib


def test_the_build_matches_the_mirror_field_by_field():
    layout = lib.c_layout(lib.load())
    assert set(layout) == set(lib.MIRRORS)
    for cname, mirror in lib.MIRRORS.items():
        fields = dict(layout[cname])
        assert fields.pop("sizeof") == ctypes.sizeof(mirror)
        assert fields == {f[0]: getattr(mirror, f[0]).offset for f in mirror._fields_}
    assert lib.layout_mismatch(layout) is None
    # hand check of one offset: gyro_call is {void*, void*, size_t, void*, int, bool*}
    assert layout["gyro_call"]["kind"] == 4 * ctypes.sizeof(ctypes.c_void_p)


class _Swapped(ctypes.Structure):  # gyro_call with vrs and n swapped: same size
    _fields_ = [("fn", ctypes.c_void_p), ("n", ctypes.c_size_t), ("vrs", ctypes.c_void_p),
                ("buf", ctypes.c_void_p), ("kind", ctypes.c_int), ("conv", ctypes.c_void_p)]


class _Short(ctypes.Structure):  # gyro_timers without n_xfer
    _fields_ = [("t_step", ctypes.c_double), ("t_xfer", ctypes.c_double)]


class _Extra(ctypes.Structure):  # gyro_timers with a field C does not have
    _fields_ = [*lib.Timers._fields_, ("spare", ctypes.c_double)]


@pytest.mark.parametrize("mirrors, message", [
    ({"gyro_call": _Swapped}, "gyro_call.vrs is at offset 8 in C, 16 in _Swapped"),
    ({"gyro_timers": _Short}, "gyro_timers.n_xfer (offset 16) has no field in _Short"),
    ({"gyro_timers": _Extra}, "_Extra.spare is not a field of gyro_timers"),
    ({"gyro_nothing": lib.Timers}, "gyro_nothing is not in the library's layout table"),
])
def test_a_mismatch_names_the_field(mirrors, message):
    assert lib.layout_mismatch(lib.c_layout(lib.load()), mirrors) == message


def test_a_size_mismatch_is_named():
    layout = lib.c_layout(lib.load())
    layout["gyro_slot"]["sizeof"] += 8
    assert lib.layout_mismatch(layout) == (
        f"sizeof(gyro_slot) is {ctypes.sizeof(lib.Slot) + 8} in C, "
        f"{ctypes.sizeof(lib.Slot)} in Slot")


def test_a_stale_layout_refuses_the_build_naming_the_field(monkeypatch):
    real = lib.c_layout

    def stale(library):
        layout = real(library)
        layout["gyro_plan"]["rows"] += 8  # as if C had a field more before rows
        return layout

    monkeypatch.setattr(lib, "c_layout", stale)
    monkeypatch.setattr(lib, "_LIB", None)
    monkeypatch.setattr(lib, "_WHY_NOT", None)
    assert not lib.available()
    reason = lib.unavailable_reason()
    assert "stale build (gyro_plan.rows is at offset" in reason
    assert "in CPlan): reinstall gyrobot (pip install -e .)" in reason
    monkeypatch.undo()
    assert lib.available(), lib.unavailable_reason()
