"""Bars that pass through each other without a joint or a shared node: crossings (metres).

In spatial extrusion two filaments printed closer than the sum of their radii fuse where they
cross, and the peer planner prints such frames: the pair touches by design at the crossing, like
elements that share a node. ``crossings`` lists those pairs once, as data, for the validator
(a warning for extrusion, an error for assembly) and for the collision rule (the pair may touch
within its crossing's zone). ``close_pairs`` is the grid prefilter both use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import segment_segment_distances
from .neighbours import point_pairs_within
from .network import BarNetwork


def close_pairs(P: np.ndarray, Q: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Index pairs (i < j) of segments P[i]-Q[i] that may be closer than ``reach[i] + reach[j]`` (m).

    Each segment is sampled at the midpoints of pieces no longer than h, so every point of it is
    within h/2 of a sample; two segments closer than reach_i + reach_j therefore have samples
    closer than that + h, which a grid of cells finds (``point_pairs_within``). Returns a superset of the close pairs (an (m, 2)
    int array, sorted); cost ~ number of samples, so near-linear in the number of bars.
    """
    n = len(P)
    if n < 2:
        return np.zeros((0, 2), dtype=np.int64)
    L = np.linalg.norm(Q - P, axis=1)
    h = max(float(np.median(L)) / 2.0, float(L.sum()) / 200_000.0, 1e-9)
    k = np.maximum(1, np.ceil(L / h)).astype(np.int64)
    owner = np.repeat(np.arange(n), k)
    start = np.cumsum(k) - k
    local = np.arange(int(k.sum())) - np.repeat(start, k)
    frac = (local + 0.5) / np.repeat(k, k)
    samples = P[owner] + (Q - P)[owner] * frac[:, None]
    radius = h + 2.0 * float(reach.max())
    sp = point_pairs_within(samples, radius)
    if len(sp) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    i, j = owner[sp[:, 0]], owner[sp[:, 1]]
    keep = i != j
    i, j = np.minimum(i[keep], j[keep]), np.maximum(i[keep], j[keep])
    pairs = np.unique(i * n + j)
    return np.stack([pairs // n, pairs % n], axis=1)


@dataclass(frozen=True)
class Crossing:
    """Bars ``bars`` (ids, a < b) whose axes pass ``distance`` (m) apart, less than the sum of their
    radii, at ``points`` (the closest points of the axes: on bar a, on bar b) and axis parameters
    ``params`` (0 at the start, 1 at the end of each); ``depth`` = r_a + r_b - distance (m)."""

    bars: tuple[int, int]
    distance: float
    depth: float
    points: tuple[tuple[float, float, float], tuple[float, float, float]]
    params: tuple[float, float]


def crossings(net: BarNetwork) -> list[Crossing]:
    """Pairs of bars neither joined nor sharing a node whose solids overlap (axes closer than r_a + r_b),
    sorted by bar ids. Bars along each other (collinear overlaps) are listed too; callers that
    treat a crossing as a contact by design may skip those (``params`` and ``distance`` tell)."""
    bars = net.bars
    if len(bars) < 2:
        return []
    P = np.array([b.axis.start for b in bars], dtype=float)
    Q = np.array([b.axis.end for b in bars], dtype=float)
    R = np.array([b.radius for b in bars], dtype=float)
    pairs = close_pairs(P, Q, R)
    if len(pairs) == 0:
        return []
    i, j = pairs[:, 0], pairs[:, 1]
    dist, s, t = segment_segment_distances(P[i], Q[i], P[j], Q[j])
    over = dist < R[i] + R[j]
    joined = {tuple(sorted(jt.bars)) for jt in net.joints}
    out = []
    for a, b, dd, ss, tt in zip(i[over], j[over], dist[over], s[over], t[over]):
        ba, bb = bars[int(a)], bars[int(b)]
        key = (min(ba.id, bb.id), max(ba.id, bb.id))
        if key in joined or (ba.nodes is not None and bb.nodes is not None and set(ba.nodes) & set(bb.nodes)):
            continue
        pa = P[a] + (Q[a] - P[a]) * ss
        pb = P[b] + (Q[b] - P[b]) * tt
        (first, p1, u1), (second, p2, u2) = sorted([(ba.id, pa, float(ss)), (bb.id, pb, float(tt))],
                                                   key=lambda x: x[0])
        out.append(Crossing(bars=(first, second), distance=float(dd), depth=float(R[a] + R[b] - dd),
                            points=(tuple(float(v) for v in p1), tuple(float(v) for v in p2)),
                            params=(u1, u2)))
    out.sort(key=lambda c: c.bars)
    return out
