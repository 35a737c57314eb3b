"""Figure helpers shared by the plots (:mod:`orchestrator.results.plots`,
:mod:`orchestrator.results.varplot`): min/max decimation of long lines, a figure of
panels with a fixed layout (margins in inches: no constrained layout, whose text-extent
passes cost most of a plot's time), robust axis limits that outliers do not set, and
saving a figure as PNG and/or SVG."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

#: points per drawn line at most (min/max envelope decimation)
MAX_POINTS = 4000

#: resolution of the PNG files [dots per inch]
DPI = 110

#: an axis spans at least this fraction of its signal's magnitude (a constant 1 with
#: rounding noise reads as a flat line at 1, not as noise filling the panel)
MIN_REL_SPAN = 0.1

#: robust limits: the quantiles of the regular samples that bound the axis (widened by
#: CLIP_WIDEN of their range on each side) ...
CLIP_QUANTILE = 0.02
CLIP_WIDEN = 0.25
#: ... used only when the whole range is more than this many times theirs
CLIP_RATIO = 4.0

#: the margins of a figure of panels [in]: left, right, bottom, top; between panels
MARGINS = {"left": 0.85, "right": 0.25, "bottom": 0.5, "top": 0.55, "wspace": 0.75,
           "hspace": 0.55}


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS):
    """Reduce a time series to about ``max_points`` samples, keeping every peak.

    Parameters
    ----------
    t, y : array_like
        Times [s] and values (any unit), of equal length.
    max_points : int, optional
        The number of samples kept, about (at most ``max_points`` plus one bin).

    Returns
    -------
    t, y : numpy.ndarray
        Unchanged when ``len(t) <= max_points``. Otherwise, for each bin of
        ``k = ceil(2 len(t) / max_points)`` consecutive samples, the samples of its
        (first) minimum and maximum in time order; the last, incomplete bin whole.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    n = len(t)
    if n <= max_points:
        return t, y
    k = int(math.ceil(2 * n / max_points))
    m = n // k
    tb, yb = t[: m * k].reshape(m, k), y[: m * k].reshape(m, k)
    i_min, i_max = np.argmin(yb, axis=1), np.argmax(yb, axis=1)
    first = np.minimum(i_min, i_max)
    second = np.maximum(i_min, i_max)
    rows = np.arange(m)
    tt = np.column_stack([tb[rows, first], tb[rows, second]]).ravel()
    yy = np.column_stack([yb[rows, first], yb[rows, second]]).ravel()
    return np.concatenate([tt, t[m * k:]]), np.concatenate([yy, y[m * k:]])


def grid_shape(n: int, ncols: int = 3) -> tuple[int, int]:
    """The rows and columns of a grid of ``n`` panels.

    Parameters
    ----------
    n : int
        The number of panels (at least 1).
    ncols : int, optional
        The most columns.

    Returns
    -------
    rows, cols : int
        ``cols = min(ncols, n)`` (at least 1) and the rows that hold ``n`` panels.
    """
    ncols = max(1, min(ncols, n))
    return int(math.ceil(n / ncols)), ncols


def panel_figure(nrows: int, ncols: int, panel=(3.6, 2.2), sharex=False, **margins):
    """A figure of ``nrows x ncols`` panels of a fixed size, with fixed margins.

    Parameters
    ----------
    nrows, ncols : int
        The grid (at least 1 each).
    panel : (float, float), optional
        One panel's width and height [in].
    sharex : bool or {"col", "row"}, optional
        Share the x axis (as ``Figure.subplots``): tick labels on the bottom row only.
    **margins : float
        Overrides of :data:`MARGINS` [in]: ``left``, ``right``, ``bottom``, ``top``
        (around the grid), ``wspace``, ``hspace`` (between panels).

    Returns
    -------
    fig : matplotlib.figure.Figure
        Of ``left + ncols panel_w + (ncols - 1) wspace + right`` by the same in height
        [in], on an Agg canvas (no display needed).
    axes : list of matplotlib.axes.Axes
        Row by row, ``nrows * ncols`` of them.
    """
    from matplotlib.figure import Figure

    m = {**MARGINS, **margins}
    pw, ph = panel
    width = m["left"] + ncols * pw + (ncols - 1) * m["wspace"] + m["right"]
    height = m["bottom"] + nrows * ph + (nrows - 1) * m["hspace"] + m["top"]
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(left=m["left"] / width, right=1 - m["right"] / width,
                        bottom=m["bottom"] / height, top=1 - m["top"] / height,
                        wspace=m["wspace"] / pw, hspace=m["hspace"] / ph)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=sharex).ravel().tolist()
    return fig, axes


