"""The deformed geometry of a partial structure: where the FEA puts each built bar and joint (m).

    shape = model.deformed(bar_ids)                      # DeformedStructure of one partial structure
    shape.bars[7].node_displacements                     # (n, 3) m, the bar's mesh nodes, start to end
    shape.displacement(7, points)                        # (m, 3) m at any points on bar 7's axis
    shape.displaced(7, points, "linear")                 # (m, 3) m: points + displacement
    shape.contact_points(network)                        # displaced joint contact points of built bars
    shape.chord(7)                                       # displaced axis ends + bend deviation (m), for a
                                                         #   rigid collision cylinder of the deformed bar

A bar's axis carries a chain of mesh nodes (its ends, contact points, support point). Between
two nodes the displacement of a point on the axis is interpolated:

- ``"linear"``: the nodal translations, linearly in the distance along the bar (error up to
  h^2/8 max|curvature| for a segment of length h: 41 % at the midspan of a one-element cantilever);
- ``"hermite"`` (default): the beam's own field: cubic Hermite shape functions on the nodal translations and
  rotations (bending), linear axial, plus the clamped-clamped deflection of the segment's own
  weight (q L^4 xi^2 (1 - xi)^2 / 24 EI, q L^2 xi (1 - xi) / 2 EA axially). For the model's
  Euler-Bernoulli beams with consistent loads this is the exact solution inside each segment, so it
  matches the analytic cantilever curve everywhere, not only at the nodes.

Beyond the chain's end nodes (a bar end merged into a contact point closer than 0.5 mm, see
``mesh``) the bar moves rigidly with the end node: u + theta x offset. The displacement is that
of the axis; a point on the bar's surface moves by it plus theta x (radius offset), which is of the
order of radius x rotation (~1e-5 m for the benchmark designs) and is not included.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Optional

import numpy as np

from ..errors import StructureError
from .element import local_axes
from .mesh import SEGMENT, Mesh

if TYPE_CHECKING:   # (StructuralModel / FEAResult of .model are named as strings: model.py imports this module)
    from ..model import BarNetwork

Interpolation = Literal["linear", "hermite"]
GRAVITY_DIR = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class BarChain:
    """The mesh nodes on one bar's axis, ordered from the axis start, and the segment elements between them."""

    bar: int                 # bar id
    nodes: np.ndarray        # (n,) mesh node indices, start to end
    elements: np.ndarray     # (n - 1,) SEGMENT element between nodes[i] and nodes[i + 1]
    flipped: np.ndarray      # (n - 1,) bool: the element runs from nodes[i + 1] to nodes[i]
    origin: np.ndarray       # (3,) m, the bar's design axis start
    axis: np.ndarray         # (3,) unit vector from the axis start to its end
    s: np.ndarray            # (n,) m, distance of each node from the axis start along ``axis``


