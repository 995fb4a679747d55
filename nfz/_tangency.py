"""Private node table of :class:`nfz.VisibilityGraph`: the ring vertices a shortest route can bend at
and the exact, vectorised tangency test at them.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import shapely
from numpy.typing import NDArray

from ._filter import sure_signs
from ._rings import _CHUNK, Rings, _orient


class Nodes:
    """The graph's nodes: convex vertices of the zones and reflex vertices of the boundary, dropping
    any inside another zone or outside the boundary, with each node's ring neighbours.

    Parameters
    ----------
    rings : Rings
        The map's ring tables.

    Attributes
    ----------
    nodes : (n, 2) float64 ndarray
    simple : (n,) bool ndarray
        Whether each node is the vertex of exactly one ring and off every other boundary, so that its
        two ring neighbours ``prev`` and ``next`` ((n, 2) each) decide tangency and its own wedge.
    owner : (n,) int ndarray
        The ring of a simple node, ``-1`` for the others (whose indices ``not_simple`` lists).
    """

    def __init__(self, rings: Rings) -> None:
        """Nodes, and for each whether it is *simple*: the vertex of exactly one ring and off every other
        boundary, so that its two ring neighbours decide both tangency and its own wedge."""
        v, nr = rings.verts, rings.n_rings
        if not len(v):
            self.nodes = np.empty((0, 2))
            self.simple = np.empty(0, bool)
            self.prev = self.next = np.empty((0, 2))
            self.owner = self.not_simple = np.empty(0, np.intp)
            return
        rid = rings.vring
        elig = np.where(rid < nr, rings.turn == 1, rings.turn == -1)
        uniq, inverse, counts = np.unique(v, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        keep_u = np.zeros(len(uniq), bool)
        keep_u[inverse[elig]] = True
        first = np.full(len(uniq), -1)
        first[inverse[::-1]] = np.arange(len(v))[::-1]
        ids = np.flatnonzero(keep_u)
        occ = first[ids]
        nodes, simple = uniq[ids], counts[ids] == 1
        owner = rid[occ]
        keep = np.ones(len(ids), bool)
        # Locate each node against the zones' rings (envelope candidates, then exact, vectorised).
        if nr:
            ni, ri = rings.ring_tree.query(shapely.points(nodes))
            need = ~((ri == owner[ni]) & simple[ni])
            ni, ri = ni[need], ri[need]
            loc = rings.locate(ni, ri, points=nodes)
            keep[ni[loc > 0]] = False
            simple[ni[(loc == 0) & (ri != owner[ni])]] = False
        if rings.boundary is not None:
            nb = len(rings.boundary.rings)
            cand = np.flatnonzero((owner < nr) & keep)
            pi, bi = np.repeat(cand, nb), np.tile(np.arange(nr, nr + nb), len(cand))
            loc = rings.locate(pi, bi, points=nodes).reshape(len(cand), nb)
            # Rings of a zone do not nest: a point is inside the boundary when inside one of its rings.
            keep[cand[np.all(loc < 0, axis=1)]] = False
            simple[cand[np.any(loc == 0, axis=1) & ~np.any(loc > 0, axis=1)]] = False
        self.nodes = nodes[keep]
        self.simple = simple[keep]
        self.prev = v[rings.vprev[occ]][keep]
        self.next = v[rings.vnext[occ]][keep]
        self.owner = np.where(self.simple, owner[keep], -1)
        self.not_simple = np.flatnonzero(~self.simple)

    def tangent_at(self, src: NDArray, dst: NDArray) -> NDArray[np.bool_]:
        """For segments ``src[k] -> nodes[dst[k]]``: whether the line is tangent at the node (its two ring
        neighbours on one closed side), or the node is not simple (then nothing is pruned)."""
        v, pv, nx_ = self.nodes[dst], self.prev[dst], self.next[dst]
        s1 = _orient(src[:, 0], src[:, 1], v[:, 0], v[:, 1], pv[:, 0], pv[:, 1])
        s2 = _orient(src[:, 0], src[:, 1], v[:, 0], v[:, 1], nx_[:, 0], nx_[:, 1])
        return (s1.astype(np.int16) * s2 >= 0) | ~self.simple[dst]

    def tangent_rows(self, src: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(m, n) bool: ``[i, j]`` whether the line from ``src[i]`` is tangent at node ``j`` (as
        :meth:`tangent_at`; true where ``src[i]`` is the node), by orientations ``orient(v_j, w_j,
        src_i)`` for the node's ring neighbours ``w_j`` (the same signs as ``orient(src_i, v_j, w_j)``)
        behind Shewchuk's filter, with the exact :meth:`tangent_at` for the undecided entries."""
        n = len(self.nodes)
        vx, vy, e1x, e1y, e2x, e2y = self.tangent_data
        out = np.empty((len(src), n), bool)
        rows = max(1, _CHUNK // max(n, 1))
        with np.errstate(over="ignore", invalid="ignore", under="ignore"):
            for s in range(0, len(src), rows):
                block_src = src[s : s + rows]
                dx = block_src[:, 0, None] - vx
                dy = block_src[:, 1, None] - vy
                det1, sure1 = sure_signs(e1x * dy, e1y * dx)
                det2, sure2 = sure_signs(e2x * dy, e2y * dx)
                block = out[s : s + rows]
                np.equal(det1 > 0, det2 > 0, out=block)
                flat = np.flatnonzero(~(sure1 & sure2))
                if flat.size:
                    ii, jj = np.divmod(flat, n)
                    same = (dx.ravel()[flat] == 0) & (dy.ravel()[flat] == 0)
                    block[ii[same], jj[same]] = True
                    ii, jj = ii[~same], jj[~same]
                    block[ii, jj] = self.tangent_at(block_src[ii], jj)
        out[:, self.not_simple] = True
        return out

    @cached_property
    def tangent_data(self) -> tuple[NDArray[np.float64], ...]:
        """Contiguous node coordinates and the differences to their ring neighbours (the very
        differences the filter's formula rounds)."""
        v = self.nodes
        e1, e2 = self.prev - v, self.next - v
        return tuple(
            np.ascontiguousarray(a) for a in (v[:, 0], v[:, 1], e1[:, 0], e1[:, 1], e2[:, 0], e2[:, 1])
        )
