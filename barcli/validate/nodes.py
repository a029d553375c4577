"""Extrusion nodes: unique ids, no two nodes meant as one, every bar's nodes at its axis ends."""

from __future__ import annotations

import numpy as np

from ..model.neighbours import point_pairs_within
from .design import DesignView
from .findings import _ids, _mm
from .limits import NEAR_NODE_TOL, NODE_TOL


def check_nodes(d: DesignView) -> None:
    """Node ids once each (fills ``d.node_idx``); distinct nodes closer than NEAR_NODE_TOL (fills ``d.near_nodes``)."""
    out, root, nodes, node_idx = d.out, d.root, d.net.nodes, d.node_idx
    for k, nd in enumerate(nodes):
        if nd.id in node_idx:
            out.error(f"{root}.nodes[{k}].id", f"node id {nd.id} is used twice (also nodes[{node_idx[nd.id]}]).",
                      "node-duplicate-id")
        else:
            node_idx[nd.id] = k
    if len(nodes) > 1:
        NP = np.array([nd.point for nd in nodes], dtype=float)
        for i, j in point_pairs_within(NP, NEAR_NODE_TOL).tolist():
            a, b = nodes[i], nodes[j]
            if a.id == b.id:
                continue
            d.near_nodes.add((min(a.id, b.id), max(a.id, b.id)))
            dist = float(np.linalg.norm(NP[i] - NP[j]))
            out.warn(f"{root}.nodes[{j}].point", f"nodes {a.id} and {b.id} are {_mm(dist)} apart but are separate "
                     "nodes, so the bars at one are not joined to the bars at the other; merge them if they are "
                     "meant to be one node.", "node-near-coincident")


def check_bar_nodes(d: DesignView) -> None:
    """A bar's two nodes: different, known, not shared with another bar, at its axis start and end; no node unused."""
    out, root, net, bars, node_idx = d.out, d.root, d.net, d.net.bars, d.node_idx
    used_nodes: set[int] = set()
    node_pairs: dict[tuple[int, int], int] = {}
    for k, b in enumerate(bars):
        if b.nodes is None:
            continue
        p = f"{root}.bars[{k}].nodes"
        a, c = b.nodes
        if a == c:
            out.error(p, f"bar {b.id} starts and ends at the same node {a}; an element joins two different nodes.",
                      "bar-node")
            continue
        key = (min(a, c), max(a, c))
        if key in node_pairs and (node_pairs[key], k) not in d.dup_pairs:
            out.error(p, f"bar {b.id} joins the same two nodes ({a}, {c}) as bar {bars[node_pairs[key]].id}: "
                      "delete the duplicate.", "bar-duplicate")
        node_pairs.setdefault(key, k)
        unknown = [x for x in (a, c) if x not in node_idx]
        if unknown:
            out.error(p, f"bar {b.id} names node(s) {_ids(unknown)}, which are not in nodes; add them or fix "
                      "the ids.", "node-unknown")
            continue
        used_nodes.update((a, c))
        _check_bar_node_ends(d, k, a, c)
    unused = [nd.id for nd in net.nodes if nd.id not in used_nodes]
    if net.nodes and unused and any(b.nodes for b in bars):
        out.warn(f"{root}.nodes", f"node(s) {_ids(unused)} belong to no bar; delete them or connect them.",
                 "node-unused")


def _check_bar_node_ends(d: DesignView, k: int, a: int, c: int) -> None:
    """Bar k's nodes a, c must be at its axis start and end (a warning when they are the other way round)."""
    b, p = d.net.bars[k], f"{d.root}.bars[{k}].nodes"
    na, nc = (np.asarray(d.net.nodes[d.node_idx[x]].point) for x in (a, c))
    da, dc = float(np.linalg.norm(na - d.P[k])), float(np.linalg.norm(nc - d.Q[k]))
    if da > NODE_TOL or dc > NODE_TOL:
        if float(np.linalg.norm(na - d.Q[k])) <= NODE_TOL and float(np.linalg.norm(nc - d.P[k])) <= NODE_TOL:
            d.out.warn(p, f"bar {b.id} lists its nodes end first; write them as [start node, end node] "
                       f"([{c}, {a}]).", "bar-node-order")
        else:
            d.out.error(p, f"bar {b.id}'s nodes {a}, {c} are not at its axis ends ({_mm(max(da, dc))} off); "
                        "move the nodes or the axis so they agree.", "bar-node-mismatch")