def bar_chains(mesh: Mesh) -> list[BarChain]:
    """The node chain of every bar of a mesh (index = bar index), from its SEGMENT elements."""
    out = []
    seg = np.flatnonzero(mesh.kind == SEGMENT)
    by_bar: dict[int, list[int]] = {}
    for e in seg:
        k0, k1 = (int(k) for k in mesh.owner[e])
        if k0 == k1 and k0 >= 0:
            by_bar.setdefault(k0, []).append(int(e))
    for k, bid in enumerate(mesh.bar_ids):
        elems = by_bar.get(k, [])
        if not elems:
            raise StructureError(f"bar {int(bid)} has no beam elements in the mesh")
        nodes_of = {int(n) for e in elems for n in mesh.ends[e]}
        if mesh.axes is not None:
            origin = np.asarray(mesh.axes[k, 0], float)
            d = np.asarray(mesh.axes[k, 1], float) - origin
        else:                                   # hand-built mesh: the chain's own extreme nodes
            pts = mesh.points[sorted(nodes_of)]
            e0 = mesh.ends[elems[0]]
            d = mesh.points[e0[1]] - mesh.points[e0[0]]
            t = (pts - mesh.points[e0[0]]) @ d
            origin = pts[int(np.argmin(t))]
            d = pts[int(np.argmax(t))] - origin
        axis = d / np.linalg.norm(d)
        nodes = np.array(sorted(nodes_of, key=lambda n: (float((mesh.points[n] - origin) @ axis), n)), dtype=np.int64)
        pos = {int(n): i for i, n in enumerate(nodes)}
        elements = np.full(len(nodes) - 1, -1, dtype=np.int64)
        flipped = np.zeros(len(nodes) - 1, dtype=bool)
        for e in elems:
            a, b = (pos[int(n)] for n in mesh.ends[e])
            lo = min(a, b)
            if abs(a - b) != 1 or elements[lo] >= 0:
                raise StructureError(f"bar {int(bid)}: its beam elements do not form a chain along its axis")
            elements[lo], flipped[lo] = e, a > b
        if (elements < 0).any():
            raise StructureError(f"bar {int(bid)}: its beam elements do not form a chain along its axis")
        out.append(BarChain(bar=int(bid), nodes=nodes, elements=elements, flipped=flipped, origin=origin, axis=axis,
                            s=(mesh.points[nodes] - origin) @ axis))
    return out


@dataclass(frozen=True)
class DeformedBar:
    """One built bar where the FEA puts it: its chain of mesh nodes and their displacements (m, rad)."""

    chain: BarChain
    node_points: np.ndarray          # (n, 3) m, design positions of the chain's nodes
    node_displacements: np.ndarray   # (n, 3) m, translations of those nodes
    node_rotations: np.ndarray       # (n, 3) rad, rotations (global axes) of those nodes

    @property
    def bar(self) -> int:
        return self.chain.bar

    @property
    def max_displacement(self) -> float:
        """Largest nodal translation of this bar (m)."""
        return float(np.linalg.norm(self.node_displacements, axis=1).max())


