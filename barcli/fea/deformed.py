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

    @property
    def nodal_displacements(self) -> Optional[np.ndarray]:
        """(n_nodes, 6) m, rad: every mesh node's translation and rotation (NaN off the partial structure)."""
        return self.result.displacements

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
        db = self._bar(bar)
        p = np.asarray(points, dtype=float)
        one = p.ndim == 1
        out = axis_operator(self.model.mesh, db.chain, np.atleast_2d(p), interpolation).apply_chain(db)
        return out[0] if one else out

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
    """Wrap a full (``full=True``) feasible analysis of the partial structure ``present_bars`` (bar ids).

    One gather of every chain's nodal values, then per bar row slices of it (C-contiguous, like copies):
    no per-bar numpy gathers, which were most of the cost for structures of hundreds of bars.
    """
    if not result.feasible or result.displacements is None:
        raise StructureError(f"no deformed geometry of an infeasible partial structure: {result.reason}")
    ch = model.chain_nodes()
    d = result.displacements[ch.nodes]
    trans, rot = np.ascontiguousarray(d[:, :3]), np.ascontiguousarray(d[:, 3:])
    missing = np.add.reduceat(np.isnan(d).any(axis=1), ch.starts[:-1]) if len(d) else np.zeros(0, dtype=int)
    bars = {}
    for b in present_bars:
        k = model.bar_index[int(b)]
        if missing[k]:
            raise StructureError(f"bar {b}: its nodes are not in the analysed partial structure")
        i, j = ch.starts[k], ch.starts[k + 1]
        bars[int(b)] = DeformedBar(chain=ch.chains[k], node_points=ch.points[i:j], node_displacements=trans[i:j],
                                   node_rotations=rot[i:j])
    return DeformedStructure(model=model, result=result, bars=bars)


@dataclass(frozen=True)
class ChainNodes:
    """Every bar's chain (index = bar index) with their nodes concatenated: bar k owns rows
    ``starts[k]:starts[k + 1]`` of ``nodes`` and of ``points`` (m, design positions, read-only)."""

    chains: list
    nodes: np.ndarray
    starts: np.ndarray
    points: np.ndarray


def chain_nodes(mesh: Mesh, chains: list) -> ChainNodes:
    """The :class:`ChainNodes` of a mesh's bar chains (made once per model)."""
    nodes = np.concatenate([c.nodes for c in chains]) if chains else np.zeros(0, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum([len(c.nodes) for c in chains])]).astype(np.int64)
    points = np.ascontiguousarray(mesh.points[nodes])
    points.flags.writeable = False
    return ChainNodes(chains=list(chains), nodes=nodes, starts=starts, points=points)


@dataclass(frozen=True)
class AxisOperator:
    """The displacement of fixed points on bar axes as an affine map of the mesh's nodal values.

    The interpolated field (module doc) is linear in the translations and rotations of the two
    nodes around each point, plus the segment's own-weight deflection: u_p = sum_k (Dd[p, k] d_k +
    Dr[p, k] theta_k) + c_p over the nodes ``nodes[p]``. Made once for a set of points, it gives their
    displacements in any partial structure with two tensor contractions, for many bars at once.
    """

    nodes: np.ndarray     # (m, 2) mesh node indices around each point
    Dd: np.ndarray        # (m, 2, 3, 3) translation of a node -> displacement of the point
    Dr: np.ndarray        # (m, 2, 3, 3) rotation (rad) of a node -> displacement of the point (m)
    c: np.ndarray         # (m, 3) m, the segment's own-weight deflection at the point

    def apply(self, displacements: np.ndarray) -> np.ndarray:
        """(m, 3) m from the mesh's (n_nodes, 6) nodal displacements (an analysis result's)."""
        u = displacements[self.nodes]                              # (m, 2, 6)
        return (np.einsum("mkab,mkb->ma", self.Dd, u[..., :3]) + np.einsum("mkab,mkb->ma", self.Dr, u[..., 3:])
                + self.c)

    def apply_chain(self, db: DeformedBar) -> np.ndarray:
        """(m, 3) m from one bar's own nodal values."""
        k = np.searchsorted(np.sort(db.chain.nodes), self.nodes)
        k = np.argsort(db.chain.nodes)[k]                          # chain position of each node
        d, r = db.node_displacements[k], db.node_rotations[k]
        return np.einsum("mkab,mkb->ma", self.Dd, d) + np.einsum("mkab,mkb->ma", self.Dr, r) + self.c

    def rows(self, mask: np.ndarray) -> "AxisOperator":
        """The operator of the points ``mask`` selects."""
        return AxisOperator(self.nodes[mask], self.Dd[mask], self.Dr[mask], self.c[mask])

    @staticmethod
    def stack(ops: "list[AxisOperator]") -> "AxisOperator":
        """One operator for the points of several, rows in order."""
        return AxisOperator(*(np.concatenate([getattr(o, f) for o in ops]) for f in ("nodes", "Dd", "Dr", "c")))


