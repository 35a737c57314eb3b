"""Figure helpers shared by the plots (:mod:`orchestrator.results.plots`): min/max
decimation of long lines, the grid of panels, and saving a figure as PNG and SVG."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: points per drawn line at most (min/max envelope decimation)
MAX_POINTS = 4000

#: resolution of the PNG files [dots per inch]
DPI = 110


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


def save_figure(fig, folder, name: str) -> list[Path]:
    """Save a figure as ``<folder>/<name>.png`` and ``.svg``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (its size in inches: the PNG has ``DPI`` pixels per inch).
    folder : str or os.PathLike
        The folder, created if needed.
    name : str
        The files' name without suffix.

    Returns
    -------
    list of pathlib.Path
        The PNG and the SVG, in that order.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in ("png", "svg"):
        p = folder / f"{name}.{ext}"
        fig.savefig(p, dpi=DPI)
        paths.append(p)
    return paths


__all__ = ["DPI", "MAX_POINTS", "decimate", "grid_shape", "save_figure"]
