"""Parametric generators of the designs barcli ships in ``examples/`` (made here, not copied).

- ``tet_chain_arch``: an assembly design. A chain of tetrahedra along a circular arch, every
  new tetrahedron sharing a face with the previous one (the topology of coop_assembly's
  ``n_tets`` designs). Bars are round timber dowels that *touch*: each new bar is moved off its
  ideal node-to-node line until its axis is exactly r_i + r_j from the axes of the bars it rests
  on (two at each shared node, as in the reference designs), solved by Newton's method on the
  line-line distances. Contact points are the closest points of the axes, so they lie on them.
- ``extrusion_frame``: a desk-scale spatial-extrusion frame (PLA, ball joints at nodes): a
  square base, a twisted (antiprism) storey and a pyramid top.

``python -m barcli.examples [FOLDER]`` rewrites ``examples/tet_arch.json`` and
``examples/extrusion_frame.json`` deterministically (same bytes every run).
"""

from __future__ import annotations

import argparse
import math
import sys
from itertools import combinations, product
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .importers.coop_assembly import GLUE, WOOD
from .importers.placement import place_network
from .model import (
    Bar, BarNetwork, Connector, Joint, Line, Material, Node, Section, Support, save_document, segment_segment_distances,
)

# Where the reference implementation builds arches in the paper's ABB IRB 4600 + track cell
# (bench/cases/cases.json): base point to build_plate_center + (0, 0, r + bottom_buffer).
BUILD_PLATE_CENTER = (1.35, -1.5, 0.0307)
BOTTOM_BUFFER = 0.03
TIMBER_RADIUS = 0.0127  # 1" dowels, as in coop_assembly's SP_column (12.7 mm)

# PLA, typical datasheet values (e.g. NatureWorks Ingeo 3D850/4043D: tensile modulus ~3.5 GPa,
# density 1.24 g/cm^3; Poisson's ratio ~0.36 as commonly quoted for PLA).
PLA = Material(id="pla", name="PLA (typical datasheet values)", E=3.5e9, poisson=0.36, density=1240.0)

_ROUND = 10  # decimals (m) in the example files: 0.1 nm, far below any tolerance; absorbs last-bit float noise


# --------------------------------------------------------------------------------------------
# tangent bars
# --------------------------------------------------------------------------------------------

def _line_closest(p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray) -> tuple[float, float, float]:
    """Signed distance along n = d1 x d2 / |d1 x d2| between the lines p1 + s d1 and p2 + t d2 (m), and s, t
    of their closest points. Plain float arithmetic: this is the generator's inner loop."""
    x1, y1, z1 = float(d1[0]), float(d1[1]), float(d1[2])
    x2, y2, z2 = float(d2[0]), float(d2[1]), float(d2[2])
    wx, wy, wz = float(p2[0] - p1[0]), float(p2[1] - p1[1]), float(p2[2] - p1[2])
    nx, ny, nz = y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn < 1e-12:
        raise ValueError("parallel bars cannot be made tangent at a node")
    signed = (wx * nx + wy * ny + wz * nz) / nn
    a, b, c = x1 * x1 + y1 * y1 + z1 * z1, x1 * x2 + y1 * y2 + z1 * z2, x2 * x2 + y2 * y2 + z2 * z2
    dd, e = x1 * wx + y1 * wy + z1 * wz, x2 * wx + y2 * wy + z2 * wz
    den = a * c - b * b
    return signed, (c * dd - b * e) / den, (b * dd - a * e) / den