@dataclass
class DeformedStructure:
    """Displacements of a feasible partial structure's built bars (``bars``: bar id -> DeformedBar)."""

    model: "StructuralModel"
    result: "FEAResult"
    bars: dict[int, DeformedBar]

    def _bar(self, bar: int) -> DeformedBar:
        try:
            return self.bars[int(bar)]
        except KeyError:
            raise StructureError(f"bar {bar} is not built in this partial structure") from None

    def displacement(self, bar: int, points, interpolation: Interpolation = "hermite") -> np.ndarray:
        """Displacement (m, (m, 3), or (3,) for one point) of points on ``bar``'s axis (m, world frame).

        Points are projected onto the bar's design axis; between mesh nodes the displacement is
        interpolated (module doc: ``"linear"`` or ``"hermite"``), beyond the end nodes rigidly.
        """
        if interpolation not in ("linear", "hermite"):
            raise ValueError("interpolation must be 'linear' or 'hermite'")
        db = self._bar(bar)
        p = np.asarray(points, dtype=float)
        one = p.ndim == 1
        p = np.atleast_2d(p)
        ch = db.chain
        s = (p - ch.origin) @ ch.axis
        out = np.zeros((len(p), 3))
        first, last = ch.s[0], ch.s[-1]
        before, after = s < first, s > last
        for mask, i in ((before, 0), (after, -1)):     # rigid overhang beyond an end node
            if mask.any():
                off = (s[mask] - ch.s[i])[:, None] * ch.axis[None, :]
                out[mask] = db.node_displacements[i] + np.cross(db.node_rotations[i], off)
        inside = ~(before | after)
        if inside.any():
            si = s[inside]
            seg = np.clip(np.searchsorted(ch.s, si, side="right") - 1, 0, len(ch.s) - 2)
            if interpolation == "linear":
                L = ch.s[seg + 1] - ch.s[seg]
                xi = np.where(L > 0, (si - ch.s[seg]) / np.where(L > 0, L, 1.0), 0.0)[:, None]
                out[inside] = (1 - xi) * db.node_displacements[seg] + xi * db.node_displacements[seg + 1]
            else:
                out[inside] = self._hermite(db, seg, si)
        return out[0] if one else out

    def _hermite(self, db: DeformedBar, seg: np.ndarray, s: np.ndarray) -> np.ndarray:
        """The Euler-Bernoulli field of each segment: Hermite on nodal values + own-weight bubble (module doc)."""
        mesh = self.model.mesh
        ch = db.chain
        e = ch.elements[seg]
        i_node = np.where(ch.flipped[seg], seg + 1, seg)         # chain positions of the element's node i / j
        j_node = np.where(ch.flipped[seg], seg, seg + 1)
        pi, pj = mesh.points[mesh.ends[e, 0]], mesh.points[mesh.ends[e, 1]]
        R, L = local_axes(pi, pj)                                  # rows: local x, y, z
        xi = np.clip((s - ch.s[i_node]) / (ch.s[j_node] - ch.s[i_node]), 0.0, 1.0)
        ui = np.einsum("nij,nj->ni", R, db.node_displacements[i_node])
        uj = np.einsum("nij,nj->ni", R, db.node_displacements[j_node])
        ti = np.einsum("nij,nj->ni", R, db.node_rotations[i_node])
        tj = np.einsum("nij,nj->ni", R, db.node_rotations[j_node])
        A, Iy, Iz, _, E, _ = mesh.props[e].T
        q = np.einsum("nij,j->ni", R, GRAVITY_DIR) * mesh.weight[e][:, None]   # N/m, local
        n1, n2 = 1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3)
        n3, n4 = 3 * xi**2 - 2 * xi**3, L * (xi**3 - xi**2)
        bubble = L**4 * xi**2 * (1 - xi) ** 2 / 24.0
        loc = np.empty((len(s), 3))
        loc[:, 0] = (1 - xi) * ui[:, 0] + xi * uj[:, 0] + q[:, 0] * L**2 * xi * (1 - xi) / (2 * E * A)
        # local y: dv/dx = rz; local z: dw/dx = -ry (element.py's sign convention)
        loc[:, 1] = n1 * ui[:, 1] + n2 * ti[:, 2] + n3 * uj[:, 1] + n4 * tj[:, 2] + q[:, 1] * bubble / (E * Iz)
        loc[:, 2] = n1 * ui[:, 2] - n2 * ti[:, 1] + n3 * uj[:, 2] - n4 * tj[:, 1] + q[:, 2] * bubble / (E * Iy)
        return np.einsum("nji,nj->ni", R, loc)

    def displaced(self, bar: int, points, interpolation: Interpolation = "hermite") -> np.ndarray:
        """Where the FEA puts points of ``bar``'s axis (m): ``points + displacement(...)``."""
        p = np.asarray(points, dtype=float)
        return p + self.displacement(bar, p, interpolation)

    def displaced_axis(self, bar: int, n: int = 11, interpolation: Interpolation = "hermite") -> np.ndarray:
        """(n, 3) m: ``n`` evenly spaced stations of the bar's design axis, start to end, displaced."""
        db = self._bar(bar)
        mesh = self.model.mesh
        k = self.model.bar_index[db.bar]
        if mesh.axes is not None:
            a, b = np.asarray(mesh.axes[k, 0], float), np.asarray(mesh.axes[k, 1], float)
        else:
            a, b = db.node_points[0], db.node_points[-1]
        t = np.linspace(0.0, 1.0, max(int(n), 2))[:, None]
        return self.displaced(bar, a + t * (b - a), interpolation)

    def chord(self, bar: int, n: int = 41, interpolation: Interpolation = "hermite") -> "DisplacedChord":
        """The straight cylinder that stands in for the deformed bar: its displaced axis end points, and
        how far the displaced axis strays from that chord (m; over ``n`` stations and every mesh node),
        and the largest angle (rad) between the deformed axis and the chord (its cross-sections tilt by it).

        A rigid collision body of the bar placed on the chord and thickened by ``deviation`` encloses
        the deformed bar (up to the stations' spacing).
        """
        a, b = self.displaced_axis(bar, 2, interpolation)
        db = self._bar(bar)
        pts = np.vstack([self.displaced_axis(bar, n, interpolation),
                         self.displaced(bar, db.node_points, interpolation)])
        d = b - a
        t = np.clip((pts - a) @ d / float(d @ d), 0.0, 1.0)
        dev = float(np.linalg.norm(pts - (a + t[:, None] * d), axis=1).max())
        seg = np.diff(pts[:max(int(n), 2)], axis=0)          # the stations' polyline: the deformed tangent
        cos = np.clip(seg @ d / (np.linalg.norm(seg, axis=1) * np.linalg.norm(d)), -1.0, 1.0)
        return DisplacedChord(bar=int(bar), start=a, end=b, deviation=dev, tilt=float(np.arccos(cos).max()))

    def node_displacement(self, design_node: int) -> Optional[np.ndarray]:
        """Extrusion: translation (m, (3,)) of the design's node ``design_node``; None if no built element has it."""
        idx = np.flatnonzero(self.model.mesh.node_ids == int(design_node))
        if not len(idx):
            raise StructureError(f"no node {design_node} in the design")
        if self.result.displacements is None:          # empty partial structure
            return None
        u = self.result.displacements[int(idx[0]), :3]
        return None if np.isnan(u).any() else u.copy()

    def contact_points(self, network: "BarNetwork",
                       interpolation: Interpolation = "hermite") -> list["DisplacedContact"]:
        """Each joint contact point on a built bar: design position and displaced position (m)."""
        net = network.in_metres()
        out = []
        for j, jt in enumerate(net.joints):
            for side in (0, 1):
                b = jt.bars[side]
                if b in self.bars:
                    p = np.asarray(jt.points[side], float)
                    out.append(DisplacedContact(joint=j, side=side, bar=b, design=p,
                                                displaced=self.displaced(b, p, interpolation)))
        return out


