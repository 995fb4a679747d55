"""Private bitangent lists of :class:`nfz.OnDemandGraph`'s engine (:mod:`nfz._lazy`): for a node ``u``,
every node ``v`` such that the line ``uv`` is tangent at both ends (the exact orientation test of
:class:`nfz.VisibilityGraph`).  They do not depend on a query, so each node's list is built once, the
first time a search closes the node far from its goal, and kept.

A line through a node is tangent there when its direction, taken modulo pi, lies in a closed arc of
directions (centred on the perpendicular of the node's interior bisector, of half-width
``(pi - angle) / 2``); a bitangent's direction lies in both ends' arcs, and its offset in both ends'
ranges of tangent-line offsets over any bin of directions.  So the nodes' tangent lines, binned by
direction and sorted by offset, give by binary searches a superset of a node's bitangents (float bounds
padded far above their rounding error), which the exact test then decides.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._rings import _orient
from ._tangency import Nodes

__all__ = ["Bitangents", "arc_half_widths", "list_size", "tangent_pairs"]

#: Slack (radians) of the float direction tests: far above their rounding error (about 1e-9 rad for the
#: directions between points at least ``_NEAR`` of the map's extent apart).
_ANGLE_SLACK = 1e-7
#: Relative distance (to the map's extent) below which a direction is not trusted to the slack: such
#: node pairs, and nodes with so short a ring edge, are not filtered by direction.
_NEAR = 1e-6
#: Nodes whose arc of tangent directions is wider than this (sharp corners, non-simple nodes) are kept
#: apart: they would widen every other node's search range.
_WIDE = 0.5 * np.pi
#: Direction bins of the narrow nodes' tangent lines (see :meth:`Bitangents._line_bins`).
_BINS = 256

_HALF_PI = 0.5 * np.pi


def arc_half_widths(nodes: Nodes) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Each node's arc of tangent line directions (modulo pi), in floats: half-width ``(pi - angle) / 2``
    and centre (the perpendicular of the interior bisector), and its shorter ring edge's length."""
    xy = nodes.nodes
    e1, e2 = nodes.prev - xy, nodes.next - xy
    l1, l2 = np.hypot(e1[:, 0], e1[:, 1]), np.hypot(e2[:, 0], e2[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = e1 / l1[:, None], e2 / l2[:, None]
    cross, dot = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1)
    # The tangent lines are those not separating the two ring neighbours: a closed arc about the
    # perpendicular of the interior bisector (the direction of a - b), half-width (pi - angle) / 2.
    half = 0.5 * (np.pi - np.arctan2(np.abs(cross), dot))
    centre = np.mod(np.arctan2(a[:, 1] - b[:, 1], a[:, 0] - b[:, 0]), np.pi)
    return half, centre, np.minimum(l1, l2)


def list_size(nodes: Nodes) -> float:
    """About how many bitangents a node has: ``n p^2`` for the nodes' mean share ``p`` of the directions
    their arcs cover (a non-simple node counts as covering all).  Measured: 16-26 on the UK file with its
    margin (31,751 nodes), 270-280 at K = 320 and 870-990 at K = 1,000 on the sharp random maps.

    Time complexity: O(n)."""
    n = len(nodes.nodes)
    if not n:
        return 0.0
    half = arc_half_widths(nodes)[0]
    share = np.where(nodes.simple & np.isfinite(half), np.minimum(2 * half / np.pi, 1.0), 1.0)
    return float(n * share.mean() ** 2)


def tangent_pairs(nodes: Nodes, u: NDArray[np.intp], v: NDArray[np.intp]) -> NDArray[np.bool_]:
    """For node pairs ``(u[k], v[k])``: whether the line is tangent at both ends, exactly (the four
    orientations of :meth:`nfz._tangency.Nodes.tangent_at` at each end in one call)."""
    m = len(u)
    xy, pv, nv = nodes.nodes, nodes.prev, nodes.next
    a = np.concatenate((xy[u], xy[u], xy[v], xy[v]))
    b = np.concatenate((xy[v], xy[v], xy[u], xy[u]))
    c = np.concatenate((pv[v], nv[v], pv[u], nv[u]))
    o = _orient(a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1]).astype(np.int16)
    at_v = (o[:m] * o[m : 2 * m] >= 0) | ~nodes.simple[v]
    at_u = (o[2 * m : 3 * m] * o[3 * m :] >= 0) | ~nodes.simple[u]
    return at_v & at_u


