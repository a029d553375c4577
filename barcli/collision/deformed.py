"""Built bars where the FEA of the partial structure puts them: one conservative rigid cylinder per bar.

A built bar sags with its partial structure, so the collision world can stand it on its displaced
chord instead of its design axis (``CollisionWorld.set_built(ids, poses)``). The cylinder is the
design cylinder (radius r, length L) moved onto the chord from the displaced axis start ``a`` to the
displaced axis end ``b`` and grown by ``grow`` (m) in radius and at each end:

    grow = deviation + max(0, (|b - a| - L) / 2) + r sin(tilt)

``deviation``: largest distance of the deformed axis from the chord (``STATIONS`` stations and every
mesh node); ``tilt``: largest angle between the deformed axis (station to station) and the chord (a cross-section of radius r
tilted by it reaches r sin(tilt) past its axis point along the chord). Every point of the deformed
bar lies within r + deviation of the chord line and within L/2 + grow of the chord midpoint along it,
so the grown cylinder contains the deformed bar (up to the stations' spacing: s^2/8 x curvature,
below a micrometre for the benchmark bars; the world rounds ``grow`` up to 0.05 mm anyway).

At a joint the bar moved against the bar joined to it by the displacement of its contact point
(the fit-up gap of that joint) and grew by ``grow``; ``joint_slack`` records both, and the world's
touch-by-design rule lets the depth there grow by that much: the joined bar at its design pose meets
the sagged one deeper by at most that. No other pair gets any allowance.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Mapping, Optional, Protocol

import numpy as np

from ..errors import StructureError
from ..model import BarNetwork

STATIONS = 41  # displaced axis stations per bar


@dataclass(frozen=True)
class BarPose:
    """Where a built bar stands (m): its displaced axis ends, how much its cylinder grows, and the
    extra depth allowed at each of its joints (joint index in ``network.joints`` -> m)."""

    start: np.ndarray
    end: np.ndarray
    grow: float = 0.0
    joint_slack: Mapping[int, float] = field(default_factory=dict)
    memo: dict = field(default_factory=dict, compare=False, repr=False)   # the world's cached body pose


class DeformedShape(Protocol):
    """What :meth:`barcli.fea.StructuralModel.deformed` returns (``barcli.fea.DeformedStructure``):
    ``bars`` maps bar id -> an object with ``node_points`` ((n, 3) m, its mesh nodes)."""

    bars: Mapping[int, object]
    nodal_displacements: np.ndarray     # (n_nodes, 6) m, rad, of the model's mesh


class DeformingModel(Protocol):
    """A structural model of the design's partial structures (``barcli.fea.StructuralModel``)."""

    def deformed(self, elements) -> DeformedShape: ...

    def chain_points(self, bar: int) -> np.ndarray: ...

    def axis_operator(self, points_of_bars): ...


