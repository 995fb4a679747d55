"""Convex pieces of no-fly zones for :class:`~flocking.SafetyFilter`'s zone barrier with a jerk bound.

A point keeps at least the margin from a zone if it keeps it from every convex piece of a decomposition
of the zone (the distance to a union is the smallest distance to its pieces), and it keeps it from a
convex piece ``P`` if, for some unit direction ``m``, ``m . q - max_{x in P} m . x >= margin`` (a
supporting line of ``P`` separates it): along a fixed ``m`` that gap is linear in ``q``, so the braking
barrier of :mod:`flocking._braking` applies to it exactly. Convex rings are kept whole; the others are
cut into the triangles of their constrained Delaunay triangulation
(:func:`shapely.constrained_delaunay_triangles`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

__all__: list[str] = []  # private: used by flocking.safety


def _convex(ring: FloatArray) -> bool:
    """Whether a counter-clockwise ring (no repeated closing vertex) is convex (exact for integer-like
    coordinates; collinear vertices allowed)."""
    d = np.roll(ring, -1, axis=0) - ring
    cross = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    return bool((cross >= 0.0).all())


class ZonePieces:
    """The convex pieces of rings, with their vertices and a :class:`nfz.ZoneSet` of their edges.

    Parameters
    ----------
    rings : sequence of (m_k, 2) ndarray
        Counter-clockwise shells without repeated closing vertex.

    Attributes
    ----------
    vertices : (p, k, 2) ndarray
        The vertices of each piece, padded by repeating its first one.
    zoneset : nfz.ZoneSet
        The pieces as rings, for :meth:`nfz.ZoneSet.edges_near`.
    edge_piece : (e,) int ndarray
        The piece of each of the zone set's edges.
    """

    def __init__(self, rings: Sequence[FloatArray], /) -> None:
        import shapely  # lazy, as in flocking.obstacles

        from nfz.zoneset import ZoneSet

        pieces: list[FloatArray] = []
        for ring in rings:
            if _convex(ring):
                pieces.append(np.asarray(ring, dtype=np.float64))
                continue
            triangles = shapely.constrained_delaunay_triangles(shapely.Polygon(ring))
            for tri in shapely.get_parts(triangles):
                coords = np.asarray(tri.exterior.coords, dtype=np.float64)[:-1]
                if abs(shapely.area(tri)) > 0.0:
                    pieces.append(coords)
        self.zoneset = ZoneSet.from_rings(pieces)
        rings_ccw = self.zoneset.rings
        k = max(len(r) for r in rings_ccw)
        self.vertices = np.stack(
            [np.concatenate([r, np.repeat(r[:1], k - len(r), axis=0)]) for r in rings_ccw]
        )
        self.edge_piece = np.repeat(np.arange(len(rings_ccw)), [len(r) for r in rings_ccw]).astype(np.intp)
        self.n_pieces = len(rings_ccw)

    def support(self, piece: IntArray, m: FloatArray) -> FloatArray:
        """``max_{x in piece} m . x`` for (r,) pieces and (r, 2) directions."""
        return np.einsum("rkd,rd->rk", self.vertices[piece], m).max(axis=1)