class Bitangents:
    """The nodes' arcs of tangent directions, their tangent lines binned for range queries, and the
    bitangent lists built so far.

    Parameters
    ----------
    nodes : Nodes

    Attributes
    ----------
    centre, half : (n,) float64 ndarray
        Each node's arc of tangent line directions (modulo pi): centre and half-width, in floats.
    wide : (n,) bool ndarray
        Nodes not filtered by their arc: non-simple (any direction may be tangent), an arc wider than
        ``_WIDE``, or a ring edge shorter than ``_NEAR`` of the extent.
    lists : dict of int to ((k,) int ndarray, (k,) float64 ndarray)
        Per node built so far, its bitangents (sorted) and their lengths.

    Time complexity: O(n log n) to build; :meth:`build` for nodes ``us`` O(b log b) for the b candidates
    their line bins give (each tested exactly), plus O(r) per wide node for the r narrow nodes in its
    range of arc centres, plus O(w) per node for the w wide nodes.
    """

    def __init__(self, nodes: Nodes) -> None:
        self.nodes = nodes
        xy = nodes.nodes
        n = len(xy)
        self.lists: dict[int, tuple[NDArray[np.intp], NDArray[np.float64]]] = {}
        if not n:
            self.centre = self.half = np.empty(0)
            self.wide = np.empty(0, bool)
            self.narrow, self.narrow_centre = np.empty(0, np.intp), np.empty(0)
            self.wide_idx = np.empty(0, np.intp)
            self.axis = self.sorted_xy = self.sorted_axis = np.empty((0, 2))
            self.sine = self.sorted_sine = np.empty(0)
            self.reach, self.near = 0.0, 0.0
            return
        self.near = _NEAR * float(max(np.abs(a).max() for a in (xy, nodes.prev, nodes.next)))
        self.half, self.centre, edge = arc_half_widths(nodes)
        self.wide = ~nodes.simple | ~(edge >= self.near) | ~(self.half <= _WIDE)
        narrow = np.flatnonzero(~self.wide)
        order = np.argsort(self.centre[narrow], kind="stable")
        self.narrow, self.narrow_centre = narrow[order], self.centre[narrow[order]]
        self.wide_idx = np.flatnonzero(self.wide)
        # Each arc's axis and the sine of its half-width with the slack (narrow arcs: below pi / 2), and
        # the narrow nodes' coordinates, axes and sines in the order of their centres.
        self.axis = np.column_stack((np.cos(self.centre), np.sin(self.centre)))
        self.sine = np.sin(np.minimum(self.half + _ANGLE_SLACK, _HALF_PI))
        self.sorted_xy, self.sorted_axis = xy[self.narrow], self.axis[self.narrow]
        self.sorted_sine = self.sine[self.narrow]
        # How far apart two narrow nodes' arc centres can be when their arcs meet.
        self.reach = float(self.half[narrow].max()) + 2 * _ANGLE_SLACK if narrow.size else 0.0
        self._line_bins(xy)

    def _line_bins(self, xy: NDArray[np.float64]) -> None:
        """The tangent lines of the narrow nodes, binned by direction: a line at direction ``phi``
        through point ``x`` has offset ``rho = (-sin phi, cos phi) . x`` (relative to the nodes' centre),
        and over a bin of directions of width ``beta`` a node's offsets stay within ``|x| beta / 2`` of
        the bin's middle one.  A bitangent's direction lies in a bin that both ends' arcs meet, and its
        offset in both ends' intervals there; so the entries (node, bin) sorted by bin, then by the
        interval's low end, give each node's candidates by binary searches.

        Attributes set: ``rel`` ((n, 2) coordinates relative to the centre), ``radius`` (their norms),
        ``bin_normal`` ((B, 2)), ``entry_node``, ``entry_hi`` and ``entry_key`` (sorted: ``bin * span +
        lo + shift``), ``bin_width`` ((B,) the widest interval of each bin), ``span``, ``shift``, ``pad``.
        """
        bins = _BINS
        beta = np.pi / bins
        centre = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
        self.rel = xy - centre
        self.radius = np.hypot(self.rel[:, 0], self.rel[:, 1])
        mid = (np.arange(bins) + 0.5) * beta
        self.bin_normal = np.column_stack((-np.sin(mid), np.cos(mid)))
        # Rounding of the relative coordinates and of the offsets: far below this pad.
        self.pad = 1e-9 * (float(np.abs(xy).max()) + float(np.abs(centre).max()) + float(self.radius.max()))
        own, b = self._arc_bins(self.narrow)
        lo, hi = self._intervals(own, b)
        self.shift = float(self.radius.max()) + 4 * self.pad + 1.0
        self.span = 2 * self.shift + 1.0
        key = b * self.span + (lo + self.shift)
        order = np.argsort(key, kind="stable")
        self.entry_key, self.entry_node, self.entry_hi = key[order], own[order], hi[order]
        width = np.zeros(bins)
        np.maximum.at(width, b, hi - lo)
        self.bin_width = width

    def _arc_bins(self, us: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(node, bin) for every direction bin that each node's arc (with the slack) meets."""
        beta = np.pi / _BINS
        first = np.floor((self.centre[us] - self.half[us] - _ANGLE_SLACK) / beta).astype(np.intp)
        last = np.floor((self.centre[us] + self.half[us] + _ANGLE_SLACK) / beta).astype(np.intp)
        count = np.minimum(last - first + 1, _BINS)
        step = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
        return np.repeat(us, count), np.mod(np.repeat(first, count) + step, _BINS)

    def _intervals(
        self, nodes: NDArray[np.intp], b: NDArray[np.intp]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each node's interval of tangent-line offsets over bin ``b``, padded."""
        nrm = self.bin_normal[b]
        rho = nrm[:, 0] * self.rel[nodes, 0] + nrm[:, 1] * self.rel[nodes, 1]
        half = self.radius[nodes] * (0.5 * np.pi / _BINS) + self.pad
        return rho - half, rho + half

    def _binned(self, us: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """For narrow nodes ``us``: node pairs ``(u, v)`` holding every narrow ``v`` whose tangent lines
        may share one with ``u``'s (see :meth:`_line_bins`); a superset, with repeats."""
        u, b = self._arc_bins(us)
        lo, hi = self._intervals(u, b)
        base = b * self.span + self.shift
        # Entries whose low end lies in [lo - 2 * widest - pad, hi]: every interval meeting [lo, hi]
        # (the keys grow with the low end, and float rounding is monotone).
        i0 = np.searchsorted(self.entry_key, base + (lo - 2 * self.bin_width[b] - self.pad))
        i1 = np.searchsorted(self.entry_key, base + hi, "right")
        count = np.maximum(i1 - i0, 0)
        e = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count - i0, count)
        who = np.repeat(np.arange(len(u)), count)
        meets = self.entry_hi[e] >= lo[who]
        return u[who[meets]], self.entry_node[e[meets]]

    def __getstate__(self) -> dict[str, object]:
        state = dict(self.__dict__)
        state["lists"] = {}  # rebuilt on demand, like the visibility cache
        return state

    def _centre_runs(
        self, us: NDArray[np.intp]
    ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
        """For nodes ``us``: the runs of :attr:`narrow` whose arc centre lies within ``reach + half[u]``
        of ``u``'s (modulo pi; all of them for a wide ``u``), as (owner position in ``us``, first,
        length), at most two runs per node."""
        m, cs = len(self.narrow), self.narrow_centre
        r = self.reach + self.half[us] + _ANGLE_SLACK
        lo, hi = self.centre[us] - r, self.centre[us] + r
        every = self.wide[us] | (2 * r >= np.pi)
        wrap_lo, wrap_hi = (lo < 0) & ~every, (hi >= np.pi) & ~every
        a1 = np.searchsorted(cs, np.where(wrap_lo, 0.0, lo))
        b1 = np.searchsorted(cs, np.where(wrap_hi, np.pi, hi), "right")
        a1[wrap_lo | every], b1[wrap_hi | every] = 0, m
        # The wrapped-around part: [lo + pi, pi) or [0, hi - pi].
        a2 = np.where(wrap_lo, np.searchsorted(cs, lo + np.pi), 0)
        b2 = np.where(wrap_lo, m, np.where(wrap_hi, np.searchsorted(cs, hi - np.pi, "right"), 0))
        k = np.arange(len(us))
        return np.concatenate((k, k)), np.concatenate((a1, a2)), np.concatenate((b1 - a1, b2 - a2))

    def build(self, us: list[int]) -> None:
        """Build the bitangent lists of nodes ``us`` not built yet, all in one vectorised pass.

        The candidates of a narrow node are the narrow nodes found by its line bins
        (:meth:`_binned`); those of a wide node, the narrow nodes of its range of arc centres kept by a
        float test of the direction against their arcs (the sine of its angle to an arc's axis, with
        the slack; pairs closer than ``near`` are kept); and every node's, the wide nodes kept by the
        float test against its own arc.  The exact tangency test decides them.
        """
        us_new = np.array(sorted(u for u in set(us) if u not in self.lists), np.intp)
        if not us_new.size:
            return
        xy, n = self.nodes.nodes, len(self.nodes.nodes)
        wide_u = self.wide[us_new]
        pairs_u, pairs_v = [], []
        if self.narrow.size and (~wide_u).any():
            u, v = self._binned(us_new[~wide_u])
            pairs_u.append(u)
            pairs_v.append(v)
        if wide_u.any():
            wu = us_new[wide_u]
            owner, first, count = self._centre_runs(wu)
            count = np.maximum(count, 0)
            pos = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count - first, count)
            u = np.repeat(wu[owner], count)
            pts = self.sorted_xy[pos]
            dx, dy = pts[:, 0] - xy[u, 0], pts[:, 1] - xy[u, 1]
            dist = np.hypot(dx, dy)
            axv = self.sorted_axis[pos]
            ok = (np.abs(axv[:, 0] * dy - axv[:, 1] * dx) <= self.sorted_sine[pos] * dist) | (
                dist < self.near
            )
            pairs_u.append(u[ok])
            pairs_v.append(self.narrow[pos[ok]])
        # Wide candidates: u's arc only.
        nw = len(self.wide_idx)
        uw = np.repeat(us_new, nw)
        v_w = np.tile(self.wide_idx, len(us_new))
        dx, dy = xy[v_w, 0] - xy[uw, 0], xy[v_w, 1] - xy[uw, 1]
        dist = np.hypot(dx, dy)
        ok = (np.abs(self.axis[uw, 0] * dy - self.axis[uw, 1] * dx) <= self.sine[uw] * dist) | self.wide[uw]
        ok |= dist < self.near
        pairs_u.append(uw[ok])
        pairs_v.append(v_w[ok])
        key = np.unique(np.concatenate(pairs_u) * n + np.concatenate(pairs_v))
        u, v = key // n, key % n
        keep = v != u
        u, v = u[keep], v[keep]
        exact = tangent_pairs(self.nodes, u, v)
        u, v = u[exact], v[exact]  # sorted by (u, v)
        d = np.hypot(xy[v, 0] - xy[u, 0], xy[v, 1] - xy[u, 1])
        cut = np.searchsorted(u, np.append(us_new, n))
        for j, w in enumerate(us_new.tolist()):
            sl = slice(cut[j], cut[j + 1])
            self.lists[w] = (v[sl], d[sl])

    def of(self, u: int) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Node ``u``'s bitangents (the nodes ``v != u`` such that the line ``uv`` is tangent at both
        ends, exactly), sorted, and their lengths; built on the first call (:meth:`build`) and kept."""
        got = self.lists.get(u)
        if got is None:
            self.build([u])
            got = self.lists[u]
        return got
