"""orchestrator.results.figure: decimate keeps the extremes (against a brute-force
reference), the grid of panels, a figure saved as PNG and SVG."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from orchestrator.results.figure import MAX_POINTS, decimate, grid_shape, save_figure


# -- decimate ------------------------------------------------------------------------------
def _brute_force(t, y, max_points):
    """Bins of k = ceil(2 n / max_points) consecutive samples; per full bin, the samples
    of its first minimum and first maximum in time order; the incomplete last bin whole."""
    n = len(t)
    k = math.ceil(2 * n / max_points)
    tt, yy = [], []
    full = (n // k) * k
    for start in range(0, full, k):
        seg = list(y[start:start + k])
        i_lo, i_hi = seg.index(min(seg)), seg.index(max(seg))
        for i in sorted((i_lo, i_hi)):
            tt.append(t[start + i])
            yy.append(y[start + i])
    return np.array(tt + list(t[full:])), np.array(yy + list(y[full:]))


@pytest.mark.parametrize(("n", "max_points"), [(1001, 100), (5000, 4000), (12345, 777),
                                               (100001, MAX_POINTS)])
def test_decimate_equals_the_brute_force_reference(n, max_points):
    rng = np.random.default_rng(n)
    t = np.sort(rng.uniform(0.0, 10.0, n))
    y = np.cumsum(rng.normal(size=n))
    y[rng.integers(n)] = 1e3  # a spike
    y[rng.integers(n)] = -1e3
    td, yd = decimate(t, y, max_points)
    tb, yb = _brute_force(t, y, max_points)
    np.testing.assert_array_equal(td, tb)
    np.testing.assert_array_equal(yd, yb)
    assert yd.max() == y.max() == 1e3 and yd.min() == y.min() == -1e3
    assert np.all(np.diff(td) >= 0)
    assert len(td) <= max_points + math.ceil(2 * n / max_points)


def test_decimate_keeps_short_series_and_constant_bins():
    t = np.arange(10.0)
    td, yd = decimate(t, t * 2, 10)
    np.testing.assert_array_equal(td, t)
    np.testing.assert_array_equal(yd, t * 2)
    td, yd = decimate(np.arange(8.0), np.zeros(8), 4)  # k = 4: two bins of equal values
    np.testing.assert_array_equal(td, [0.0, 0.0, 4.0, 4.0])
    np.testing.assert_array_equal(yd, np.zeros(4))


@pytest.mark.parametrize("n", [10, 5000, 100001])
def test_decimation_keeps_every_peak(n):
    t = np.linspace(0.0, 1.0, n)
    y = np.sin(40 * t) + (t > 0.3137) * (t < 0.3138 + 2.0 / n) * 50.0
    td, yd = decimate(t, y, 4000)
    assert len(td) <= max(n, 4002)
    assert yd.max() == y.max() and yd.min() == y.min()
    assert np.all(np.diff(td) >= 0)


@pytest.mark.parametrize(("n", "ncols", "expected"), [
    (1, 3, (1, 1)), (2, 3, (1, 2)), (3, 3, (1, 3)), (4, 3, (2, 3)), (7, 3, (3, 3)),
    (5, 2, (3, 2)), (4, 0, (4, 1)),
])
def test_grid_shape(n, ncols, expected):
    assert grid_shape(n, ncols) == expected


def test_save_figure_writes_png_then_svg(tmp_path):
    fig = Figure(figsize=(2.0, 1.0))
    fig.add_subplot(1, 1, 1).plot([0, 1], [1, 0])
    paths = save_figure(fig, tmp_path / "new", "f")
    assert paths == [tmp_path / "new" / "f.png", tmp_path / "new" / "f.svg"]
    data = paths[0].read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert int.from_bytes(data[16:20], "big") == 220  # 2 in at 110 dpi
    assert "<svg" in paths[1].read_text()


# -- log axes: matplotlib's tick labels as plain text ---------------------------------------
_DIGITS = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")


def _value(label: str) -> float:
    """The number a plain log label reads as: ``2×10⁻³`` -> 2e-3, ``10⁴`` -> 1e4."""
    coeff, _, power = label.rpartition("10")
    return float(coeff.rstrip("×") or 1) * 10.0 ** int(power.translate(_DIGITS))


@pytest.mark.parametrize(("lo", "hi"), [(1e-4, 1e10), (2e-3, 8e-3), (0.5, 40.0), (3.0, 7.0)])
def test_log_scale_labels_the_ticks_matplotlib_labels_with_their_values(lo, hi):
    """The same ticks labelled as by matplotlib's own log formatter (decades only over a
    wide range, sub-decades over a narrow one), each label reading as its tick's value;
    no label left as mathtext."""
    import warnings

    from orchestrator.results.figure import log_scale

    def labels(fig, plain):
        ax = fig.subplots()
        ax.plot([lo, hi], [lo, hi])
        if plain:
            log_scale(ax)
        else:
            ax.set_yscale("log")
        ax.set_ylim(lo, hi)
        fig.draw_without_rendering()
        return [(t.get_loc(), t.label1.get_text()) for t in
                ax.yaxis.get_major_ticks() + ax.yaxis.get_minor_ticks()
                if lo <= t.get_loc() <= hi]

    ref = labels(Figure(), plain=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a glyph missing from the font warns
        ours = labels(Figure(), plain=True)
    assert [loc for loc, _ in ours] == [loc for loc, _ in ref]
    assert [bool(s) for _, s in ours] == [bool(s) for _, s in ref]
    assert sum(bool(s) for _, s in ours) >= 2
    for loc, text in ours:
        if text:
            assert "$" not in text and "\\" not in text
            assert _value(text) == pytest.approx(loc, rel=1e-12), text


def test_plain_log_label_leaves_other_text_alone():
    from orchestrator.results.figure import plain_log_label

    assert plain_log_label(r"$\mathdefault{10^{-3}}$") == "10⁻³"
    assert plain_log_label(r"$\mathdefault{2\times10^{12}}$") == "2×10¹²"
    assert plain_log_label(r"$\mathdefault{0.5}$") == "0.5"
    for other in ("", "10", r"$\alpha$", r"$\mathdefault{\frac{1}{2}}$"):
        assert plain_log_label(other) == other
