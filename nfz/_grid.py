"""A uniform grid of axis-aligned boxes for vectorised box-overlap candidate queries (private).

:class:`nfz._rings.Rings` asks it which zone rings a batch of segments may come near: each ring's box
(its bounding circle's, padded) is registered in the cells it covers, and a query box collects the rings
of the cells it covers.  Everything is numpy; no Python loop runs per box or per query.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BoxGrid"]

#: A query box covering more cells than this is answered with every item (cheaper than the expansion).
_MAX_QUERY_CELLS = 4096


def _runs(counts: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """For consecutive runs of ``counts[t]`` elements: each element's run and its offset in the run."""
    run = np.repeat(np.arange(len(counts)), counts)
    first = np.cumsum(counts) - counts
    return run, np.arange(len(run)) - first[run]


class BoxGrid:
    """Items' boxes ``lo[i] .. hi[i]`` bucketed in a uniform grid over their union.

    Parameters
    ----------
    lo, hi : (r, 2) float64 ndarray
        Lower and upper corners of the items' boxes (finite, ``lo <= hi``).

    Notes
    -----
    The cell side is chosen so that there are about four cells per item, and never smaller than the
    median box side; the answer of :meth:`pairs` does not depend on it (only its cost does).

    Time complexity: building O(r + c) for the c (cell, item) incidences; a query O(q + k) for the q cells the
    query boxes cover and the k incidences met.
    """

    def __init__(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> None:
        self.n_items = len(lo)
        self.lo, self.hi = lo, hi
        self.lo_x, self.lo_y, self.hi_x, self.hi_y = (np.ascontiguousarray(a) for a in (*lo.T, *hi.T))
        if not self.n_items:
            self.origin, self.cell, self.shape = np.zeros(2), 1.0, (1, 1)
            self.start = np.zeros(2, np.intp)
            self.items = np.empty(0, np.intp)
            self.cell_x = self.cell_y = np.empty(0, np.intp)
            return
        origin, top = lo.min(axis=0), hi.max(axis=0)
        span = np.maximum(top - origin, 0.0)
        side = float(np.median(np.max(hi - lo, axis=1)))
        area = float(max(span[0], side) * max(span[1], side))
        cell = max(side, np.sqrt(area / (4.0 * self.n_items)))
        if not np.isfinite(cell) or cell <= 0:
            cell = float(max(span.max(), 1.0))
        shape = tuple(int(s) for s in np.minimum(np.floor(span / cell) + 1, 1 << 12).astype(np.int64))
        cell = max(cell, float(np.max(span / np.array(shape))) * (1 + 1e-12))
        self.origin, self.cell, self.shape = origin, cell, shape
        i0, i1 = self._cells(lo), self._cells(hi)
        # Each item's lower corner cell, column by column (for :meth:`pairs`).
        self.cell_x, self.cell_y = (np.ascontiguousarray(a) for a in i0.T)
        counts = np.prod(i1 - i0 + 1, axis=1)
        item, off = _runs(counts)
        width = (i1 - i0 + 1)[item, 0]
        cx = i0[item, 0] + off % width
        cy = i0[item, 1] + off // width
        flat = cx * shape[1] + cy
        order = np.argsort(flat, kind="stable")
        self.items = item[order]
        self.start = np.searchsorted(flat[order], np.arange(shape[0] * shape[1] + 1))

    def _cells(self, xy: NDArray[np.float64]) -> NDArray[np.intp]:
        """Cell indices (clamped to the grid) of points; NaN lands in cell 0."""
        with np.errstate(invalid="ignore"):
            c = np.floor((xy - self.origin) / self.cell)
        c = np.nan_to_num(c, nan=0.0, posinf=1 << 30, neginf=-1)
        return np.clip(c, 0, np.array(self.shape) - 1).astype(np.intp)

    def incidences(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
        """(m,) float: about how many (cell, item) incidences each query box ``lo[k] .. hi[k]`` meets
        (its cells times the mean items per cell): the cost of :meth:`pairs` for it."""
        i0, i1 = self._cells(lo), self._cells(hi)
        per_cell = len(self.items) / (self.shape[0] * self.shape[1])
        return np.prod(i1 - i0 + 1, axis=1) * per_cell

    def along(
        self, a: NDArray[np.float64], b: NDArray[np.float64], pad: NDArray[np.float64]
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """``(query, item)`` pairs for segments ``a[k] b[k]`` ((m, 2) each) grown by ``pad[k]`` in every
        direction: a superset of the items whose boxes meet a grown segment, found in the cells it
        passes through (not every cell of its box), so a long diagonal segment meets only the items
        near it.  A pair may repeat (once per cell it shares).

        Returns
        -------
        query, item : (p,) int ndarray

        Time complexity: O(m + c + k) for the c cells the grown segments pass through and the k
        (cell, item) incidences there.
        """
        m = len(a)
        if not (m and self.n_items):
            return np.empty(0, np.intp), np.empty(0, np.intp)
        nx, ny = self.shape
        # In cell units; the extra millionth of a cell covers the rounding of everything below.
        u, w = (a - self.origin) / self.cell, (b - self.origin) / self.cell
        grow = pad / self.cell + 1e-6
        x0, x1 = np.minimum(u[:, 0], w[:, 0]) - grow, np.maximum(u[:, 0], w[:, 0]) + grow
        with np.errstate(invalid="ignore"):
            miss = (x1 < 0) | (x0 >= nx) | ~np.isfinite(x0 + x1)
        c0 = np.clip(np.floor(np.where(miss, 0, x0)), 0, nx - 1).astype(np.intp)
        c1 = np.clip(np.floor(np.where(miss, 0, x1)), 0, nx - 1).astype(np.intp)
        q, off = _runs(np.where(miss, 0, c1 - c0 + 1))
        col = c0[q] + off
        # The part of each segment within the column widened by the growth: its y extent, grown.
        ux, uy, d = u[q, 0], u[q, 1], (w - u)[q]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = np.clip((col - grow[q] - ux) / d[:, 0], 0.0, 1.0)
            tb = np.clip((col + 1 + grow[q] - ux) / d[:, 0], 0.0, 1.0)
        flat_x = d[:, 0] == 0
        ta, tb = np.where(flat_x, 0.0, ta), np.where(flat_x, 1.0, tb)
        ya, yb = uy + ta * d[:, 1], uy + tb * d[:, 1]
        y0, y1 = np.minimum(ya, yb) - grow[q], np.maximum(ya, yb) + grow[q]
        inside = (y1 >= 0) & (y0 < ny)
        q, col, y0, y1 = q[inside], col[inside], y0[inside], y1[inside]
        r0 = np.clip(np.floor(y0), 0, ny - 1).astype(np.intp)
        r1 = np.clip(np.floor(y1), 0, ny - 1).astype(np.intp)
        run, k = _runs(r1 - r0 + 1)
        flat = col[run] * ny + r0[run] + k
        n_in = self.start[flat + 1] - self.start[flat]
        run2, k2 = _runs(n_in)
        return q[run][run2], self.items[self.start[flat][run2] + k2]

    def along_incidences(
        self, a: NDArray[np.float64], b: NDArray[np.float64], pad: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """(m,) float: about how many (cell, item) incidences :meth:`along` meets for each segment (the
        cells it passes through times the mean items per cell): its cost."""
        if not self.n_items:
            return np.zeros(len(a))
        per_cell = len(self.items) / (self.shape[0] * self.shape[1])
        span = np.abs(b - a).sum(axis=1) + 4 * pad
        return (np.minimum(span / self.cell, self.shape[0] + self.shape[1]) + 3) * 3 * per_cell

    def pairs(
        self, lo: NDArray[np.float64], hi: NDArray[np.float64]
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """``(query, item)`` pairs, each once, for query boxes ``lo[k] .. hi[k]`` ((m, 2) each): the pairs
        whose closed boxes intersect, and for a query box covering more than ``_MAX_QUERY_CELLS`` cells
        every item.

        Returns
        -------
        query, item : (p,) int ndarray
        """
        m, r = len(lo), self.n_items
        if not (m and r):
            return np.empty(0, np.intp), np.empty(0, np.intp)
        top = self.origin + self.cell * np.array(self.shape)
        with np.errstate(invalid="ignore"):
            miss = np.any((hi < self.origin) | (lo > top), axis=1)
        i0, i1 = self._cells(lo), self._cells(hi)
        counts = np.where(miss, 0, np.prod(i1 - i0 + 1, axis=1))
        big = counts > _MAX_QUERY_CELLS
        counts[big] = 0
        q, off = _runs(counts)
        width = (i1 - i0 + 1)[q, 0]
        flat = (i0[q, 0] + off % width) * self.shape[1] + i0[q, 1] + off // width
        n_in = self.start[flat + 1] - self.start[flat]
        run, k = _runs(n_in)
        query, cell = q[run], flat[run]
        item = self.items[self.start[flat][run] + k]
        # The pairs whose closed boxes intersect, each once: in the cell holding the lower corner of the
        # boxes' intersection.  That cell is the larger of the two boxes' lower corner cells, axis by
        # axis, since the cell of a coordinate is a monotone function of it.
        qlo_x, qlo_y, qhi_x, qhi_y = (
            np.ascontiguousarray(a) for a in (lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
        )
        meet = (qlo_x[query] <= self.hi_x[item]) & (self.lo_x[item] <= qhi_x[query])
        meet &= (qlo_y[query] <= self.hi_y[item]) & (self.lo_y[item] <= qhi_y[query])
        query, item, cell = query[meet], item[meet], cell[meet]
        q0x, q0y = np.ascontiguousarray(i0[:, 0]), np.ascontiguousarray(i0[:, 1])
        corner = np.maximum(q0x[query], self.cell_x[item]) * self.shape[1]
        corner += np.maximum(q0y[query], self.cell_y[item])
        mine = corner == cell
        query, item = query[mine], item[mine]
        wide = np.flatnonzero(big)
        if wide.size:
            query = np.concatenate((query, np.repeat(wide, r)))
            item = np.concatenate((item, np.tile(np.arange(r), wide.size)))
        return query, item