def pixels(ax) -> int:
    """The width of a panel on the PNG [pixels] (at :data:`DPI`).

    Parameters
    ----------
    ax : matplotlib.axes.Axes

    Returns
    -------
    int
        At least 1.
    """
    fig = ax.get_figure()
    return max(1, int(ax.get_position().width * fig.get_figwidth() * DPI))


def envelope(ax, t, y):
    """``(t, y)`` reduced for drawing in ``ax``: a min/max envelope of two samples per
    pixel column of the panel (:func:`decimate`; every extreme kept).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel the line goes to (its width in pixels sets the number of points).
    t, y : array_like
        Times [s] (or any increasing abscissa) and values.

    Returns
    -------
    t, y : numpy.ndarray
    """
    return decimate(t, y, max(2 * pixels(ax), 16))


def robust_limits(values, regular=None) -> tuple[float, float]:
    """Axis limits that the regular samples set, padded, at least :data:`MIN_REL_SPAN`.

    Parameters
    ----------
    values : sequence of array_like
        The series drawn in the panel (any unit, the same for all).
    regular : sequence of array_like of bool, optional
        Per series, the samples allowed to set the range (e.g. not the singular steps);
        default all. NaN and infinite values never count.

    Returns
    -------
    lo, hi : float
        The whole range of the regular samples, unless it is more than
        :data:`CLIP_RATIO` times the range between their :data:`CLIP_QUANTILE` and
        ``1 - CLIP_QUANTILE`` quantiles: then that inner range widened by
        :data:`CLIP_WIDEN` of itself on each side (within the whole range; rare
        excursions, a start transient or a singular kick, are clipped: :func:`clipped`
        says how far they go). The span is at least
        ``MIN_REL_SPAN`` times the largest magnitude (1 when every value is 0), centred,
        and padded by 5 % on each side. ``(-1, 1)`` when no value is finite.
    """
    parts = []
    for i, v in enumerate(values):
        v = np.asarray(v, float)
        if regular is not None:
            v = v[np.asarray(regular[i], bool)]
        parts.append(v[np.isfinite(v)])
    v = np.concatenate(parts) if parts else np.array([])
    if not len(v):
        return -1.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    qlo, qhi = (float(q) for q in np.quantile(v, [CLIP_QUANTILE, 1 - CLIP_QUANTILE]))
    if hi - lo > CLIP_RATIO * (qhi - qlo):
        widen = CLIP_WIDEN * (qhi - qlo)
        lo, hi = max(lo, qlo - widen), min(hi, qhi + widen)
    floor = MIN_REL_SPAN * max(abs(lo), abs(hi)) or 1.0
    if hi - lo < floor:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * floor, mid + 0.5 * floor
    pad = 0.05 * (hi - lo)
    return lo - pad, hi + pad


def clipped(values, lo: float, hi: float) -> tuple[float | None, float | None]:
    """How far the values go beyond ``[lo, hi]``.

    Parameters
    ----------
    values : sequence of array_like
        The series drawn.
    lo, hi : float
        The axis limits.

    Returns
    -------
    below, above : float or None
        The smallest value below ``lo`` and the largest above ``hi`` (None: none).
    """
    v = np.concatenate([np.asarray(x, float).ravel() for x in values] or [np.array([])])
    v = v[np.isfinite(v)]
    below, above = v[v < lo], v[v > hi]
    return (float(below.min()) if len(below) else None,
            float(above.max()) if len(above) else None)


def clip_note(values, lo: float, hi: float, unit: str, t=None) -> str:
    """The note of a panel whose excursions are clipped, e.g. ``"clipped: max 2.7e+03,
    min -13 m/s at t = 0-0.05 s"``; empty when nothing is.

    Parameters
    ----------
    values : sequence of array_like
        The series drawn.
    lo, hi : float
        The axis limits.
    unit : str
        The values' unit ("" for none).
    t : array_like, optional
        The times of the samples [s] (the same for every series): the note says when
        the clipped samples are (first to last), or how many there are when they spread
        over more than a fifth of the run.

    Returns
    -------
    str
    """
    below, above = clipped(values, lo, hi)
    parts = ([f"max {above:.2g}"] if above is not None else []) + \
            ([f"min {below:.2g}"] if below is not None else [])
    if not parts:
        return ""
    note = f"clipped: {', '.join(parts)} {unit}".rstrip()
    if t is not None and len(t):
        t = np.asarray(t, float)
        out = np.zeros(len(t), bool)
        for v in values:
            v = np.asarray(v, float)
            out |= (v < lo) | (v > hi)
        first, last = t[out].min(), t[out].max()
        note += f" at t = {first:.3g}-{last:.3g} s" if last - first <= 0.2 * np.ptp(t) \
            else f" ({int(out.sum())} samples)"
    return note


