"""Which points are near each other, and which vertices a set of edges connects: in numpy alone.

Validation, the FEA mesh and the planner's neighbourhoods need only these two questions, and
answering them without scipy keeps ``scipy.spatial`` and ``scipy.sparse`` out of commands that do
no solve (``barcli validate``, a design refused before planning): their import is most of such a
command's time (0.7 s CPU of 1.1 s on the Short Arch refusal, 2026-12-22).
"""

from __future__ import annotations

import numpy as np

_BITS = 20  # bits per axis of a grid cell's key: 3 x 20 < 63
_SPAN = (1 << _BITS) - 3  # cells per axis, one spare on either side for the neighbour offsets
# the cell itself and the 13 neighbours in the half-space after it: each pair of cells once
_OFFSETS = [(0, 0, 0)] + [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                          if (i, j, k) > (0, 0, 0)]


def point_pairs_within(points: np.ndarray, r: float) -> np.ndarray:
    """Index pairs (i < j) of ``points`` (n, d) at most ``r`` apart (Euclidean; m), as an (m, 2) int64
    array sorted by row: what ``scipy.spatial.cKDTree.query_pairs(r)`` returns, by a uniform grid of
    cells at least ``r`` wide over the first three coordinates (a pair within ``r`` lies in one cell
    or two neighbouring ones), the distance then taken over all d."""
    P = np.asarray(points, dtype=float)
    P = P.reshape(len(P), -1) if P.ndim != 2 else P
    n = len(P)
    if n < 2 or not r >= 0.0:
        return np.zeros((0, 2), dtype=np.int64)
    G = np.zeros((n, 3))
    G[:, :min(3, P.shape[1])] = P[:, :3]
    lo = G.min(axis=0)
    extent = float(np.max(G.max(axis=0) - lo))
    cell = max(float(r), extent / _SPAN, 1e-300)
    c = np.minimum(np.floor((G - lo) / cell).astype(np.int64), _SPAN - 1) + 1  # 1 .. _SPAN per axis
    key = (c[:, 0] << (2 * _BITS)) | (c[:, 1] << _BITS) | c[:, 2]
    order = np.argsort(key, kind="stable")
    cells, start, count = np.unique(key[order], return_index=True, return_counts=True)
    r2 = float(r) * float(r)
    found = []
    for ox, oy, oz in _OFFSETS:
        other = cells + ((ox << (2 * _BITS)) + (oy << _BITS) + oz)
        at = np.searchsorted(cells, other)
        hit = at < len(cells)
        hit[hit] = cells[at[hit]] == other[hit]
        A, B = np.flatnonzero(hit), at[hit]
        if len(A) == 0:
            continue
        ca, cb = count[A], count[B]
        m = ca * cb
        pair = np.repeat(np.arange(len(A)), m)
        t = np.arange(int(m.sum())) - np.repeat(np.cumsum(m) - m, m)
        i = start[A][pair] + t // cb[pair]
        j = start[B][pair] + t % cb[pair]
        if (ox, oy, oz) == (0, 0, 0):
            keep = i < j  # within a cell: each unordered pair once, no point with itself
            i, j = i[keep], j[keep]
        i, j = order[i], order[j]
        d = P[i] - P[j]
        close = np.einsum("ij,ij->i", d, d) <= r2
        found.append(np.stack([np.minimum(i[close], j[close]), np.maximum(i[close], j[close])], axis=1))
    if not found:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = np.concatenate(found).astype(np.int64)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def components(n: int, edges: np.ndarray) -> np.ndarray:
    """Connected-component label (0 .. k-1) of each of ``n`` vertices joined by undirected ``edges``
    (m, 2): components numbered in the order of their lowest vertex (vertex 0's component is 0)."""
    parent = list(range(n))

    def root(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b in np.asarray(edges, dtype=np.int64).reshape(-1, 2).tolist():
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)  # the root is the component's lowest vertex
    label = np.empty(n, dtype=np.int64)
    first: dict[int, int] = {}
    for v in range(n):
        label[v] = first.setdefault(root(v), len(first))
    return label
