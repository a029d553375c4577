"""Supports and connectivity: at least one support, each on its bar, and every part of the network
joined to a support (or it cannot be built)."""

from __future__ import annotations

import numpy as np

from ..model import point_segment_distances
from ..model.neighbours import components
from .design import DesignView
from .findings import _ids, _mm
from .limits import _MM_HINT, NODE_TOL, POINT_TOL


def check_supports(d: DesignView) -> None:
    """Some support; each names a known bar, lies on it, has a connector length in metres, appears once."""
    out, root, net, idx, P, Q, R = d.out, d.root, d.net, d.idx, d.P, d.Q, d.R
    if not net.supports:
        out.error(f"{root}.supports", "the design has no support: fix at least one bar to the ground "
                  "(supports: [{\"bar\": id, \"point\": [x, y, z]}]), or it cannot stand.", "support-none")
    seen_sup: dict[tuple, int] = {}
    for k, s in enumerate(net.supports):
        p = f"{root}.supports[{k}]"
        if s.bar not in idx:
            out.error(f"{p}.bar", f"support names bar {s.bar}, which is not in bars; fix the id.",
                      "support-unknown-bar")
            continue
        bk = idx[s.bar]
        dist = float(point_segment_distances(np.asarray([s.point], float), P[bk:bk + 1], Q[bk:bk + 1])[0])
        if dist > R[bk] + POINT_TOL:
            out.error(f"{p}.point", f"support point is {_mm(dist)} from bar {s.bar}'s axis, more than its radius "
                      f"({_mm(R[bk])}) + {_mm(POINT_TOL)}; put the point on the bar (e.g. its lower end).",
                      "support-point-off-bar")
        if s.connector_length > 1.0:
            out.error(f"{p}.connector_length", f"support connector of {s.connector_length:.4g} m; the convention "
                      f"is one bar radius ({_mm(R[bk])}); {_MM_HINT}.", "size-absurd")
        key = (s.bar, tuple(round(c / NODE_TOL) for c in s.point))
        if key in seen_sup:
            out.warn(f"{p}", f"support repeats supports[{seen_sup[key]}] (same bar and point); delete one.",
                     "support-duplicate")
        seen_sup.setdefault(key, k)


def check_connectivity(d: DesignView) -> None:
    """Every part of the joint graph has a support (error otherwise); several grounded parts are a warning."""
    out, root, net, bars, idx = d.out, d.root, d.net, d.net.bars, d.idx
    n = len(bars)
    if not (net.supports and n):
        return
    edges = np.array([(idx[a], idx[b]) for a, b in d.joined], dtype=np.int64).reshape(-1, 2)
    labels = _components(n, edges)
    grounded = {labels[idx[s.bar]] for s in net.supports if s.bar in idx}
    n_comp = int(labels.max()) + 1 if n else 0
    floating = [c for c in range(n_comp) if c not in grounded]
    for c in floating:
        members = np.flatnonzero(labels == c)
        ids = sorted(bars[i].id for i in members)
        out.error(f"{root}.bars[{int(members[0])}]",
                  f"bar(s) {_ids(ids)} ({len(ids)} of {n}) are not connected through joints to any support, "
                  "so they cannot be built: join them to the rest of the structure or add a support.",
                  "unsupported-part")
    if n_comp > 1 and not floating:
        sizes = sorted((int((labels == c).sum()) for c in range(n_comp)), reverse=True)
        out.warn(f"{root}.joints", f"the network falls into {n_comp} separate parts ({_ids(sizes)} bars), "
                 "each with its own support; they can be built but do not hold each other up. Join them if "
                 "they are meant to act as one structure.", "network-disconnected")


def _components(n: int, edges: np.ndarray) -> np.ndarray:
    """Connected-component label of each of n vertices given undirected edges (m, 2)."""
    return components(n, edges)