def title(ax, text: str, fontsize: float = 8) -> None:
    """A panel's title at a fixed height (matplotlib would otherwise measure the tick
    labels of every panel to place it: most of a figure's drawing time).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    text : str
    fontsize : float, optional
        [pt]
    """
    ax.set_title(text, fontsize=fontsize, y=1.0, pad=3)


def ticks(ax, x: bool = True) -> None:
    """At least 3 tick labels on a panel's linear y axis (and x axis, ``x``).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    x : bool, optional
        The x axis too.
    """
    from matplotlib.ticker import MaxNLocator

    axes = (ax.yaxis, ax.xaxis) if x else (ax.yaxis,)
    for axis in axes:
        axis.set_major_locator(MaxNLocator(nbins=TICK_BINS, min_n_ticks=3))


#: the digits and the minus sign of an exponent, as superscript characters
_SUPERSCRIPT = str.maketrans("0123456789-", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076"
                                           "\u2077\u2078\u2079\u207b")


def plain_log_label(label: str) -> str:
    """A log axis's tick label of matplotlib (mathtext, ``$\\mathdefault{2\\times10^{-3}}$``)
    as plain text (``2×10⁻³``); any other text unchanged.

    Parameters
    ----------
    label : str

    Returns
    -------
    str
    """
    m = re.fullmatch(r"\$\\mathdefault\{(.*)\}\$", label)
    if m is None or "\\" in m.group(1).replace("\\times", ""):
        return label
    body = m.group(1).replace("\\times", "\u00d7")
    return re.sub(r"\^\{(-?\d+)\}", lambda e: e.group(1).translate(_SUPERSCRIPT), body)


def log_scale(ax, axis: str = "y") -> None:
    """A panel's log axis, its ticks labelled as matplotlib labels them (the same ticks,
    10⁻³ and 2×10⁻³) but in plain text: matplotlib's labels are mathtext, parsed at
    10-15 ms each (the Monte Carlo plot of 16 runs: 2.31 -> 1.94 s of CPU;
    docs/benchmarks.md, issue 17, twelfth sitting).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    axis : {"x", "y"}, optional
    """
    from matplotlib.ticker import LogFormatterSciNotation

    class PlainLogFormatter(LogFormatterSciNotation):
        def __call__(self, x, pos=None):
            return plain_log_label(super().__call__(x, pos))

    (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
    target = ax.xaxis if axis == "x" else ax.yaxis
    # as matplotlib's LogScale sets them (base 10, every sub-decade tick labelled
    # where the formatter's thresholds allow)
    target.set_major_formatter(PlainLogFormatter(10.0))
    target.set_minor_formatter(PlainLogFormatter(10.0, labelOnlyBase=False))


#: the most intervals between the major ticks of a linear axis (each tick is a costly
#: object to draw; 3 to 5 labels per axis)
TICK_BINS = 4

#: an SVG's text stays text (not one path per glyph): smaller, faster, searchable
SVG_RC = {"svg.fonttype": "none"}


def save_figure(fig, folder, name: str, formats=("png", "svg"), metadata=None) -> list[Path]:
    """Save a figure as ``<folder>/<name>.png`` and ``.svg`` (its text as text,
    :data:`SVG_RC`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (its size in inches: the PNG has ``DPI`` pixels per inch).
    folder : str or os.PathLike
        The folder, created if needed.
    name : str
        The files' name without suffix.
    formats : sequence of str, optional
        The suffixes written, in order.
    metadata : dict, optional
        Passed to ``savefig`` (e.g. ``{"Software": ...}``).

    Returns
    -------
    list of pathlib.Path
        The files, in the order of ``formats`` (recorded in the folder's manifest, if it
        has one open: :mod:`orchestrator.results.manifest`).

    Raises
    ------
    OutputError
        A file of that name is there and gyrobot did not write it.
    """
    from matplotlib import rc_context

    from orchestrator.results import manifest

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in formats:
        p = folder / f"{name}.{ext}"
        manifest.check_replaceable(p)  # never over a file gyrobot did not write
        manifest.expect(p)
        with rc_context(SVG_RC):
            fig.savefig(p, dpi=DPI, metadata=metadata)
        manifest.wrote(p)
        paths.append(p)
    return paths


__all__ = ["CLIP_QUANTILE", "CLIP_RATIO", "CLIP_WIDEN", "DPI", "MARGINS", "MAX_POINTS",
           "MIN_REL_SPAN", "SVG_RC", "TICK_BINS", "clip_note", "clipped", "decimate",
           "envelope", "grid_shape", "panel_figure", "pixels", "robust_limits", "save_figure",
           "ticks", "title"]
