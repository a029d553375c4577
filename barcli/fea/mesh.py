"""Turn a BarNetwork into a frame mesh: nodes, beam elements, supports, and which bar owns what.

Assembly: each bar is split into beam sub-elements at its end points, its contact points and
its support point; each joint becomes one connector beam between its two contact points
(the joint's ``connector``, else ``network.connector_default``, else a solid round beam of
the smaller bar radius in the first bar's material). Extrusion: each element is one beam
between its two nodes (``bar.nodes``). A support fixes all 6 DOF of the node at its point;
with ``connector_length > 0`` it adds a vertical connector of that length going down from
the point and fixes both of its nodes (coop_assembly's convention, see bench/cases/SOURCES.md).
Points closer than ``merge_tol`` (1e-6 m, the reference's node tolerance) become one node, and
so do consecutive points along one bar, or the two points of a joint, closer than
``segment_tol`` (0.5 mm): such a beam is ~1e10 times stiffer than its neighbours and only makes
the stiffness matrix ill-conditioned (the Tall Arch has 0.06 mm and 0.18 mm segments, which
cost ~0.5 % of accuracy in partial structures); it is modelled as rigid instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..errors import StructureError
from ..model import BarNetwork, Connector, Section
from ..model.neighbours import components, point_pairs_within

MERGE_TOL = 1e-6  # m
SEGMENT_TOL = 5e-4  # m: points on one bar (or across one joint) closer than this become one node

# element kinds
SEGMENT, CONNECTOR, GROUND = 0, 1, 2


@dataclass
class Mesh:
    """A frame mesh in SI units; arrays are aligned with nodes or elements."""

    points: np.ndarray        # (n_nodes, 3) m
    ends: np.ndarray          # (n_elem, 2) node indices
    kind: np.ndarray          # (n_elem,) SEGMENT | CONNECTOR | GROUND
    owner: np.ndarray         # (n_elem, 2) bar indices (position in network.bars); -1 for ground
    props: np.ndarray         # (n_elem, 6) A, Iy, Iz, J (m^2, m^4), E, G (Pa)
    weight: np.ndarray        # (n_elem,) N/m self-weight per length (density * A * g)
    fixed: np.ndarray         # (n_nodes,) bool: all 6 DOF fixed
    node_bar: np.ndarray      # (n_nodes,) bar index whose axis carries the node, -1 for ground nodes
    bar_ids: np.ndarray       # (n_bars,) bar id of each bar index
    node_ids: np.ndarray      # (n_nodes,) network node id (extrusion), else -1
    axes: Optional[np.ndarray] = None  # (n_bars, 2, 3) m, each bar's design axis start and end (None: hand-built)

    @property
    def n_nodes(self) -> int:
        return len(self.points)

    @property
    def n_elements(self) -> int:
        return len(self.ends)


class _Points:
    """Collects points with union-find merging (by tolerance, and on request)."""

    def __init__(self) -> None:
        self.xyz: list[tuple[float, float, float]] = []
        self.bar: list[int] = []
        self.node_id: list[int] = []

    def add(self, p, bar: int, node_id: int = -1) -> int:
        self.xyz.append(tuple(float(c) for c in p))
        self.bar.append(bar)
        self.node_id.append(node_id)
        return len(self.xyz) - 1

    def merge(self, extra_pairs: list[tuple[int, int]], tol: float) -> np.ndarray:
        """Representative index (0..k-1) of every point after merging, numbered in order of first
        appearance (deterministic node numbering)."""
        xyz = np.array(self.xyz)
        pairs = point_pairs_within(xyz, tol)
        if extra_pairs:
            pairs = np.vstack([pairs, np.array(extra_pairs, dtype=np.int64).reshape(-1, 2)])
        return components(len(xyz), pairs)


def _connector_of(net: BarNetwork, connector: Connector | None, ra: float, rb: float, bar_material: str):
    c = connector or net.connector_default
    if c is None:
        return min(ra, rb), Section(kind="solid"), bar_material
    return (c.radius if c.radius is not None else min(ra, rb)), c.section, c.material


def _material(net: BarNetwork, mid: str, where: str):
    try:
        return net.material(mid)
    except KeyError:
        raise StructureError(f"names material {mid!r}, which is not in materials", where=where) from None


def build_mesh(net: BarNetwork, merge_tol: float = MERGE_TOL, segment_tol: float = SEGMENT_TOL) -> Mesh:
    """The frame mesh of a whole network (metres); raises StructureError for unusable designs."""
    net = net.in_metres()
    bars = net.bars
    index = {b.id: k for k, b in enumerate(bars)}
    node_point = {n.id: n.point for n in net.nodes}
    pts = _Points()
    on_bar: list[list[int]] = [[] for _ in bars]       # point indices lying on each bar's axis
    end_pt: list[tuple[int, int]] = []
    for k, b in enumerate(bars):
        ids = b.nodes if b.nodes is not None else (-1, -1)
        ends = []
        for nid, p in zip(ids, (b.axis.start, b.axis.end)):
            if nid >= 0 and nid in node_point:
                p = node_point[nid]
            ends.append(pts.add(p, k, nid))
        end_pt.append((ends[0], ends[1]))
        on_bar[k].extend(ends)
    extra: list[tuple[int, int]] = []
    conn: list[tuple[int, int, int, int, object]] = []  # (pt_a, pt_b, bar_a, bar_b, (radius, section, material))
    for j, jt in enumerate(net.joints):
        a, b = jt.bars
        if a not in index or b not in index:
            raise StructureError(f"joint names bar {a if a not in index else b}, which is not in bars",
                                 where=f"$.joints[{j}].bars")
        ka, kb = index[a], index[b]
        pa = pts.add(jt.points[0], ka)
        pb = pts.add(jt.points[1], kb)
        on_bar[ka].append(pa)
        on_bar[kb].append(pb)
        gap = float(np.linalg.norm(np.subtract(jt.points[0], jt.points[1])))
        if jt.node is not None or gap <= max(merge_tol, segment_tol):
            extra.append((pa, pb))          # a shared node: rigid joint, no connector beam
        else:
            ra, rb = bars[ka].radius, bars[kb].radius
            conn.append((pa, pb, ka, kb, _connector_of(net, jt.connector, ra, rb, bars[ka].material)))
    fixed_pts: list[int] = []
    ground: list[tuple[int, int, int, object]] = []
    for s_i, s in enumerate(net.supports):
        if s.bar not in index:
            raise StructureError(f"support names bar {s.bar}, which is not in bars", where=f"$.supports[{s_i}].bar")
        k = index[s.bar]
        p = pts.add(s.point, k)
        on_bar[k].append(p)
        fixed_pts.append(p)
        if s.connector_length > 0:
            low = np.asarray(s.point, float) - np.array([0.0, 0.0, s.connector_length])
            g = pts.add(low, -1)
            fixed_pts.append(g)
            r = bars[k].radius
            ground.append((p, g, k, _connector_of(net, None, r, r, bars[k].material)))
    rep = pts.merge(extra, merge_tol)
    if segment_tol > merge_tol:   # rigid-ify sub-segment_tol pieces of a bar: merge those points too
        xyz = np.array(pts.xyz)
        close = []
        for k in range(len(bars)):
            s, e = xyz[end_pt[k][0]], xyz[end_pt[k][1]]
            if float(np.linalg.norm(e - s)) <= segment_tol:
                raise StructureError(f"bar is shorter than {segment_tol * 1e3:g} mm", where=f"$.bars[{k}]")
            d = e - s
            ids = sorted(on_bar[k], key=lambda i: float((xyz[i] - s) @ d))
            for i0, i1 in zip(ids[:-1], ids[1:]):
                if rep[i0] != rep[i1] and float(np.linalg.norm(xyz[i1] - xyz[i0])) < segment_tol:
                    close.append((i0, i1))
        if close:
            rep = pts.merge(extra + close, merge_tol)
    n_nodes = int(rep.max()) + 1
    xyz = np.array(pts.xyz)
    points = np.zeros((n_nodes, 3))
    points[rep] = xyz  # any representative point of a merged group (they agree within merge_tol)
    node_bar = np.full(n_nodes, -1, dtype=np.int64)
    node_ids = np.full(n_nodes, -1, dtype=np.int64)
    for i in range(len(xyz) - 1, -1, -1):  # first point wins
        if pts.bar[i] >= 0:
            node_bar[rep[i]] = pts.bar[i]
        if pts.node_id[i] >= 0:
            node_ids[rep[i]] = pts.node_id[i]
    ends_l, kind_l, owner_l, sec_l = [], [], [], []
    for k, b in enumerate(bars):
        s, e = xyz[end_pt[k][0]], xyz[end_pt[k][1]]
        d = e - s
        L2 = float(d @ d)
        if L2 <= merge_tol**2:
            raise StructureError("bar has zero length", where=f"$.bars[{k}]")
        nodes_on = sorted({int(rep[i]) for i in on_bar[k]}, key=lambda n: (float((points[n] - s) @ d) / L2, n))
        t = [float((points[n] - s) @ d) / L2 for n in nodes_on]
        if t[0] < -1e-6 or t[-1] > 1 + 1e-6:
            raise StructureError("a contact or support point lies beyond the bar's ends", where=f"$.bars[{k}]")
        for n0, n1 in zip(nodes_on[:-1], nodes_on[1:]):
            ends_l.append((n0, n1))
            kind_l.append(SEGMENT)
            owner_l.append((k, k))
            sec_l.append((b.radius, b.section, b.material, f"$.bars[{k}]"))
    for pa, pb, ka, kb, (r, sec, mat) in conn:
        if rep[pa] == rep[pb]:
            continue
        ends_l.append((int(rep[pa]), int(rep[pb])))
        kind_l.append(CONNECTOR)
        owner_l.append((ka, kb))
        sec_l.append((r, sec, mat, "$.connector_default"))
    for p, g, k, (r, sec, mat) in ground:
        ends_l.append((int(rep[p]), int(rep[g])))
        kind_l.append(GROUND)
        owner_l.append((k, -1))
        sec_l.append((r, sec, mat, "$.connector_default"))
    props = np.zeros((len(ends_l), 6))
    weight = np.zeros(len(ends_l))
    for e, (r, sec, mat, where) in enumerate(sec_l):
        m = _material(net, mat, where)
        A, Iy, Iz, J = sec.properties(float(r))
        props[e] = (A, Iy, Iz, J, m.E, m.shear_modulus)
        weight[e] = m.density * A
    from ..model import G_STANDARD

    fixed = np.zeros(n_nodes, dtype=bool)
    fixed[rep[fixed_pts]] = True
    return Mesh(points=points, ends=np.array(ends_l, dtype=np.int64).reshape(-1, 2),
                kind=np.array(kind_l, dtype=np.int64), owner=np.array(owner_l, dtype=np.int64).reshape(-1, 2),
                props=props, weight=weight * G_STANDARD, fixed=fixed, node_bar=node_bar,
                bar_ids=np.array([b.id for b in bars], dtype=np.int64), node_ids=node_ids,
                axes=np.array([[xyz[end_pt[k][0]], xyz[end_pt[k][1]]] for k in range(len(bars))]).reshape(-1, 2, 3))
