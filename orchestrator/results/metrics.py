"""Per-run metrics of an experiment: plain numpy functions on a run's columns.

The columns are those of a :class:`~orchestrator.cosim.observers.StepRecorder` run beside
the record (:func:`orchestrator.sweep.runner.run_case`): a ``time`` column [s] and one
``instance.variable`` column per variable the metrics read (:func:`step_variables`), one
row per COMMUNICATION STEP (t0 included), whatever the record interval: the record
interval decides only what is stored, never a metric. Which columns are the velocity
pair, the torques, the position and the reference is the experiment's ``metrics:``
section (:class:`MetricSpec`). :func:`compute` returns every metric of :data:`METRICS`,
NaN where it cannot be computed (a variable not given, no sample, a failed run's empty
record).

The paper's energy (eq 30) is the PLAIN SUM over the steps of v^2 + w^2: its value
depends on the communication step (halve the step and the sum doubles), so the summary
also gives ``horizon``, ``n_samples`` (the steps' grid points summed) and the dt-weighted
integral, which does not (up to the discretisation error).
"""

import math

import numpy as np

from orchestrator.system.schema import NonNegative
from orchestrator.system.structs import Strict

Pair = tuple[str, str]

#: every metric in the summary, in column order (units: :data:`UNITS`)
METRICS = (
    "energy_sum", "energy_integral", "torque_energy_sum", "torque_energy_integral",
    "rms_position_error", "max_position_error", "peak_v", "peak_omega", "singular_steps",
    "n_samples", "record_interval", "horizon", "t_end",
)

#: the unit of each metric (and of the summary's other computed columns): the one table
#: the result files' ``units`` and the printed headers take them from ("" = a count)
UNITS = {
    "energy_sum": "(m/s)^2+(rad/s)^2 summed per sample",
    "energy_integral": "m^2/s+rad^2/s",
    "torque_energy_sum": "(N.m)^2 summed per sample",
    "torque_energy_integral": "(N.m)^2.s",
    "rms_position_error": "m", "max_position_error": "m",
    "peak_v": "m/s", "peak_omega": "rad/s",
    "singular_steps": "", "n_samples": "",
    "record_interval": "s", "horizon": "s", "t_end": "s",
    "wall_time_s": "s",
}

#: the metrics computed over the window ``t >= transient`` (the others: every sample)
TRANSIENT_METRICS = ("rms_position_error", "max_position_error")


class MetricSpec(Strict, kw_only=True):
    """The experiment's ``metrics:`` section: which recorded columns the metrics use."""

    #: s: the position errors are computed for t >= transient
    transient: NonNegative = 0.0
    #: the pair (v, omega) summed in eq 30
    velocity: Pair | None = None
    #: the pair (tau1, tau2) of the torque laws
    torque: Pair | None = None
    #: the robot's (x, y)
    position: Pair | None = None
    #: the reference's (x_r, y_r)
    reference: Pair | None = None
    #: the Integer counter of regularised (singular) steps; its last value is reported
    singular: str = "controller.singular_steps"

    def variables(self) -> dict[str, str]:
        """Every recorded column the spec names, keyed by its place in the spec.

        Returns
        -------
        dict of str to str
            ``{"velocity[0]": "controller.v_cmd", "velocity[1]": ..., "torque[0]": ...}``
            for the pairs given (``velocity``, ``torque``, ``position``, ``reference``, in
            that order); ``singular`` is not included.
        """
        out = {}
        for key in ("velocity", "torque", "position", "reference"):
            for i, name in enumerate(getattr(self, key) or ()):
                out[f"{key}[{i}]"] = name
        return out


def step_variables(spec: MetricSpec | None) -> list[str]:
    """The ``instance.variable`` names the metrics read at every step.

    Parameters
    ----------
    spec : MetricSpec or None
        The experiment's metrics.

    Returns
    -------
    list of str
        :meth:`MetricSpec.variables`' names, then ``singular`` (without a spec: the
        default ``singular`` alone).
    """
    if spec is None:
        return [MetricSpec().singular]
    return [*spec.variables().values(), spec.singular]


