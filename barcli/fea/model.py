"""StructuralModel: precomputed frame FEA of a network's partial structures under self-weight.

Everything that does not depend on the partial structure (element stiffness matrices in
global axes, consistent self-weight loads, DOF index arrays, the bar contact graph) is
computed once in ``from_network``; ``analyze`` only selects, assembles sparse and solves.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, Literal, Optional, Sequence

import numpy as np
import scipy.sparse as sp

from ..errors import StructureError
from ..model import BarNetwork
from .element import consistent_udl, global_stiffness
from .mesh import CONNECTOR, GROUND, SEGMENT, Mesh, build_mesh
from .condense import condense
from .solver import NotPositiveDefinite, make_solver

if TYPE_CHECKING:
    from .deformed import AxisOperator, DeformedStructure

GRAVITY_DIR = np.array([0.0, 0.0, -1.0])
CACHE_LIMIT = 200_000  # cached max displacements (per set of bars) before the cache starts afresh
DEFORMED_CACHE = 256   # deformed shapes kept (least recently used go first) for designs of up to 100 bars;
# fewer for larger ones (a shape is ~0.7 MB at 1000 bars): 25600 / bars, at least 16


@dataclass
class FEAResult:
    """Outcome of one partial-structure analysis (SI: m, rad, N).

    ``max_displacement`` is the largest norm of a node's x, y, z translation, at mesh node
    ``node`` (``point``, m), on bar ``element`` (a bar id). Infeasible structures (floating
    parts, mechanisms) have ``feasible=False``, a ``reason`` and ``max_displacement=inf``.
    """

    feasible: bool
    max_displacement: float = float("inf")
    node: int = -1
    element: int = -1
    reason: str = ""
    point: Optional[tuple[float, float, float]] = None
    displacements: Optional[np.ndarray] = None   # (n_nodes, 6) m/rad; NaN where the node is absent
    reactions: Optional[np.ndarray] = None       # (n_nodes, 6) N / N m at fixed nodes, 0 elsewhere
    floating: tuple[int, ...] = ()                # bar ids not connected to a support
    n_dof: int = 0
    design_node: Optional[int] = None             # extrusion: the design's node id of ``node``

    def as_dict(self) -> dict:
        """JSON-ready summary (no arrays)."""
        return {"feasible": self.feasible,
                "max_displacement_m": self.max_displacement if np.isfinite(self.max_displacement) else None,
                "node": self.node if self.node >= 0 else None,
                "element": self.element if self.element >= 0 else None,
                "design_node": self.design_node,
                "point": list(self.point) if self.point is not None else None,
                "reason": self.reason, "floating": list(self.floating)}


@dataclass
class Stats:
    """Counters of the work a model did (for the plan's statistics)."""

    analyses: int = 0
    checks: int = 0
    cache_hits: int = 0
    time: float = 0.0  # s spent in analyze

    def as_dict(self) -> dict:
        return {"analyses": self.analyses, "checks": self.checks, "cache_hits": self.cache_hits, "time": self.time}


@dataclass
class StructuralModel:
    """Frame FEA of the partial structures of one network.

    ``connectors``: which joint connectors a partial structure contains: ``"both"`` (default,
    a connector exists once both of its bars are built) or ``"either"`` (coop_assembly's
    reference: a connector comes with whichever of its bars is built first, dangling from it).
    One model reuses one factorisation workspace: use one model per thread or process.
    """

    mesh: Mesh
    connectors: str = "both"
    backend: str = "auto"
    max_degree: int = 3
    stats: Stats = field(default_factory=Stats)
    _chains: Optional[list] = field(default=None, init=False, repr=False)
    _chain_nodes: Optional[object] = field(default=None, init=False, repr=False)
    _deformed: OrderedDict = field(default_factory=OrderedDict, init=False, repr=False)
    _additions: Optional[object] = field(default=None, init=False, repr=False)

    # -- construction ------------------------------------------------------------------
    @classmethod
    def from_network(cls, network: BarNetwork, connectors: Literal["both", "either"] = "both",
                     backend: str = "auto", max_degree: int = 3) -> "StructuralModel":
        """Precompute the model of ``network`` (any units; converted to metres).

        ``backend``: linear solver, ``"auto"`` (fastest available), ``"cholmod"`` or ``"superlu"``.
        ``max_degree``: nodes with at most this many elements (0-3) are condensed out ahead of time.
        """
        if connectors not in ("both", "either"):
            raise ValueError("connectors must be 'both' or 'either'")
        return cls.from_mesh(build_mesh(network), connectors=connectors, backend=backend, max_degree=max_degree)

    @classmethod
    def from_mesh(cls, mesh: Mesh, connectors: Literal["both", "either"] = "both",
                  backend: str = "auto", max_degree: int = 3) -> "StructuralModel":
        """Precompute the model of a ready frame mesh (e.g. one built by hand, with any section values)."""
        if not 0 <= max_degree <= 3:
            raise ValueError("max_degree must be 0..3")
        m = cls(mesh=mesh, connectors=connectors, backend=backend, max_degree=max_degree)
        m._precompute()
        return m

    def _precompute(self) -> None:
        mesh = self.mesh
        p, q = mesh.points[mesh.ends[:, 0]], mesh.points[mesh.ends[:, 1]]
        A, Iy, Iz, J, E, G = mesh.props.T
        self.ke = global_stiffness(p, q, A, Iy, Iz, J, E, G)                      # (ne,12,12)
        self.fe = consistent_udl(p, q, mesh.weight[:, None] * GRAVITY_DIR[None, :])  # (ne,12)
        dof = (6 * mesh.ends[:, :, None] + np.arange(6)[None, None, :]).reshape(-1, 12)  # (ne,12)
        self.edof = dof
        nb = len(mesh.bar_ids)
        self.n_bars = nb
        self.bar_index = {int(b): k for k, b in enumerate(mesh.bar_ids)}
        # owner bars of each element, with the ground pseudo-bar at index nb
        own = mesh.owner.copy()
        own[own < 0] = nb
        self.own = own
        # bar contact graph: bars joined by a connector, or whose own segments share a node
        # (extrusion, zero-gap joints); and grounded bars (a segment or ground connector at a fixed node)
        pairs = set()
        node_bars: list[set[int]] = [set() for _ in range(mesh.n_nodes)]   # every owner, for reporting
        seg_bars: list[set[int]] = [set() for _ in range(mesh.n_nodes)]    # bars whose segments touch the node
        grounded = np.zeros(nb, dtype=bool)
        for e in range(mesh.n_elements):
            k0, k1 = (int(k) for k in mesh.owner[e])
            kind = mesh.kind[e]
            if kind == CONNECTOR:
                pairs.add((min(k0, k1), max(k0, k1)))
            for n in mesh.ends[e]:
                node_bars[n].update(k for k in (k0, k1) if k >= 0)
                if kind == SEGMENT:
                    seg_bars[n].add(k0)
            if mesh.fixed[mesh.ends[e]].any():
                if kind in (SEGMENT, GROUND):
                    grounded[k0] = True
                elif self.connectors == "either":   # a connector at a support comes with either bar
                    grounded[[k0, k1]] = True
        self.node_bars = [tuple(sorted(x)) for x in node_bars]
        for x in seg_bars:
            x = sorted(x)
            for i in range(len(x)):
                for j in range(i + 1, len(x)):
                    pairs.add((x[i], x[j]))
        self.adj: list[list[int]] = [[] for _ in range(nb)]
        for a, b in sorted(pairs):
            if a != b:
                self.adj[a].append(b)
                self.adj[b].append(a)
        self.grounded = grounded
        self.gbits = sum(1 << int(k) for k in np.flatnonzero(grounded))
        self.adj_bits = [sum(1 << int(j) for j in nbrs) for nbrs in self.adj]
        # exact static condensation of low-degree nodes (see condense.py), then the reduced
        # numbering: 6 DOFs per node that is neither fixed nor condensed
        self.cond = cond = condense(mesh, self.ke, self.fe, own, self.connectors, self.max_degree)
        nn = mesh.n_nodes
        is_m = np.zeros(nn, dtype=bool)
        is_m[cond.m_nodes] = True
        free_nodes = np.flatnonzero(~mesh.fixed & ~is_m)
        self.free_nodes = free_nodes
        red_node = np.full(nn + 1, -1, dtype=np.int64)        # index nn: padding
        red_node[free_nodes] = np.arange(len(free_nodes))
        pn = np.where(cond.pnodes < 0, nn, cond.pnodes)
        self.pnodes_z = pn
        rn = red_node[pn]                                      # (np, 3)
        pdof = np.where(rn[:, :, None] >= 0, 6 * rn[:, :, None] + np.arange(6), -1).reshape(-1, 18)
        self.pdof = pdof
        npe = len(pdof)
        nk = cond.n_kept
        n = 6 * len(free_nodes)
        d12 = pdof[:nk, :12]
        d18 = pdof[nk:]
        r = np.concatenate([np.repeat(d12, 12, axis=1).ravel(), np.repeat(d18, 18, axis=1).ravel()])
        c = np.concatenate([np.tile(d12, (1, 12)).ravel(), np.tile(d18, (1, 18)).ravel()])
        v = np.concatenate([self.ke[cond.kept].reshape(-1), cond.vk.reshape(-1)])
        e = np.concatenate([np.repeat(np.arange(nk), 144), np.repeat(np.arange(nk, npe), 324)])
        keep = (r >= 0) & (c >= 0) & (v != 0.0)
        self.solver = make_solver(self.backend, n, r[keep], c[keep], v[keep], e[keep], npe)
        del r, c, v, e, keep
        rf = np.concatenate([d12.ravel(), d18.ravel()])
        vf = np.concatenate([self.fe[cond.kept].ravel(), cond.vf.ravel()])
        ef = np.concatenate([np.repeat(np.arange(nk), 12), np.repeat(np.arange(nk, npe), 18)])
        k = (rf >= 0) & (vf != 0.0)
        self.loads = sp.csr_matrix((vf[k], (rf[k], ef[k])), shape=(n, npe))
        rn_f = rn.ravel()
        en = np.repeat(np.arange(npe), 3)
        k = rn_f >= 0
        self.incidence = sp.csr_matrix((np.ones(int(k.sum())), (rn_f[k], en[k])), shape=(len(free_nodes), npe))
        self._stack = sp.vstack([self.solver.W, self.loads, self.incidence]).tocsr()
        self._nv = self.solver.W.shape[0]
        self._nf = self._nv + n
        self.var_nodes = pn[cond.n_kept:]
        # recovery u_m = G u_N + g of every variant as one sparse (6 nv x n) matrix on the reduced DOFs
        vd = pdof[cond.n_kept:]                               # (nv, 18) reduced DOFs of each variant's N
        rows = np.repeat(np.arange(6 * len(vd)).reshape(-1, 6, 1), 18, axis=2)
        cols = np.repeat(vd[:, None, :], 6, axis=1)
        k = (cols >= 0) & (cond.var_G != 0.0)
        self._recover = sp.csr_matrix((cond.var_G[k], (rows[k], cols[k])), shape=(6 * len(vd), n))
        self.var_target = cond.m_nodes[cond.var_m]            # (nv,) node each variant recovers
        self._cache: dict[frozenset, float] = {}

    # -- queries -----------------------------------------------------------------------
    def _bar_mask(self, elements: Iterable[int]) -> np.ndarray:
        present = np.zeros(self.n_bars + 1, dtype=bool)
        idx = self.bar_index
        try:
            present[[idx[int(b)] for b in elements]] = True
        except KeyError as e:
            raise StructureError(f"no bar with id {e.args[0]} in the design") from None
        return present

    def _floating(self, present: np.ndarray) -> list[int]:
        """Bar indices present but not connected to a grounded present bar (through present bars).

        Breadth-first search on Python-int bitsets of the bar contact graph (a few microseconds).
        """
        pbits = int.from_bytes(np.packbits(present[:self.n_bars], bitorder="little").tobytes(), "little")
        reach = frontier = pbits & self.gbits
        adj = self.adj_bits
        while frontier:
            nxt = 0
            f = frontier
            while f:
                low = f & -f
                nxt |= adj[low.bit_length() - 1]
                f ^= low
            frontier = nxt & pbits & ~reach
            reach |= frontier
        rest = pbits & ~reach
        out = []
        while rest:
            low = rest & -rest
            out.append(low.bit_length() - 1)
            rest ^= low
        return out

    def element_mask(self, present: np.ndarray) -> np.ndarray:
        """Mesh elements contained in the partial structure given by a bar presence mask (n_bars + 1)."""
        pr = present.copy()
        pr[self.n_bars] = self.connectors == "both"   # ground pseudo-bar
        a, b = pr[self.own[:, 0]], pr[self.own[:, 1]]
        return a & b if self.connectors == "both" else a | b

    def analyze(self, elements: Iterable[int], full: bool = False, nodal_loads: Optional[np.ndarray] = None,
                self_weight: bool = True, direct: bool = False) -> FEAResult:
        """Linear-elastic analysis of the partial structure made of bar ids ``elements``, under self-weight.

        ``full=True`` also returns nodal displacements and support reactions. ``nodal_loads``
        (n_nodes, 6; N and N m, global axes) adds point loads and, like ``self_weight=False`` or
        ``direct=True``, takes the direct path: plain sparse assembly of the partial structure and
        SuperLU with iterative refinement, which is slower, serves as the independent check of the
        fast path and is the accurate one on ill-conditioned designs (the fast path's precomputed
        condensation carries ~1e-5 of relative error there; see ``deformed``).
        """
        t0 = time.perf_counter()
        try:
            if nodal_loads is not None or not self_weight or direct:
                return self._analyze_direct(elements, full, nodal_loads, self_weight)
            return self._analyze(elements, full)
        finally:
            self.stats.analyses += 1
            self.stats.time += time.perf_counter() - t0

    def _precheck(self, elements: Iterable[int]) -> tuple[np.ndarray, Optional[FEAResult]]:
        """The bar mask of a partial structure, and its result when no solve is needed (empty, floating)."""
        present = self._bar_mask(elements)
        if not present[:self.n_bars].any():
            return present, FEAResult(True, 0.0, reason="empty structure")
        floating = self._floating(present)
        if floating:
            ids = tuple(int(self.mesh.bar_ids[k]) for k in floating)
            return present, FEAResult(False, reason="floating bars " + ", ".join(map(str, ids)) +
                                      " (not connected to a support)", floating=ids)
        return present, None

    def _analyze(self, elements: Iterable[int], full: bool) -> FEAResult:
        mesh = self.mesh
        present, verdict = self._precheck(elements)
        if verdict is not None:
            return verdict
        emask = self.element_mask(present)
        pmask = self.cond.pseudo_mask(emask)
        pf = pmask.astype(float)
        allv = self._stack @ pf                          # [K values; loads; node incidence] in one mat-vec
        vals, f, inc = allv[:self._nv], allv[self._nv:self._nf], allv[self._nf:]
        active = inc > 0.0                               # reduced nodes touched by a present element
        absent = np.repeat(~active, 6)
        n_dof = int(6 * active.sum())
        try:
            u = self.solver.solve(pf, absent, f, values=vals)
        except NotPositiveDefinite as e:
            return FEAResult(False, reason=f"mechanism: stiffness matrix not positive definite ({e})", n_dof=n_dof)
        if not np.all(np.isfinite(u)):
            return FEAResult(False, reason="mechanism: stiffness matrix is singular", n_dof=n_dof)
        un = self._node_displacements(u, pmask)
        t = un[:, :3]
        norms = np.einsum("ij,ij->i", t, t)
        node = int(np.argmax(norms))
        out = FEAResult(True, float(np.sqrt(norms[node])), node=node, element=self._bar_of_node(node, present),
                        point=tuple(float(x) for x in mesh.points[node]), n_dof=n_dof,
                        design_node=self._design_node(node))
        if full:
            self._full(out, emask, pmask, active, u, f, present)
        return out

    def _node_displacements(self, u_red: np.ndarray, pmask: np.ndarray) -> np.ndarray:
        """(n_nodes + 1, 6) displacements of every node (0 where absent or fixed; last row: padding)."""
        nn = self.mesh.n_nodes
        un = np.zeros((nn + 1, 6))
        un[self.free_nodes] = u_red.reshape(-1, 6)
        vsel = np.flatnonzero(pmask[self.cond.n_kept:])
        if len(vsel):
            u_var = (self._recover @ u_red).reshape(-1, 6)   # every variant's u_m at once (sparse mat-vec)
            un[self.var_target[vsel]] = u_var[vsel] + self.cond.var_g[vsel]
        return un

    def _analyze_direct(self, elements: Iterable[int], full: bool, nodal_loads: Optional[np.ndarray],
                        self_weight: bool) -> FEAResult:
        """Reference path: assemble the partial structure's free DOFs only, solve with SuperLU."""
        from scipy.sparse.linalg import splu

        mesh = self.mesh
        present, verdict = self._precheck(elements)
        if verdict is not None:
            return verdict
        emask = self.element_mask(present)
        sel = np.flatnonzero(emask)
        nn = mesh.n_nodes
        active = np.zeros(nn, dtype=bool)
        active[mesh.ends[sel].ravel()] = True
        free_node = active & ~mesh.fixed
        free_dof = np.repeat(free_node, 6)
        ndof = int(free_dof.sum())
        red = np.full(6 * nn, -1, dtype=np.int64)
        red[free_dof] = np.arange(ndof)
        f_full = np.zeros(6 * nn)
        if self_weight:
            np.add.at(f_full, self.edof[sel].ravel(), self.fe[sel].ravel())
        if nodal_loads is not None:
            f_full += np.where(np.repeat(active, 6), np.asarray(nodal_loads, float).reshape(-1), 0.0)
        u_red = np.zeros(ndof)
        if ndof:
            d = red[self.edof[sel]]                        # (n_sel, 12)
            r = np.repeat(d, 12, axis=1).ravel()
            c = np.tile(d, (1, 12)).ravel()
            v = self.ke[sel].reshape(-1)
            keep = (r >= 0) & (c >= 0)
            K = sp.csc_matrix((v[keep], (r[keep], c[keep])), shape=(ndof, ndof))
            f = f_full[free_dof]
            try:
                lu = splu(K)
            except RuntimeError as e:  # exactly singular factor
                return FEAResult(False, reason=f"mechanism: singular stiffness ({e})", n_dof=ndof)
            u_red = lu.solve(f)
            for _ in range(2):  # iterative refinement: short segments make K ill-conditioned (1e12-1e13)
                u_red = u_red + lu.solve(f - K @ u_red)
            # normwise backward error (Rigal-Gaches): small for any non-singular K, however ill-conditioned
            res = np.abs(K @ u_red - f).max()
            scale = abs(K).sum(axis=1).max() * np.abs(u_red).max() + np.abs(f).max()
            if not np.all(np.isfinite(u_red)) or res > 1e-10 * max(scale, 1e-300):
                return FEAResult(False, reason="mechanism: stiffness matrix is singular", n_dof=ndof)
        u = np.full((nn, 6), np.nan)
        u[active] = 0.0
        u[free_node] = u_red.reshape(-1, 6)
        norms = np.linalg.norm(np.nan_to_num(u[:, :3]), axis=1)
        node = int(np.argmax(norms))
        out = FEAResult(True, float(norms[node]), node=node, element=self._bar_of_node(node, present),
                        point=tuple(float(x) for x in mesh.points[node]), n_dof=ndof,
                        design_node=self._design_node(node))
        if full:
            out.displacements = u
            uz = np.nan_to_num(u).ravel()
            ku = np.zeros(6 * nn)
            np.add.at(ku, self.edof[sel].ravel(), np.einsum("nij,nj->ni", self.ke[sel], uz[self.edof[sel]]).ravel())
            rr = ku - f_full
            rr[~np.repeat(mesh.fixed & active, 6)] = 0.0
            out.reactions = rr.reshape(nn, 6)
        return out

    def _full(self, out: FEAResult, emask: np.ndarray, pmask: np.ndarray, active_red: np.ndarray,
              u_red: np.ndarray, f_red: np.ndarray, present: np.ndarray) -> None:
        """Refine the solution, fill nodal displacements and support reactions (R = K u - f at fixed DOFs)."""
        mesh = self.mesh
        nn = mesh.n_nodes
        nk = self.cond.n_kept
        ksel = np.flatnonzero(pmask[:nk])
        vsel = np.flatnonzero(pmask[nk:])
        kdof = self.pdof[ksel, :12]
        vdof = self.pdof[nk + vsel]
        ke = self.ke[self.cond.kept[ksel]]
        vk = self.cond.vk[vsel]
        n = len(u_red)
        act = np.repeat(active_red, 6)
        for _ in range(2):  # iterative refinement (short segments make K ill-conditioned)
            ue = np.append(u_red, 0.0)
            ku = np.zeros(n + 1)
            np.add.at(ku, kdof.ravel(), np.einsum("nij,nj->ni", ke, ue[kdof]).ravel())
            np.add.at(ku, vdof.ravel(), np.einsum("nij,nj->ni", vk, ue[vdof]).ravel())
            r = np.where(act, f_red - ku[:n], 0.0)
            u_red = u_red + self.solver.resolve(r)
        un = self._node_displacements(u_red, pmask)[:nn]
        sel = np.flatnonzero(emask)
        active = np.zeros(nn, dtype=bool)
        active[mesh.ends[sel].ravel()] = True
        uu = np.full((nn, 6), np.nan)
        uu[active] = un[active]
        out.displacements = uu
        ku = np.zeros(6 * nn)
        ue = un.ravel()
        np.add.at(ku, self.edof[sel].ravel(),
                  (np.einsum("nij,nj->ni", self.ke[sel], ue[self.edof[sel]]) - self.fe[sel]).ravel())
        ku[~np.repeat(mesh.fixed & active, 6)] = 0.0
        out.reactions = ku.reshape(nn, 6)
        norms = np.linalg.norm(un[:, :3], axis=1)
        node = int(np.argmax(norms))
        out.max_displacement, out.node = float(norms[node]), node
        out.element = self._bar_of_node(node, present)
        out.point = tuple(float(x) for x in mesh.points[node])
        out.design_node = self._design_node(node)

    def _design_node(self, node: int) -> Optional[int]:
        nid = int(self.mesh.node_ids[node])
        return nid if nid >= 0 else None

    def _bar_of_node(self, node: int, present: np.ndarray) -> int:
        k = int(self.mesh.node_bar[node])
        if k >= 0 and present[k]:
            return int(self.mesh.bar_ids[k])
        for k in self.node_bars[node]:
            if present[k]:
                return int(self.mesh.bar_ids[k])
        return int(self.mesh.bar_ids[k]) if k >= 0 else -1

    def chains(self) -> list:
        """The node chain along every bar's axis (:class:`barcli.fea.deformed.BarChain`, index = bar index)."""
        if self._chains is None:
            from .deformed import bar_chains

            self._chains = bar_chains(self.mesh)
        return self._chains

    def chain_nodes(self):
        """Every bar's chain with the nodes of all chains concatenated (:class:`barcli.fea.deformed.ChainNodes`)."""
        if self._chain_nodes is None:
            from .deformed import chain_nodes

            self._chain_nodes = chain_nodes(self.mesh, self.chains())
        return self._chain_nodes

    def chain_points(self, bar: int) -> np.ndarray:
        """(n, 3) m: design positions of the mesh nodes on ``bar``'s axis, from its start to its end."""
        return self.mesh.points[self.chains()[self.bar_index[int(bar)]].nodes]

    def axis_operator(self, points_of_bars, interpolation: str = "hermite") -> "AxisOperator":
        """The displacement operator (:class:`barcli.fea.deformed.AxisOperator`) of points on bar axes:
        ``points_of_bars`` is a sequence of (bar id, (m, 3) points, m); rows follow it in order. Its
        ``apply(shape.nodal_displacements)`` gives their displacements in any partial structure."""
        from .deformed import AxisOperator, axis_operator

        chains = self.chains()
        return AxisOperator.stack([axis_operator(self.mesh, chains[self.bar_index[int(b)]], np.asarray(P, float),
                                                 interpolation) for b, P in points_of_bars])

    def deformed(self, elements: Iterable[int]) -> "DeformedStructure":
        """Deformed geometry (m) of the partial structure made of bar ids ``elements`` under self-weight.

        Solved on the direct path (``analyze(direct=True)``): accurate to ~1e-13 m where the fast
        path is off by up to ~1e-9 m (tet_arch), which matters to a fit-up gap checked at 1e-9 m.
        Raises StructureError when the partial structure is infeasible (floating part, mechanism).
        Cached per set of bars (the last ``DEFORMED_CACHE`` sets, fewer past 100 bars): the planner's
        deformed collision bodies, the fit-up gaps and the displacements near the robot ask for the
        same partial structures; the shape is shared, read it only. ``bars`` lists the bars in id order.
        """
        key = frozenset(int(b) for b in elements)
        hit = self._deformed.get(key)
        if hit is not None:
            self._deformed.move_to_end(key)
            if isinstance(hit, StructureError):
                raise StructureError(hit.message, where=hit.where)
            return hit
        try:
            out = self._deformed_afresh(sorted(key))
        except StructureError as e:
            out = e
        self._deformed[key] = out
        if len(self._deformed) > max(16, min(DEFORMED_CACHE, DEFORMED_CACHE * 100 // max(self.n_bars, 1))):
            self._deformed.popitem(last=False)
        if isinstance(out, StructureError):
            raise StructureError(out.message, where=out.where)
        return out

    def _deformed_afresh(self, ids: list[int]) -> "DeformedStructure":
        from .deformed import DeformedStructure, deformed_structure

        res = self.analyze(ids, full=True, direct=True)
        if res.feasible and res.displacements is None:     # empty structure: nothing is displaced
            return DeformedStructure(model=self, result=res, bars={})
        return deformed_structure(self, res, ids)

    def additions(self, built: Iterable[int], candidates: Sequence[int]) -> dict[int, Optional[float]]:
        """Bar id -> estimated max nodal translation (m) of ``built`` plus that one bar, for every
        candidate from one factorisation of ``built`` (:mod:`barcli.fea.incremental`); None where the
        estimate does not decide (floating parts, a mechanism or nearly one: ``analyze`` does).
        Estimates differ from ``analyze`` by up to ~1e-10 relative on well-conditioned frames."""
        if self._additions is None:
            from .incremental import Additions

            self._additions = Additions(self)
        t0 = time.perf_counter()
        try:
            return self._additions.max_displacements(built, candidates)
        finally:
            self.stats.time += time.perf_counter() - t0

    def max_displacement(self, elements: Iterable[int]) -> float:
        """Max nodal translation (m) of a partial structure, inf if infeasible; cached per set of bars."""
        key = frozenset(int(b) for b in elements)
        hit = self._cache.get(key)
        if hit is not None:
            self.stats.cache_hits += 1
            return hit
        res = self.analyze(key)
        d = res.max_displacement if res.feasible else float("inf")
        if len(self._cache) >= CACHE_LIMIT:   # bound the memory of very long searches
            self._cache.clear()
        self._cache[key] = d
        return d

    def floating(self, elements: Iterable[int]) -> tuple[int, ...]:
        """Bar ids of a partial structure not connected to a support (empty: every part is grounded)."""
        present = self._bar_mask(elements)
        return tuple(int(self.mesh.bar_ids[k]) for k in self._floating(present))

    def history(self, sequence: Iterable[int]) -> list[FEAResult]:
        """Analysis of the partial structure after every step of a construction sequence (bar ids)."""
        seq = [int(b) for b in sequence]
        return [self.analyze(seq[:k + 1]) for k in range(len(seq))]

    def within_tolerance(self, elements: Iterable[int], tolerance: float) -> bool:
        """True when the partial structure is feasible and its max translation is <= ``tolerance`` (m)."""
        self.stats.checks += 1
        return self.max_displacement(elements) <= tolerance

    def total_weight(self, elements: Iterable[int]) -> float:
        """Total self-weight (N) of the mesh elements in a partial structure."""
        sel = self.element_mask(self._bar_mask(elements))
        mesh = self.mesh
        L = np.linalg.norm(mesh.points[mesh.ends[sel, 1]] - mesh.points[mesh.ends[sel, 0]], axis=1)
        return float(mesh.weight[sel] @ L)
