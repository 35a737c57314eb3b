"""orchestrator.results.metrics against hand computations and analytic signals."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import trapezoid

from orchestrator.results.metrics import (
    METRICS,
    MetricSpec,
    compute,
    energy_integral,
    energy_sum,
    peak_abs,
    position_errors,
)
from orchestrator.system.structs import check


# -- energy_sum (eq 30, a plain sum) -------------------------------------------------------
def test_energy_sum_by_hand():
    # 1 + 16 + 4 + 25 + 9 + 36
    assert energy_sum([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]) == 91.0
    assert energy_sum([-2.0], [0.5]) == 4.25


def test_energy_sum_doubles_when_the_record_interval_halves():
    """The plain sum counts samples: a constant signal over 1 s sampled every 0.1 s (11
    samples) sums 11 c^2, every 0.05 s (21 samples) 21 c^2."""
    c = 3.0
    assert energy_sum(np.full(11, c), np.zeros(11)) == 11 * c * c
    assert energy_sum(np.full(21, c), np.zeros(21)) == 21 * c * c


def test_energy_sum_of_no_sample_is_nan():
    assert math.isnan(energy_sum([], []))


# -- energy_integral (trapezoidal rule) ----------------------------------------------------
@pytest.mark.parametrize("n", [4, 7, 100, 1001])
def test_integral_of_sin_squared_over_a_period_is_pi(n):
    """int_0^{2 pi} sin^2 t dt = pi; the trapezoidal rule on a uniform grid of n - 1 >= 3
    intervals is exact for sin^2 = (1 - cos 2t) / 2 over a whole period."""
    t = np.linspace(0.0, 2 * math.pi, n)
    assert energy_integral(t, np.sin(t), np.zeros(n)) == pytest.approx(math.pi, abs=1e-12)
    # sin^2 + cos^2 = 1: the integral is the length of the interval
    assert energy_integral(t, np.sin(t), np.cos(t)) == pytest.approx(2 * math.pi, abs=1e-12)


@pytest.mark.parametrize("n_intervals", [1, 4, 10, 37])
def test_trapezoid_error_of_t_squared(n_intervals):
    """a = t on [0, 1]: y = t^2, whose exact integral is 1/3; the trapezoidal rule's error
    is (b - a) h^2 f'' / 12 = h^2 / 6 exactly (f'' = 2 is constant)."""
    h = 1.0 / n_intervals
    t = np.linspace(0.0, 1.0, n_intervals + 1)
    assert energy_integral(t, t, np.zeros_like(t)) == pytest.approx(1 / 3 + h * h / 6,
                                                                    rel=1e-13)


def test_integral_on_a_non_uniform_grid_by_hand_and_scipy():
    t = np.array([0.0, 1.0, 3.0])
    a = np.array([0.0, 1.0, 3.0])  # y = a^2 = 0, 1, 9
    # 1 * (0 + 1) / 2 + 2 * (1 + 9) / 2
    assert energy_integral(t, a, np.zeros(3)) == 10.5
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.01, 0.2, 50))
    a, b = rng.normal(size=50), rng.normal(size=50)
    assert energy_integral(t, a, b) == pytest.approx(trapezoid(a * a + b * b, t), rel=1e-13)


@pytest.mark.parametrize("n", [0, 1])
def test_integral_of_fewer_than_two_samples_is_nan(n):
    assert math.isnan(energy_integral(np.zeros(n), np.ones(n), np.ones(n)))


# -- position errors and the transient window ----------------------------------------------
def test_position_errors_after_the_transient_by_hand():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    x = np.array([100.0, 100.0, 3.0, 0.0])
    y = np.array([0.0, 0.0, 0.0, 4.0])
    zero = np.zeros(4)
    rms, mx = position_errors(t, x, y, zero, zero, transient=1.5)  # distances 3, 4 kept
    assert rms == pytest.approx(math.sqrt((9 + 16) / 2), rel=1e-15)
    assert mx == 4.0
    rms, mx = position_errors(t, x, y, zero, zero, transient=0.0)  # every sample
    assert mx == 100.0
    assert rms == pytest.approx(math.sqrt((2 * 100**2 + 9 + 16) / 4), rel=1e-15)


def test_a_transient_on_the_record_grid_includes_its_sample():
    """Ten steps of 0.1 s sum to 0.9999999999999999, not 1.0: the 1e-9 s tolerance keeps
    that sample in a window that starts at transient = 1.0."""
    t = np.cumsum([0.0] + [0.1] * 10)
    assert t[-1] < 1.0
    x = np.arange(11, dtype=float)
    zero = np.zeros(11)
    rms, mx = position_errors(t, x, zero, zero, zero, transient=1.0)
    assert (rms, mx) == (10.0, 10.0)  # only the last sample, distance 10


def test_a_horizon_shorter_than_the_transient_gives_nan():
    """No sample at t >= transient (the run ended before the transient, or failed): the
    position errors are NaN, not 0."""
    t = np.linspace(0.0, 1.0, 11)
    zero = np.zeros(11)
    rms, mx = position_errors(t, zero + 1, zero, zero, zero, transient=2.0)
    assert math.isnan(rms) and math.isnan(mx)


def test_peak_abs():
    assert peak_abs([0.5, -3.0, 2.0]) == 3.0
    assert math.isnan(peak_abs([]))


# -- MetricSpec ----------------------------------------------------------------------------
def test_spec_variables_and_validation():
    spec = MetricSpec(velocity=("c.v", "c.w"), reference=("r.x", "r.y"))
    assert spec.variables() == {"velocity[0]": "c.v", "velocity[1]": "c.w",
                                "reference[0]": "r.x", "reference[1]": "r.y"}
    assert MetricSpec().singular == "controller.singular_steps"
    assert check({"transient": -1.0}, MetricSpec)[1] == [
        ("transient", "must be greater than or equal to 0 (got -1.0)")]
    assert check({"velocty": ["a", "b"]}, MetricSpec)[1] == [
        ("velocty", "unknown key (a typo?); did you mean 'velocity'?")]
    assert check({"velocity": ["a", "b"]}, MetricSpec) == (
        MetricSpec(velocity=("a", "b")), [])  # a YAML list: the pair, as a tuple


# -- compute -------------------------------------------------------------------------------
SPEC = MetricSpec(transient=1.0, velocity=("c.v", "c.w"), torque=("c.t1", "c.t2"),
                  position=("r.x", "r.y"), reference=("ref.x", "ref.y"))


def _frame():
    return pd.DataFrame({
        "time": [0.0, 0.5, 1.0, 1.5],
        "c.v": [1.0, 2.0, -3.0, 0.0], "c.w": [0.0, 1.0, 0.0, -1.0],
        "c.t1": [2.0, 0.0, 0.0, 0.0], "c.t2": [0.0, 0.0, 0.0, 2.0],
        "r.x": [9.0, 9.0, 3.0, 0.0], "r.y": [0.0, 0.0, 4.0, 0.0],
        "ref.x": [0.0, 0.0, 0.0, 0.0], "ref.y": [0.0, 0.0, 0.0, 1.0],
        "controller.singular_steps": pd.array([0, 1, 1, 2], dtype="Int32"),
    })


def test_compute_every_metric_by_hand():
    out = compute(_frame(), SPEC, record_interval=0.5, horizon=1.5)
    assert list(out) == list(METRICS)
    # v^2 + w^2 = 1, 5, 9, 1
    assert out["energy_sum"] == 16.0
    assert out["energy_integral"] == 0.5 * ((1 + 5) + (5 + 9) + (9 + 1)) / 2
    # tau1^2 + tau2^2 = 4, 0, 0, 4
    assert out["torque_energy_sum"] == 8.0
    assert out["torque_energy_integral"] == 0.5 * (4 + 4) / 2
    # t >= 1: distances hypot(3, 4) = 5 and hypot(0, -1) = 1
    assert out["rms_position_error"] == pytest.approx(math.sqrt(13.0), rel=1e-15)
    assert out["max_position_error"] == 5.0
    assert (out["peak_v"], out["peak_omega"]) == (3.0, 1.0)
    assert out["singular_steps"] == 2.0
    assert (out["n_samples"], out["record_interval"], out["horizon"], out["t_end"]) == \
        (4, 0.5, 1.5, 1.5)


def test_compute_without_spec_or_columns_gives_nan():
    df = _frame()
    out = compute(df, None)
    assert out["singular_steps"] == 2.0  # the default counter is still reported
    assert out["n_samples"] == 4 and out["t_end"] == 1.5
    assert all(math.isnan(out[m]) for m in ("energy_sum", "rms_position_error",
                                            "record_interval", "horizon"))
    out = compute(df.drop(columns=["c.w", "ref.y"]), SPEC)  # half of two pairs missing
    assert all(math.isnan(out[m]) for m in ("energy_sum", "peak_v", "rms_position_error"))
    assert out["torque_energy_sum"] == 8.0


def test_compute_on_an_empty_record():
    """A run that failed before its first sample: only n_samples = 0 is a number."""
    df = _frame().iloc[:0]
    out = compute(df, SPEC, record_interval=0.5, horizon=1.5)
    assert out["n_samples"] == 0
    assert math.isnan(out["t_end"]) and math.isnan(out["singular_steps"])
    assert all(math.isnan(out[m]) for m in ("energy_sum", "energy_integral",
                                            "torque_energy_sum", "max_position_error",
                                            "peak_v"))


def test_every_metric_has_a_unit():
    from orchestrator.results.metrics import METRICS, UNITS

    assert set(METRICS) <= set(UNITS)
    assert UNITS["rms_position_error"] == "m" and UNITS["wall_time_s"] == "s"


def test_transient_warning_and_windows():
    from orchestrator.results.metrics import MetricSpec, transient_warning, windows

    spec = MetricSpec(transient=2.0, position=("r.x", "r.y"), reference=("f.x", "f.y"))
    assert transient_warning(spec, 0.0, 10.0) is None
    assert transient_warning(spec, 0.0, 1.0) == (
        "the metrics' transient (2 s) is not shorter than the horizon (0 to 1 s): "
        "rms_position_error and max_position_error are NaN (no sample left)")
    assert transient_warning(spec, 0.0, 2.0).endswith("are from the last sample alone")
    assert transient_warning(MetricSpec(transient=5.0), 0.0, 1.0) is None  # no errors
    assert transient_warning(None, 0.0, 1.0) is None
    w = windows(spec, 0.0, 10.0)
    assert w["transient"] == {"from_s": 2.0, "to_s": 10.0,
                              "metrics": ["rms_position_error", "max_position_error"]}
    assert w["all"]["from_s"] == 0.0 and "energy_sum" in w["all"]["metrics"]
    assert windows(None, 0.0, 1.0) == {}