def windows(spec: MetricSpec | None, t0: float, stop: float) -> dict:
    """The time windows the metrics are computed over (for the result files' metadata).

    Parameters
    ----------
    spec : MetricSpec or None
        The experiment's metrics.
    t0, stop : float
        The run's start and stop time [s].

    Returns
    -------
    dict
        ``{"transient": {"from_s": transient, "to_s": stop, "metrics": [...]}, "all":
        {"from_s": t0, "to_s": stop, "metrics": [...]}}``: :data:`TRANSIENT_METRICS` over
        ``t >= transient``, the other metrics of :data:`METRICS` over every sample;
        ``{}`` without a spec.
    """
    if spec is None:
        return {}
    rest = [m for m in METRICS if m not in TRANSIENT_METRICS]
    return {"transient": {"from_s": float(spec.transient), "to_s": float(stop),
                          "metrics": list(TRANSIENT_METRICS)},
            "all": {"from_s": float(t0), "to_s": float(stop), "metrics": rest}}


def transient_warning(spec: MetricSpec | None, t0: float, stop: float) -> str | None:
    """The warning when the transient window is not shorter than the horizon.

    Parameters
    ----------
    spec : MetricSpec or None
        The experiment's metrics.
    t0, stop : float
        The run's start and stop time [s].

    Returns
    -------
    str or None
        When ``transient >= stop`` and the position errors are computed: the text naming
        the transient, the horizon and what becomes of :data:`TRANSIENT_METRICS` (NaN
        when no sample is left; the last sample alone when ``transient == stop``). None
        otherwise.
    """
    if spec is None or spec.position is None or spec.reference is None:
        return None
    transient = float(spec.transient)
    if transient < stop:
        return None
    what = "NaN (no sample left)" if transient > stop else "from the last sample alone"
    return (f"the metrics' transient ({transient:g} s) is not shorter than the horizon "
            f"({t0:g} to {stop:g} s): {' and '.join(TRANSIENT_METRICS)} are {what}")


def _nan_if_empty(x: np.ndarray, value) -> float:
    return float(value) if len(x) else math.nan