def _skew(v: np.ndarray) -> np.ndarray:
    """(m, 3, 3) [v]x, so that [v]x w = v x w."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return S


def axis_operator(mesh: Mesh, chain: BarChain, points: np.ndarray,
                  interpolation: Interpolation = "hermite") -> AxisOperator:
    """The :class:`AxisOperator` of ``points`` (m, (m, 3)) on one bar's axis (its mesh node chain).

    Points are projected onto the bar's design axis; beyond the chain's end nodes the bar moves
    rigidly with the end node (d + theta x offset); between two nodes the field is linear
    (``"linear"``) or the Euler-Bernoulli field of the segment (``"hermite"``, module doc).
    """
    if interpolation not in ("linear", "hermite"):
        raise ValueError("interpolation must be 'linear' or 'hermite'")
    p = np.atleast_2d(np.asarray(points, dtype=float))
    m = len(p)
    ch = chain
    s = (p - ch.origin) @ ch.axis
    nodes = np.zeros((m, 2), dtype=np.int64)
    Dd = np.zeros((m, 2, 3, 3))
    Dr = np.zeros((m, 2, 3, 3))
    c = np.zeros((m, 3))
    before, after = s < ch.s[0], s > ch.s[-1]
    for mask, i in ((before, 0), (after, -1)):     # rigid overhang beyond an end node
        if mask.any():
            off = (s[mask] - ch.s[i])[:, None] * ch.axis[None, :]
            nodes[mask] = ch.nodes[i]
            Dd[mask, 0] = np.eye(3)
            Dr[mask, 0] = -_skew(off)                # theta x off = -[off]x theta
    inside = ~(before | after)
    if inside.any():
        si = s[inside]
        seg = np.clip(np.searchsorted(ch.s, si, side="right") - 1, 0, len(ch.s) - 2)
        if interpolation == "linear":
            L = ch.s[seg + 1] - ch.s[seg]
            xi = np.where(L > 0, (si - ch.s[seg]) / np.where(L > 0, L, 1.0), 0.0)
            nodes[inside] = np.stack([ch.nodes[seg], ch.nodes[seg + 1]], axis=1)
            Dd[inside, 0] = (1 - xi)[:, None, None] * np.eye(3)
            Dd[inside, 1] = xi[:, None, None] * np.eye(3)
        else:
            nodes[inside], Dd[inside], Dr[inside], c[inside] = _hermite_blocks(mesh, ch, seg, si)
    return AxisOperator(nodes, Dd, Dr, c)


def _hermite_blocks(mesh: Mesh, ch: BarChain, seg: np.ndarray, s: np.ndarray):
    """Nodes and blocks of each point's segment field: cubic Hermite on the nodal values (local y:
    dv/dx = rz; local z: dw/dx = -ry, element.py's sign convention), linear axial, plus the
    clamped-clamped deflection of the segment's own weight (module doc)."""
    e = ch.elements[seg]
    i_node = np.where(ch.flipped[seg], seg + 1, seg)         # chain positions of the element's node i / j
    j_node = np.where(ch.flipped[seg], seg, seg + 1)
    pi, pj = mesh.points[mesh.ends[e, 0]], mesh.points[mesh.ends[e, 1]]
    R, L = local_axes(pi, pj)                                  # rows: local x, y, z
    xi = np.clip((s - ch.s[i_node]) / (ch.s[j_node] - ch.s[i_node]), 0.0, 1.0)
    A, Iy, Iz, _, E, _ = mesh.props[e].T
    n1, n2 = 1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3)
    n3, n4 = 3 * xi**2 - 2 * xi**3, L * (xi**3 - xi**2)
    m = len(s)
    Ld = np.zeros((m, 2, 3, 3))     # local: loc = Ld R d + Lr R theta (+ own weight)
    Lr = np.zeros((m, 2, 3, 3))
    Ld[:, 0, 0, 0], Ld[:, 0, 1, 1], Ld[:, 0, 2, 2] = 1 - xi, n1, n1
    Ld[:, 1, 0, 0], Ld[:, 1, 1, 1], Ld[:, 1, 2, 2] = xi, n3, n3
    Lr[:, 0, 1, 2], Lr[:, 0, 2, 1] = n2, -n2
    Lr[:, 1, 1, 2], Lr[:, 1, 2, 1] = n4, -n4
    Rt = np.swapaxes(R, 1, 2)
    Dd = np.einsum("mab,mkbc,mcd->mkad", Rt, Ld, R)
    Dr = np.einsum("mab,mkbc,mcd->mkad", Rt, Lr, R)
    q = np.einsum("nij,j->ni", R, GRAVITY_DIR) * mesh.weight[e][:, None]   # N/m, local
    bubble = L**4 * xi**2 * (1 - xi) ** 2 / 24.0
    loc = np.stack([q[:, 0] * L**2 * xi * (1 - xi) / (2 * E * A), q[:, 1] * bubble / (E * Iz),
                    q[:, 2] * bubble / (E * Iy)], axis=1)
    nodes = np.stack([ch.nodes[i_node], ch.nodes[j_node]], axis=1)
    return nodes, Dd, Dr, np.einsum("nji,nj->ni", R, loc)
