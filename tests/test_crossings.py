"""Crossing filaments: barcli.model.crossings against analytic distances and all-pairs truth, and how
``barcli validate`` grades them (extrusion: a warning naming the pair and distance; assembly: an error)."""

from __future__ import annotations

import numpy as np
import pytest

from barcli.examples import PLA
from barcli.model import Bar, BarNetwork, Joint, Line, Node, Support, crossings, segment_segment_distances
from barcli.validate import validate_network

R = 0.0015  # 3 mm filament


def _crossed(offset: float, process: str, shared_node: bool = False) -> BarNetwork:
    """Two perpendicular 60 mm filaments on the plate-side of a third, axes ``offset`` m apart at their
    midpoints; both grounded at their own nodes (or meeting at one node when ``shared_node``)."""
    pts = [(-0.03, 0.0, 0.0), (0.03, 0.0, 0.0), (0.0, -0.03, offset), (0.0, 0.03, offset)]
    ends = [(0, 1), (2, 3)]
    if shared_node:  # bar 1 ends on bar 0's end node instead
        pts[2] = pts[1]
        ends = [(0, 1), (1, 3)]
    nodes = [Node(id=i, point=p) for i, p in enumerate(pts)]
    bars = [Bar(id=k, axis=Line(start=pts[a], end=pts[b]), radius=R, material=PLA.id, nodes=(a, b))
            for k, (a, b) in enumerate(ends)]
    joints = [Joint(bars=(0, 1), points=(pts[1], pts[1]), kind="ball", node=1)] if shared_node else []
    supports = [Support(bar=0, point=pts[0])] + ([] if shared_node else [Support(bar=1, point=pts[2])])
    return BarNetwork(process=process, materials=[PLA], bars=bars, nodes=nodes, joints=joints, supports=supports)


def test_crossing_closer_than_the_filament_diameter_is_listed_with_its_distance() -> None:
    c = crossings(_crossed(0.00209, "extrusion"))
    assert len(c) == 1
    assert c[0].bars == (0, 1)
    assert c[0].distance == pytest.approx(0.00209, abs=1e-12)  # perpendicular axes: the offset itself
    assert c[0].depth == pytest.approx(2 * R - 0.00209, abs=1e-12)
    assert np.allclose(c[0].points, [(0, 0, 0), (0, 0, 0.00209)], atol=1e-12)
    assert c[0].params == pytest.approx((0.5, 0.5))


def test_clear_pairs_and_pairs_at_a_shared_node_are_not_crossings() -> None:
    assert crossings(_crossed(2 * R + 1e-6, "extrusion")) == []
    assert crossings(_crossed(0.0, "extrusion", shared_node=True)) == []


def test_crossings_match_all_pairs_truth_on_random_segments() -> None:
    rng = np.random.default_rng(5)
    n = 300
    P = rng.uniform(0, 0.2, size=(n, 3))
    d = rng.normal(size=(n, 3))
    Q = P + d / np.linalg.norm(d, axis=1)[:, None] * 0.03
    bars = [Bar(id=k, axis=Line(start=tuple(P[k]), end=tuple(Q[k])), radius=R, material=PLA.id) for k in range(n)]
    net = BarNetwork(process="extrusion", materials=[PLA], bars=bars, supports=[Support(bar=0, point=tuple(P[0]))])
    i, j = np.triu_indices(n, 1)
    dist, _, _ = segment_segment_distances(P[i], Q[i], P[j], Q[j])
    truth = {(int(a), int(b)): float(x) for a, b, x in zip(i, j, dist) if x < 2 * R}
    assert len(truth) > 5, "the test needs some crossings"
    got = {c.bars: c.distance for c in crossings(net)}
    assert got.keys() == truth.keys()
    assert all(abs(got[k] - truth[k]) < 1e-12 for k in truth)


def test_validate_warns_for_fused_extrusion_filaments_and_rejects_crossing_assembly_bars() -> None:
    ext = [f for f in validate_network(_crossed(0.00209, "extrusion")) if f.code != "network-disconnected"]
    assert [(f.severity, f.code) for f in ext] == [("warning", "filaments-fuse")]
    assert "elements 0 and 1" in ext[0].message and "2.09 mm apart" in ext[0].message
    asm = _crossed(0.00209, "assembly")
    errors = [f for f in validate_network(asm) if f.severity == "error"]
    assert [f.code for f in errors] == ["bars-penetrate"] and "cross through" in errors[0].message