class BarStations:
    """The fixed points of every bar of a design at which its deformed shape is sampled (``STATIONS``
    axis stations, its mesh nodes, its joint contact points) and their displacement operator
    (``barcli.fea.AxisOperator``): made once per design, it turns any partial structure's analysis
    into bar poses with a few array operations over all its bars at once."""

    def __init__(self, model: DeformingModel, network: BarNetwork, stations: int = STATIONS) -> None:
        net = network.in_metres()
        self.stations = int(stations)
        contacts: dict[int, list[tuple[int, np.ndarray]]] = {}
        for j, jt in enumerate(net.joints):
            for side in (0, 1):
                contacts.setdefault(jt.bars[side], []).append((j, np.asarray(jt.points[side], float)))
        t = np.linspace(0.0, 1.0, self.stations)[:, None]
        self.index = {}                          # bar id -> row in the per-bar arrays
        pts, axis_rows, curve_rows, c_rows, c_bar, c_joint = [], [], [], [], [], []
        lengths, radii = [], []
        nodes = {b.id: np.asarray(model.chain_points(b.id), float) for b in net.bars}
        n_curve = self.stations + max(len(v) for v in nodes.values())
        row = 0
        for bar in net.bars:
            b = bar.id
            p0, p1 = np.asarray(bar.axis.start, float), np.asarray(bar.axis.end, float)
            own = contacts.get(b, [])
            P = np.vstack([p0 + t * (p1 - p0), nodes[b]] + [p[None, :] for _, p in own])
            pts.append(P)
            n_axis = self.stations + len(nodes[b])
            axis_rows.append(row + np.arange(self.stations))
            # the stations and mesh nodes, padded with the first station (adds nothing to a maximum)
            curve_rows.append(row + np.r_[np.arange(n_axis), np.zeros(n_curve - n_axis, dtype=np.int64)])
            for i, (j, _) in enumerate(own):
                c_rows.append(row + n_axis + i)
                c_bar.append(len(self.index))
                c_joint.append(j)
            self.index[b] = len(self.index)
            lengths.append(bar.axis.length)
            radii.append(bar.radius)
            row += len(P)
        self.op = model.axis_operator([(bar.id, P) for bar, P in zip(net.bars, pts)])
        self.points = np.vstack(pts)
        self.row_bar = np.concatenate([np.full(len(P), k) for k, P in enumerate(pts)])
        self.axis_rows = np.array(axis_rows)
        self.curve_rows = np.array(curve_rows)
        self.contact_rows, self.contact_bar = np.array(c_rows, dtype=np.int64), np.array(c_bar, dtype=np.int64)
        self.contact_joint = np.array(c_joint, dtype=np.int64)
        self.length, self.radius = np.array(lengths), np.array(radii)

    def poses(self, shape: DeformedShape) -> dict[int, BarPose]:
        """The ``BarPose`` of every bar of a deformed partial structure (see the module doc)."""
        ids = [int(b) for b in shape.bars]
        if not ids:
            return {}
        sel = np.array([self.index[b] for b in ids])
        on = np.zeros(len(self.index), dtype=bool)
        on[sel] = True
        rows = on[self.row_bar]
        u = np.zeros_like(self.points)
        u[rows] = self.op.rows(rows).apply(shape.nodal_displacements)
        moved = self.points + u
        axis = moved[self.axis_rows[sel]]                      # (n, stations, 3)
        curve = moved[self.curve_rows[sel]]                    # (n, k, 3)
        a, e = axis[:, 0], axis[:, -1]
        d = e - a
        Lc = np.linalg.norm(d, axis=1)
        x = d / Lc[:, None]
        rel = curve - a[:, None]
        s = np.clip(np.einsum("nkc,nc->nk", rel, x), 0.0, Lc[:, None])
        deviation = np.linalg.norm(rel - s[..., None] * x[:, None], axis=2).max(axis=1)
        seg = np.diff(axis, axis=1)
        seg /= np.linalg.norm(seg, axis=2)[..., None]
        sin_tilt = np.linalg.norm(np.cross(seg, x[:, None]), axis=2).max(axis=1)
        grow = deviation + np.maximum(0.0, 0.5 * (Lc - self.length[sel])) + self.radius[sel] * sin_tilt
        at = {int(k): i for i, k in enumerate(sel)}
        slack: dict[int, dict[int, float]] = {b: {} for b in ids}
        cm = on[self.contact_bar]
        moves = np.linalg.norm(u[self.contact_rows[cm]], axis=1)
        for bk, j, mv in zip(self.contact_bar[cm], self.contact_joint[cm], moves):
            i = at[int(bk)]
            slack[ids[i]][int(j)] = float(mv) + float(grow[i])
        return {b: BarPose(start=a[i], end=e[i], grow=float(grow[i]), joint_slack=slack[b]) for i, b in enumerate(ids)}


class DeformedPoses:
    """Built-bar poses per partial structure from a structural model, cached per set of bars.

    ``poses(built)`` is None for an empty or infeasible partial structure (no deformed shape: the
    bars stand at their design poses). ``computed`` counts FEA runs, ``seconds`` their time.
    """

    def __init__(self, model: DeformingModel, network: BarNetwork, cache_limit: int = 20000) -> None:
        self.model = model
        self.network = network.in_metres()
        self.cache_limit = int(cache_limit)
        self._cache: dict[frozenset, Optional[dict[int, BarPose]]] = {}
        self._stations: Optional[BarStations] = None
        self.computed = 0
        self.seconds = 0.0

    def __call__(self, built) -> Optional[dict[int, BarPose]]:
        key = built if isinstance(built, frozenset) else frozenset(int(b) for b in built)
        hit = self._cache.get(key, False)
        if hit is not False:
            return hit
        t0 = time.perf_counter()
        out: Optional[dict[int, BarPose]] = None
        if key:
            try:
                shape = self.model.deformed(sorted(key))
                if self._stations is None:
                    self._stations = BarStations(self.model, self.network)
                out = self._stations.poses(shape)
            except StructureError:      # infeasible (floating, a mechanism): no deformed shape
                out = None
        if len(self._cache) >= self.cache_limit:
            self._cache.clear()
        self._cache[key] = out
        self.computed += 1
        self.seconds += time.perf_counter() - t0
        return out
