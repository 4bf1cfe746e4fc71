"""A long record reduced to what a figure's pixels can show, every extreme kept.

A line of 10^6 samples on an axes 500 pixels wide draws 2000 samples into each pixel column; what
the eye sees of a column is the vertical span the line covers there, from its lowest to its
highest sample, joined to its neighbours. `minmax_indices` keeps, per column, the first and the
last sample and the lowest and the highest (the M4 aggregation: Jugel et al., "M4: a
visualization-oriented time series data aggregation", PVLDB 7(10), 2014), in their original
order: drawn as a line, they cover the same pixels as the full record, each peak included, from
at most four samples a column. Non-finite samples are all kept, so that gaps stay gaps.
"""

from __future__ import annotations

import numpy as np


def minmax_indices(x, y, columns: int) -> np.ndarray:
    """Indices (ascending) of the samples of (x, y) that draw the same line as all of them on
    `columns` pixel columns spanning x's range: per column of equal width in x, the first, the
    last, the lowest and the highest finite sample, and every non-finite one.

    x must be non-decreasing (time, stretch); else, or when there are at most 4 samples a
    column, every index is returned (nothing to gain). columns >= 1.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = y.size
    if x.shape != (n,):
        raise ValueError(f"x has shape {x.shape}, y has {y.shape}: one sample each")
    if columns < 1:
        raise ValueError(f"columns is {columns}; at least 1")
    every = np.arange(n)
    if n <= 4 * columns or not np.all(np.isfinite(x[[0, -1]])) or not np.all(np.diff(x) >= 0):
        return every
    span = x[-1] - x[0]
    if not span > 0:
        return every
    column = np.minimum((columns * (x - x[0]) / span).astype(np.int64), columns - 1)
    starts = np.flatnonzero(np.r_[True, column[1:] != column[:-1]])  # the first sample of each non-empty column
    ends = np.r_[starts[1:], n] - 1
    finite = np.isfinite(y)
    lowest = np.minimum.reduceat(np.where(finite, y, np.inf), starts)
    highest = np.maximum.reduceat(np.where(finite, y, -np.inf), starts)
    count = np.diff(np.r_[starts, n])
    at_low = np.flatnonzero(finite & (y == np.repeat(lowest, count)))
    at_high = np.flatnonzero(finite & (y == np.repeat(highest, count)))
    keep = [starts, ends, np.flatnonzero(~finite)]
    for at in (at_low, at_high):  # the first such sample of each column that has one
        first = np.r_[True, column[at][1:] != column[at][:-1]]
        keep.append(at[first])
    return np.unique(np.concatenate(keep))


def decimated(x, y, columns: int):
    """(x, y) reduced by `minmax_indices` to `columns` pixel columns, as float arrays."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = minmax_indices(x, y, columns)
    return x[keep], y[keep]