@dataclass(frozen=True)
class DisplacedChord:
    """A built bar's displaced axis end points (m) and the largest distance of its deformed axis from them (m)."""

    bar: int
    start: np.ndarray      # (3,) m, where the FEA puts the design axis start
    end: np.ndarray        # (3,) m, ... and the design axis end
    deviation: float       # m, max distance of the deformed axis from the segment start-end
    tilt: float = 0.0      # rad, largest angle between the deformed axis (station to station) and the chord


@dataclass(frozen=True)
class DisplacedContact:
    """Joint ``joint``'s contact point on bar ``bar`` (``side`` 0 or 1 of ``joint.points``), m."""

    joint: int
    side: int
    bar: int
    design: np.ndarray      # (3,) m
    displaced: np.ndarray   # (3,) m

    @property
    def displacement(self) -> float:
        """How far the contact point moved (m)."""
        return float(np.linalg.norm(self.displaced - self.design))


def deformed_structure(model: "StructuralModel", result: "FEAResult", present_bars) -> DeformedStructure:
    """Wrap a full (``full=True``) feasible analysis of the partial structure ``present_bars`` (bar ids)."""
    if not result.feasible or result.displacements is None:
        raise StructureError(f"no deformed geometry of an infeasible partial structure: {result.reason}")
    chains = model.chains()
    u = result.displacements
    bars = {}
    for b in present_bars:
        ch = chains[model.bar_index[int(b)]]
        d = u[ch.nodes]
        if np.isnan(d).any():
            raise StructureError(f"bar {b}: its nodes are not in the analysed partial structure")
        bars[int(b)] = DeformedBar(chain=ch, node_points=model.mesh.points[ch.nodes].copy(),
                                   node_displacements=d[:, :3].copy(), node_rotations=d[:, 3:].copy())
    return DeformedStructure(model=model, result=result, bars=bars)