def _tangent_line(p: np.ndarray, q: np.ndarray, others: list[tuple[np.ndarray, np.ndarray, float]],
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Move line p-q as little as Newton's minimum-norm steps do until its signed distance to each
    other line (point, direction) equals the target; returns the new (p, q).

    Each constraint is one equation in the 6 coordinates of p and q, so with at most 4 of them
    the system is under-determined and the minimum-norm step keeps the bar near its ideal place.
    """
    x = np.concatenate([p, q]).astype(float)
    if not others:
        return p, q

    def residual(v: np.ndarray) -> np.ndarray:
        a, b = v[:3], v[3:]
        return np.array([_line_closest(a, b - a, o, od)[0] - target for o, od, target in others])

    for _ in range(50):
        F = residual(x)
        if float(np.abs(F).max()) < 1e-13:
            break
        h = 1e-7
        J = np.empty((len(F), 6))
        for k in range(6):
            e = np.zeros(6)
            e[k] = h
            J[:, k] = (residual(x + e) - residual(x - e)) / (2 * h)
        # minimum-norm Gauss-Newton step: dx = -J^T (J J^T)^-1 F, in plain floats (no BLAS), so the
        # generated files are the same bytes on every CPU
        rows = J.tolist()
        JJt = [[math.fsum(a * b for a, b in zip(ri, rj)) for rj in rows] for ri in rows]
        y = _solve_small(JJt, F.tolist())
        x = x - np.array([math.fsum(rows[i][k] * y[i] for i in range(len(rows))) for k in range(6)])
    else:  # pragma: no cover - the generator's parameters converge in a few steps
        raise RuntimeError("tangent bar placement did not converge")
    return x[:3], x[3:]


def _solve_small(A: list[list[float]], b: list[float]) -> list[float]:
    """Solve the small dense system A y = b by Gaussian elimination with partial pivoting."""
    n = len(b)
    M = [row[:] + [b[i]] for i, row in enumerate(A)]
    for c in range(n):
        piv = max(range(c, n), key=lambda r: abs(M[r][c]))
        if abs(M[piv][c]) < 1e-300:
            raise np.linalg.LinAlgError("singular tangency system")
        M[c], M[piv] = M[piv], M[c]
        for r in range(c + 1, n):
            f = M[r][c] / M[c][c]
            M[r] = [v - f * w for v, w in zip(M[r], M[c])]
    y = [0.0] * n
    for r in range(n - 1, -1, -1):
        y[r] = (M[r][n] - sum(M[r][k] * y[k] for k in range(r + 1, n))) / M[r][r]
    return y


def _arch_nodes(n_nodes: int, span: float, rise_angle: float, width: float) -> np.ndarray:
    """Nodes of a triangular helix (120 degrees per node) around a circular arch in the y-z plane (m)."""
    R_arc = span / (2 * math.sin(rise_angle))
    out = []
    for i in range(n_nodes):
        th = -rise_angle + 2 * rise_angle * i / (n_nodes - 1)
        c = np.array([0.0, R_arc * math.sin(th), R_arc * (math.cos(th) - math.cos(rise_angle))])
        tangent = np.array([0.0, math.cos(th), -math.sin(th)])
        normal = np.array([0.0, math.sin(th), math.cos(th)])  # outward, in the arch plane
        binormal = np.cross(tangent, normal)
        phi = 2 * math.pi * i / 3 + math.pi / 2
        out.append(c + width * (math.cos(phi) * normal + math.sin(phi) * binormal))
    return np.array(out)


def _chain_edges(n_tets: int) -> list[tuple[int, int]]:
    """Bars (node pairs) of a face-sharing tetrahedron chain, in build order.

    Tetrahedron k has nodes k..k+3: after the base triangle (0, 1, 2), each tetrahedron adds its
    apex k+3 joined to the three nodes of the face (k, k+1, k+2) it shares with the previous one
    (the topology of coop_assembly's ``n_tets`` designs: 6 + 3 (n - 1) bars).
    """
    edges = [(0, 1), (1, 2), (0, 2)]
    for k in range(n_tets):
        edges += [(k, k + 3), (k + 1, k + 3), (k + 2, k + 3)]
    return edges


class _TangentChain:
    """Places tangent bars one at a time; each rests on (up to) two earlier bars at each end.

    For a new bar between nodes a and b, every choice of two bars already ending at a (and at b),
    and every side of each, is solved for the line touching them (``_tangent_line``); the choice
    kept is the one whose bars overlap nothing they are not joined to (then: least overlap, most
    contacts, least movement). Bars end at their outermost contact plus ``overhang``, as in
    coop_assembly's designs. Deterministic: choices are tried in a fixed order.
    """

    def __init__(self, nodes: np.ndarray, radius: float, overhang: float, margin: float = 5e-4,
                 reach: float = 0.08) -> None:
        self.nodes, self.r, self.overhang, self.margin, self.reach = nodes, radius, overhang, margin, reach
        self.lines: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        # contacts: (new bar, old bar, param on new, param on old, node near which they touch)
        self.contacts: list[tuple[tuple[int, int], tuple[int, int], float, float, int]] = []

    def segment(self, ab: tuple[int, int], lines: dict, contacts: list) -> tuple[np.ndarray, np.ndarray]:
        """The bar's axis: from its first to its last contact (+ overhang); a node where it has none yet."""
        p, q = lines[ab]
        d = q - p
        L2 = float(d @ d)
        vals = []
        for x in ab:
            at = [c[2] if c[0] == ab else c[3] for c in contacts if ab in (c[0], c[1]) and c[4] == x]
            vals += at if at else [float((self.nodes[x] - p) @ d) / L2]
        ext = self.overhang / math.sqrt(L2)
        return p + d * (min(vals) - ext), p + d * (max(vals) + ext)

    def _overlap(self, lines: dict, contacts: list, changed: set) -> tuple[int, float]:
        """(number of pairs, total depth in m) of unjoined bars overlapping, among pairs touching ``changed``."""
        joined = {frozenset((c[0], c[1])) for c in contacts}
        keys = list(lines)
        seg = {k: self.segment(k, lines, contacts) for k in keys}
        pairs = [(i, j) for i in keys for j in keys if i < j and (i in changed or j in changed)
                 and frozenset((i, j)) not in joined]
        if not pairs:
            return 0, 0.0
        S1 = np.array([seg[i][0] for i, _ in pairs])
        E1 = np.array([seg[i][1] for i, _ in pairs])
        S2 = np.array([seg[j][0] for _, j in pairs])
        E2 = np.array([seg[j][1] for _, j in pairs])
        d, _, _ = segment_segment_distances(S1, E1, S2, E2)
        pen = np.maximum(0.0, 2 * self.r + self.margin - d)
        return int((pen > 0).sum()), float(pen.sum())

    def add(self, a: int, b: int) -> None:
        """Place the bar between nodes a and b."""
        p0, q0 = self.nodes[a].copy(), self.nodes[b].copy()
        at_a = [e for e in self.lines if a in e]
        at_b = [e for e in self.lines if b in e]
        best = None
        for ca in combinations(at_a, min(2, len(at_a))):
            for cb in combinations(at_b, min(2, len(at_b))):
                rests = [(a, e) for e in ca] + [(b, e) for e in cb]
                for signs in product((1.0, -1.0), repeat=len(rests)):
                    others = [(self.lines[e][0], self.lines[e][1] - self.lines[e][0], sg * 2 * self.r)
                              for (_, e), sg in zip(rests, signs)]
                    try:
                        p, q = _tangent_line(p0, q0, others)
                    except (RuntimeError, ValueError, np.linalg.LinAlgError):
                        continue
                    new = []
                    for x, e in rests:
                        op, oq = self.lines[e]
                        _, s, t = _line_closest(p, q - p, op, oq - op)
                        if np.linalg.norm(p + s * (q - p) - self.nodes[x]) > self.reach:
                            break
                        new.append(((a, b), e, s, t, x))
                    else:
                        lines = dict(self.lines)
                        lines[(a, b)] = (p, q)
                        n_bad, depth = self._overlap(lines, self.contacts + new, {(a, b)} | {e for _, e in rests})
                        move = float(np.linalg.norm(np.concatenate([p - p0, q - q0])))
                        score = (n_bad, round(depth, 9), -len(new), round(move, 9))
                        if best is None or score < best[0]:
                            best = (score, (p, q), new)
        if best is None:
            raise RuntimeError(f"no tangent placement for the bar between nodes {a} and {b}")
        self.lines[(a, b)] = best[1]
        self.contacts += best[2]


def tet_chain_arch(n_tets: int = 6, span: float = 1.0, rise_angle: float = math.radians(70.0),
                   width: float = 0.15, radius: float = TIMBER_RADIUS, overhang: Optional[float] = None,
                   place_at: Optional[Sequence[float]] = None, name: str = "tet_arch") -> BarNetwork:
    """A tetrahedral-chain arch of tangent timber bars (metres), placed in the paper's cell.

    ``span``: distance between the arch's feet along the track (y); ``rise_angle``: half-angle of
    the circular arc (rad); ``width``: circumradius of the chain's triangular cross-section;
    ``overhang``: how far bars reach past their outermost contact (default half a radius).
    Grounded bars (those of the two end faces, the lowest) are fixed through a connector one radius
    long from their lower axis end, as coop_assembly does. ``place_at`` defaults to the build plate
    centre + (0, 0, radius + 0.03 m), the reference implementation's placement rule.
    """
    overhang = 0.5 * radius if overhang is None else overhang
    nodes = _arch_nodes(n_tets + 3, span, rise_angle, width)
    order = _chain_edges(n_tets)
    chain = _TangentChain(nodes, radius, overhang)
    for a, b in order:
        chain.add(a, b)
    bar_id = {ab: k for k, ab in enumerate(order)}
    bars = []
    for ab in order:
        start, end = chain.segment(ab, chain.lines, chain.contacts)
        bars.append(Bar(id=bar_id[ab], axis=Line(start=_pt(start), end=_pt(end)), radius=radius,
                        section=Section(kind="solid"), material=WOOD.id, layer=max(0, max(ab) - 2)))
    joints = []
    for new, old, s, t, _ in chain.contacts:
        (p1, q1), (p2, q2) = chain.lines[new], chain.lines[old]
        pn, po = p1 + s * (q1 - p1), p2 + t * (q2 - p2)  # closest points of the axes, 2 r apart
        i, j = bar_id[new], bar_id[old]
        pi, pj = (pn, po) if i < j else (po, pn)
        joints.append(Joint(bars=(min(i, j), max(i, j)), points=(_pt(pi), _pt(pj)), kind="glue"))
    joints.sort(key=lambda jt: jt.bars)
    last = n_tets + 2
    grounded = [bar_id[ab] for ab in order if max(ab) <= 2 or min(ab) >= last - 2]
    supports = []
    for k in grounded:
        s, e = bars[k].axis.start, bars[k].axis.end
        supports.append(Support(bar=k, point=s if s[2] <= e[2] else e, connector_length=radius))
    net = BarNetwork(
        name=name, units="m", process="assembly", materials=[WOOD, GLUE], bars=bars, joints=joints,
        supports=supports, connector_default=Connector(radius=radius, section=Section(kind="solid"), material=GLUE.id),
        meta={"generator": "barcli.examples.tet_chain_arch",
              "parameters": {"n_tets": n_tets, "span_m": span, "rise_angle_rad": rise_angle, "width_m": width,
                             "radius_m": radius, "overhang_m": overhang},
              "conventions": "coop_assembly stiffness.py reference FEA (wood bars, glue connectors at 0.1 E, G; "
                             "grounded bars fixed through a one-radius connector from the lower axis end)"})
    if place_at is None:
        place_at = (BUILD_PLATE_CENTER[0], BUILD_PLATE_CENTER[1], BUILD_PLATE_CENTER[2] + radius + BOTTOM_BUFFER)
    return _rounded(place_network(net, place_at))


def _pt(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _rounded(net: BarNetwork) -> BarNetwork:
    """The network with coordinates rounded to ``_ROUND`` decimals (m), so files are byte-stable."""
    def r(p) -> tuple[float, float, float]:
        return tuple(round(float(c), _ROUND) + 0.0 for c in p)  # + 0.0: no "-0.0"

    meta = dict(net.meta)
    if "placement" in meta:
        pl = dict(meta["placement"])
        pl["base_point_before_m"] = list(r(pl["base_point_before_m"]))
        pl["target_m"] = list(r(pl["target_m"]))
        meta["placement"] = pl
    return net.model_copy(update={
        "bars": [b.model_copy(update={"axis": Line(start=r(b.axis.start), end=r(b.axis.end))}) for b in net.bars],
        "joints": [j.model_copy(update={"points": (r(j.points[0]), r(j.points[1]))}) for j in net.joints],
        "supports": [s.model_copy(update={"point": r(s.point)}) for s in net.supports],
        "nodes": [n.model_copy(update={"point": r(n.point)}) for n in net.nodes],
        "meta": meta})


# --------------------------------------------------------------------------------------------
# extrusion frame
# --------------------------------------------------------------------------------------------

def extrusion_frame(side: float = 0.06, storey: float = 0.04, apex: float = 0.035, twist: float = math.pi / 4,
                    radius: float = 0.0015, place_at: Optional[Sequence[float]] = None,
                    name: str = "extrusion_frame") -> BarNetwork:
    """A desk-scale PLA frame for spatial extrusion (metres): square base ring on the plate, a twisted
    storey (antiprism: each upper node joined to two base nodes), an upper ring and a pyramid top.

    Nodes are joined by ball joints (one per pair of elements at a node); the base nodes are fixed,
    and every element at a fixed node is supported there (as the extrusion importer does).
    ``place_at`` defaults to the paper cell's build plate centre.
    """
    half = side / math.sqrt(2)  # circumradius of the square
    pts = [(half * math.cos(math.pi / 4 + k * math.pi / 2), half * math.sin(math.pi / 4 + k * math.pi / 2), 0.0)
           for k in range(4)]
    top_r = half * 0.8
    pts += [(top_r * math.cos(math.pi / 4 + twist + k * math.pi / 2),
             top_r * math.sin(math.pi / 4 + twist + k * math.pi / 2), storey) for k in range(4)]
    pts.append((0.0, 0.0, storey + apex))
    elems: list[tuple[int, int]] = []
    elems += [(k, (k + 1) % 4) for k in range(4)]                      # base ring (on the plate)
    for k in range(4):                                                # antiprism storey
        elems += [(k, 4 + k), ((k + 1) % 4, 4 + k)]
    elems += [(4 + k, 4 + (k + 1) % 4) for k in range(4)]              # upper ring
    elems += [(4 + k, 8) for k in range(4)]                            # pyramid top
    layers = [0 if max(a, b) < 4 else (1 if b < 8 else 2) for a, b in elems]
    return _extrusion_network(pts, elems, layers, [0, 1, 2, 3], radius, name, "barcli.examples.extrusion_frame",
                              {"side_m": side, "storey_m": storey, "apex_m": apex, "twist_rad": twist,
                               "radius_m": radius}, BUILD_PLATE_CENTER if place_at is None else place_at)


# --------------------------------------------------------------------------------------------
# synthetic extrusion benchmarks (issue 14): lattices, shells and towers of 100 ... 1000 elements
# --------------------------------------------------------------------------------------------

# Where the extrusion benchmark cases sit in the IRB 120 extruder cell (bench/cases/cases.json:
# build_plate_center (0.38, 0, 0), lowest node on the table, reach 0.58 m).
EXTRUSION_PLATE_CENTER = (0.38, 0.0, 0.0)
FILAMENT_RADIUS = 0.0015  # 3 mm PLA filament, as the RSS 2020 extrusion benchmarks


def _extrusion_network(pts: Sequence[Sequence[float]], elems: Sequence[tuple[int, int]], layers: Sequence[int],
                       fixed: Sequence[int], radius: float, name: str, generator: str, parameters: dict,
                       place_at: Optional[Sequence[float]]) -> BarNetwork:
    """An extrusion frame (metres) from nodes and elements (node pairs, in build order): a ball joint per
    pair of elements at a node, every element at a ``fixed`` node supported there, placed so its base
    point (xy centroid, lowest z) lands on ``place_at`` (default: the IRB 120 extruder cell's plate)."""
    pts = [tuple(float(c) for c in p) for p in pts]
    nodes = [Node(id=i, point=p) for i, p in enumerate(pts)]
    bars = [Bar(id=e, axis=Line(start=pts[a], end=pts[b]), radius=radius, section=Section(kind="solid"),
                material=PLA.id, nodes=(a, b), layer=int(layers[e])) for e, (a, b) in enumerate(elems)]
    at: dict[int, list[int]] = {}
    for e, (a, b) in enumerate(elems):
        at.setdefault(a, []).append(e)
        at.setdefault(b, []).append(e)
    joints = [Joint(bars=(i, j), points=(pts[nd], pts[nd]), kind="ball", node=nd)
              for nd in sorted(at) for i, j in combinations(sorted(at[nd]), 2)]
    supports = [Support(bar=e, point=pts[nd]) for nd in fixed for e in at.get(nd, ())]
    net = BarNetwork(name=name, units="m", process="extrusion", materials=[PLA], bars=bars, joints=joints,
                     supports=supports, nodes=nodes,
                     meta={"generator": generator, "fixed_nodes": list(fixed), "parameters": parameters})
    return _rounded(place_network(net, EXTRUSION_PLATE_CENTER if place_at is None else place_at))


def lattice_frame(nx: int = 4, ny: int = 4, nz: int = 2, cell: float = 0.03, radius: float = FILAMENT_RADIUS,
                  place_at: Optional[Sequence[float]] = None, name: Optional[str] = None) -> BarNetwork:
    """A braced box lattice of ``nx`` x ``ny`` x ``nz`` cubic cells of side ``cell`` (m), printed storey by storey.

    Nodes on the plate are fixed (no element lies on the plate). Storey k (1 ... nz) is, in build
    order: the verticals from level k-1 to k, one diagonal in every side face of the storey
    (rising from level k-1, alternating direction like a Warren truss), then the level-k edges
    and one diagonal in every level-k square. Printable by construction: every element has a node
    on the plate or one an earlier element of the order reached (a vertical or diagonal rises
    from level k-1; a level-k edge joins two tops of verticals), so each is printed from a
    supported node into the air; everything printed before an element lies at or below that
    element's top, so a nozzle from above, tilted away from the printed neighbours, meets
    nothing; braced squares keep each partial storey stiff.
    """
    def nid(i: int, j: int, k: int) -> int:
        return (k * (ny + 1) + j) * (nx + 1) + i

    pts = [(i * cell, j * cell, k * cell) for k in range(nz + 1) for j in range(ny + 1) for i in range(nx + 1)]
    elems: list[tuple[int, int]] = []
    layers: list[int] = []

    def add(a: int, b: int, layer: int) -> None:
        elems.append((a, b))
        layers.append(layer)

    for k in range(1, nz + 1):
        for j in range(ny + 1):
            for i in range(nx + 1):
                add(nid(i, j, k - 1), nid(i, j, k), 2 * k - 2)
        for j in range(ny + 1):  # x faces (i..i+1 at row j): diagonal up from alternating ends
            for i in range(nx):
                lo, hi = (i, i + 1) if (i + j + k) % 2 == 0 else (i + 1, i)
                add(nid(lo, j, k - 1), nid(hi, j, k), 2 * k - 2)
        for i in range(nx + 1):  # y faces
            for j in range(ny):
                lo, hi = (j, j + 1) if (i + j + k) % 2 == 0 else (j + 1, j)
                add(nid(i, lo, k - 1), nid(i, hi, k), 2 * k - 2)
        for j in range(ny + 1):
            for i in range(nx):
                add(nid(i, j, k), nid(i + 1, j, k), 2 * k - 1)
        for i in range(nx + 1):
            for j in range(ny):
                add(nid(i, j, k), nid(i, j + 1, k), 2 * k - 1)
        for j in range(ny):
            for i in range(nx):
                a, b = ((nid(i, j, k), nid(i + 1, j + 1, k)) if (i + j) % 2 == 0
                        else (nid(i + 1, j, k), nid(i, j + 1, k)))
                add(a, b, 2 * k - 1)
    fixed = [nid(i, j, 0) for j in range(ny + 1) for i in range(nx + 1)]
    return _extrusion_network(pts, elems, layers, fixed, radius, name or f"lattice_{nx}x{ny}x{nz}",
                              "barcli.examples.lattice_frame",
                              {"nx": nx, "ny": ny, "nz": nz, "cell_m": cell, "radius_m": radius}, place_at)


def shell_frame(n_arc: int = 6, n_long: int = 4, span: float = 0.16, rise: float = 0.05, length: float = 0.12,
                radius: float = FILAMENT_RADIUS, place_at: Optional[Sequence[float]] = None,
                name: Optional[str] = None) -> BarNetwork:
    """A triangulated barrel vault (metres): a circular segment of ``span`` and ``rise`` in the x-z plane,
    ``n_arc`` panels across it (even), ``n_long`` along y over ``length``, one diagonal per panel.

    The nodes of both feet are fixed. Built ring by ring from both feet to the crown: ring r holds
    the longitudinal edges of arc lines r and n_arc - r (r >= 1), and before them the arc edges and
    diagonals climbing to those lines. Printable by construction: each arc edge or diagonal rises
    from a node of the ring below (reached earlier or on the plate) and each longitudinal edge joins
    two nodes that the climbing elements of its ring reached; every printed element lies lower (nearer
    a foot) than the ring being printed, so the nozzle, coming from above and tilted outward-up,
    finds the printed part below and beside it, never above. A low rise keeps the half-vaults
    printed before the crown closes short and stiff.
    """
    if n_arc < 2 or n_arc % 2:
        raise ValueError("n_arc must be even and at least 2")
    R = (span * span / 4 + rise * rise) / (2 * rise)
    half = math.asin(span / (2 * R))

    def arc_point(u: int, v: int) -> tuple[float, float, float]:
        th = -half + 2 * half * u / n_arc
        return (R * math.sin(th), length * v / n_long, R * (math.cos(th) - math.cos(half)))

    def nid(u: int, v: int) -> int:
        return u * (n_long + 1) + v

    pts = [arc_point(u, v) for u in range(n_arc + 1) for v in range(n_long + 1)]
    elems: list[tuple[int, int]] = []
    layers: list[int] = []
    for r in range(1, n_arc // 2 + 1):
        lines = [(r - 1, r)] + ([(n_arc - r + 1, n_arc - r)] if n_arc - r != r else [(r + 1, r)])
        for lo, hi in lines:  # climbing from arc line lo to hi
            for v in range(n_long + 1):
                elems.append((nid(lo, v), nid(hi, v)))
                layers.append(2 * r - 2)
            for v in range(n_long):
                a, b = (v, v + 1) if (v + lo) % 2 == 0 else (v + 1, v)
                elems.append((nid(lo, a), nid(hi, b)))
                layers.append(2 * r - 2)
        for u in sorted({hi for _, hi in lines}):
            for v in range(n_long):
                elems.append((nid(u, v), nid(u, v + 1)))
                layers.append(2 * r - 1)
    fixed = [nid(0, v) for v in range(n_long + 1)] + [nid(n_arc, v) for v in range(n_long + 1)]
    return _extrusion_network(pts, elems, layers, fixed, radius, name or f"shell_{n_arc}x{n_long}",
                              "barcli.examples.shell_frame",
                              {"n_arc": n_arc, "n_long": n_long, "span_m": span, "rise_m": rise, "length_m": length,
                               "radius_m": radius}, place_at)


def tower_frame(sides: int = 8, storeys: int = 4, ring_radius: float = 0.05, storey: float = 0.025,
                radius: float = FILAMENT_RADIUS, place_at: Optional[Sequence[float]] = None,
                name: Optional[str] = None) -> BarNetwork:
    """A twisted tube (metres): ``storeys`` antiprism storeys of height ``storey`` over a ring of ``sides``
    nodes of circumradius ``ring_radius`` on the plate (fixed), each ring turned half a side.

    Storey k: two diagonals from the ring below to each node of ring k, then ring k's edges
    (3 x sides elements per storey). Printable by construction: a diagonal rises from a node of
    the ring below (on the plate or reached by storey k - 1) and a ring edge joins two nodes its
    storey's diagonals reached; everything printed before lies at or below ring k, so a nozzle
    from above (tilted outward or inward, away from the wall) meets nothing; triangles only, so
    every partial ring is braced.
    """
    pts = []
    for k in range(storeys + 1):
        off = math.pi * k / sides
        pts += [(ring_radius * math.cos(off + 2 * math.pi * s / sides),
                 ring_radius * math.sin(off + 2 * math.pi * s / sides), storey * k) for s in range(sides)]
    elems: list[tuple[int, int]] = []
    layers: list[int] = []
    for k in range(1, storeys + 1):
        for s in range(sides):
            top = k * sides + s
            elems += [((k - 1) * sides + s, top), ((k - 1) * sides + (s + 1) % sides, top)]
            layers += [2 * k - 2, 2 * k - 2]
        for s in range(sides):
            elems.append((k * sides + s, k * sides + (s + 1) % sides))
            layers.append(2 * k - 1)
    return _extrusion_network(pts, elems, layers, list(range(sides)), radius, name or f"tower_{sides}x{storeys}",
                              "barcli.examples.tower_frame",
                              {"sides": sides, "storeys": storeys, "ring_radius_m": ring_radius, "storey_m": storey,
                               "radius_m": radius}, place_at)


SYNTHETIC_KINDS = ("lattice", "shell", "tower")
# the part of the IRB 120 extruder cell the synthetic benchmarks fill (m, about the plate centre): the arm
# reaches a downward nozzle over x 0.20-0.52, |y| <= 0.2, z 0-0.3; kept inside (x 0.28-0.48) with room to tilt
SYNTHETIC_EXTENT = (0.2, 0.32, 0.2)
SYNTHETIC_TOWER_HEIGHT = 0.26  # m: a tower is narrower than the extent, so it may rise higher (reach: 0.3)
SYNTHETIC_ELEMENT = 0.03  # m, the element (panel, cell) length the generators aim for


def synthetic_extrusion(kind: str, n: int) -> BarNetwork:
    """A synthetic extrusion benchmark of about ``n`` elements (100 ... 1000) within the IRB 120 extruder
    cell's reach (``SYNTHETIC_EXTENT``): ``lattice`` (braced box lattice), ``shell`` (barrel vault) or
    ``tower`` (twisted tube). Size grows in plan and height with n; elements are about 3 cm long, shorter
    where that would leave the extent (the largest shells)."""
    X, Y, Z = SYNTHETIC_EXTENT
    h = SYNTHETIC_ELEMENT
    if kind == "lattice":
        cands = [(nx, ny, nz) for nx in range(1, int(X / h) + 1) for ny in (nx, nx + 1) if ny * h <= Y
                 for nz in range(1, min(nx, int(Z / h)) + 1)]
        # within 10 % of n, the most cube-like (height about half the side); else the closest count
        nx, ny, nz = min(cands, key=lambda c: (abs(_lattice_count(*c) - n) > 0.1 * n, abs(2 * c[2] - c[0]),
                                               abs(_lattice_count(*c) - n), c))
        return lattice_frame(nx, ny, nz, cell=h, name=f"lattice_{n}")
    if kind == "shell":
        cands = [(a, b) for a in range(2, 41, 2) for b in range(2, 41) if b <= 2 * a and a <= 2 * b]
        # within 5 % of n, the longest panels (aspect of the extent); else the closest count
        a, b = min(cands, key=lambda c: (abs(_shell_count(*c) - n) > 0.05 * n, -round(min(h, X / c[0], Y / c[1]), 5),
                                         abs(_shell_count(*c) - n), c))
        p = min(h, X / a, Y / b)
        return shell_frame(a, b, span=p * a, rise=0.28 * p * a, length=p * b, name=f"shell_{n}")
    if kind == "tower":
        edge, storey = 0.025, 0.02
        cands = [(s, k) for s in range(6, 41) for k in range(1, int(SYNTHETIC_TOWER_HEIGHT / storey + 1e-9) + 1)
                 if 2 * 0.5 * edge / math.sin(math.pi / s) <= min(X, Y)]
        s, k = min(cands, key=lambda c: (abs(3 * c[0] * c[1] - n), abs(c[0] - 3 * c[1]), c))
        return tower_frame(s, k, ring_radius=0.5 * edge / math.sin(math.pi / s), storey=storey, name=f"tower_{n}")
    raise ValueError(f"unknown synthetic kind {kind!r}; one of {', '.join(SYNTHETIC_KINDS)}")


def _lattice_count(nx: int, ny: int, nz: int) -> int:
    per = (nx + 1) * (ny + 1) + nx * (ny + 1) + ny * (nx + 1) + nx * (ny + 1) + ny * (nx + 1) + nx * ny
    return nz * per


def _shell_count(n_arc: int, n_long: int) -> int:
    return n_arc * (2 * n_long + 1) + (n_arc - 1) * n_long


# --------------------------------------------------------------------------------------------

EXAMPLES = {"tet_arch.json": tet_chain_arch, "extrusion_frame.json": extrusion_frame}


def write_examples(folder: str | Path) -> list[Path]:
    """Regenerate every shipped example into ``folder`` (atomically); returns the paths written."""
    folder = Path(folder)
    written = []
    for filename, make in EXAMPLES.items():
        path = folder / filename
        save_document(make(), path)
        written.append(path)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m barcli.examples",
                                     description="Regenerate barcli's example designs (deterministic).")
    parser.add_argument("folder", nargs="?", default=str(Path(__file__).resolve().parents[1] / "examples"))
    args = parser.parse_args(argv)
    for p in write_examples(args.folder):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