def energy_sum(a: np.ndarray, b: np.ndarray) -> float:
    """The paper's energy (eq 30): the plain sum of ``a_k^2 + b_k^2`` over the samples.

    Parameters
    ----------
    a, b : array_like
        The pair at the samples, of equal length (in :func:`compute`: every
        communication step, t0 included): (v [m/s], omega [rad/s]) or the torques
        (tau1, tau2) [N m].

    Returns
    -------
    float
        ``sum_k a_k^2 + b_k^2``, per sample and not per second (halve the step and it
        doubles): m^2/s^2 + rad^2/s^2 for (v, omega), N^2 m^2 for torques. NaN when
        there is no sample.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    return _nan_if_empty(a, np.sum(a * a + b * b))


def energy_integral(t: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """The integral of ``a^2 + b^2`` over time, by the trapezoidal rule.

    Unlike :func:`energy_sum` it does not scale with the sampling step, up to the
    trapezoidal rule's error (``(t_end - t0) h^2 f'' / 12`` on a uniform grid of step h).

    Parameters
    ----------
    t : array_like
        Recorded times [s], increasing (not necessarily uniform).
    a, b : array_like
        The pair at those times: (v [m/s], omega [rad/s]) or (tau1, tau2) [N m].

    Returns
    -------
    float
        ``sum_k (t_{k+1} - t_k) (y_k + y_{k+1}) / 2`` with ``y = a^2 + b^2``: m^2/s +
        rad^2/s for (v, omega), N^2 m^2 s for torques. NaN for fewer than 2 samples.
    """
    t, a, b = np.asarray(t, float), np.asarray(a, float), np.asarray(b, float)
    if len(t) < 2:
        return math.nan
    y = a * a + b * b
    return float(np.sum(np.diff(t) * (y[1:] + y[:-1]) / 2.0))


def position_errors(t, x, y, x_r, y_r, transient: float) -> tuple[float, float]:
    """RMS and maximum distance between the robot and the reference after the transient.

    Parameters
    ----------
    t : array_like
        Recorded times [s].
    x, y : array_like
        The robot's position [m] at those times.
    x_r, y_r : array_like
        The reference's position [m] at those times.
    transient : float
        Start of the window [s]: the samples with ``t >= transient`` count, within a
        relative 1e-9 (``1e-9 max(1, |transient|)``), so that a transient on the record
        grid includes its sample despite rounding in the recorded times.

    Returns
    -------
    rms, max : float
        ``sqrt(mean(d^2))`` and ``max(d)`` [m] of ``d = hypot(x - x_r, y - y_r)`` over the
        window. Both NaN when no sample is left (a horizon, or a failed run, shorter than
        the transient).
    """
    t = np.asarray(t, float)
    keep = t >= transient - 1e-9 * max(1.0, abs(transient))
    d = np.hypot(np.asarray(x, float)[keep] - np.asarray(x_r, float)[keep],
                 np.asarray(y, float)[keep] - np.asarray(y_r, float)[keep])
    if not len(d):
        return math.nan, math.nan
    return float(np.sqrt(np.mean(d * d))), float(np.max(d))


def peak_abs(a: np.ndarray) -> float:
    """The largest magnitude of a recorded signal.

    Parameters
    ----------
    a : array_like
        The signal at the recorded samples (any unit).

    Returns
    -------
    float
        ``max_k |a_k|`` over all samples (the transient included), in the unit of ``a``;
        NaN when there is no sample.
    """
    a = np.asarray(a, float)
    return float(np.max(np.abs(a))) if len(a) else math.nan


def compute(df, spec: MetricSpec | None, record_interval: float = math.nan,
            horizon: float = math.nan) -> dict[str, float]:
    """Every metric of :data:`METRICS` for one run's columns.

    Parameters
    ----------
    df : pandas.DataFrame or mapping of str to array_like
        A ``time`` column [s] and one ``instance.variable`` column per variable, one row
        per sample: every communication step (a StepRecorder's ``columns()``, as the
        sweeps pass), or a run's record (may be empty: a run that failed before its
        first sample).
    spec : MetricSpec or None
        Which columns are the velocity and torque pairs, the position and the reference;
        None: only the counts, times and ``singular_steps`` (default column) are given.
    record_interval : float, optional
        The system's record interval [s], reported as given.
    horizon : float, optional
        The system's simulated horizon ``stop - start`` [s], reported as given.

    Returns
    -------
    dict of str to float
        One value per name of :data:`METRICS`, in that order (``n_samples`` an int), NaN
        where it cannot be computed (no spec, a column of the pair not recorded, no
        sample):

        - ``energy_sum`` / ``energy_integral``: :func:`energy_sum` /
          :func:`energy_integral` of the ``velocity`` pair; ``torque_energy_*`` the same
          for ``torque``;
        - ``rms_position_error`` / ``max_position_error`` [m]: :func:`position_errors` of
          ``position`` against ``reference`` for t >= ``transient``;
        - ``peak_v`` [m/s], ``peak_omega`` [rad/s]: :func:`peak_abs` of the velocity pair;
        - ``singular_steps``: the last recorded value of ``spec.singular`` (an Integer
          count);
        - ``n_samples``: the rows the metrics saw (``n_steps + 1`` for a finished run
          with every step); ``record_interval`` [s] (what was stored) and ``horizon`` [s]
          as given; ``t_end`` [s]: the last time (< t0 + horizon for a failed run).
    """
    out = dict.fromkeys(METRICS, math.nan)
    cols = {c: np.asarray(df[c]) for c in df}
    t = cols["time"].astype(float) if "time" in cols else np.zeros(0)
    out.update(n_samples=len(t), record_interval=float(record_interval),
               horizon=float(horizon), t_end=float(t[-1]) if len(t) else math.nan)
    singular = spec.singular if spec is not None else MetricSpec().singular
    if singular in cols and len(t):
        out["singular_steps"] = float(cols[singular][-1])
    if spec is None:
        return out

    def has(pair):
        return pair is not None and all(c in cols for c in pair)

    def col(c):
        return cols[c].astype(float)

    if has(spec.velocity):
        v, w = (col(c) for c in spec.velocity)
        out.update(energy_sum=energy_sum(v, w), energy_integral=energy_integral(t, v, w),
                   peak_v=peak_abs(v), peak_omega=peak_abs(w))
    if has(spec.torque):
        a, b = (col(c) for c in spec.torque)
        out.update(torque_energy_sum=energy_sum(a, b),
                   torque_energy_integral=energy_integral(t, a, b))
    if has(spec.position) and has(spec.reference):
        x, y = (col(c) for c in spec.position)
        xr, yr = (col(c) for c in spec.reference)
        rms, mx = position_errors(t, x, y, xr, yr, float(spec.transient))
        out.update(rms_position_error=rms, max_position_error=mx)
    return out
