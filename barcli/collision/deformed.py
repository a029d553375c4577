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

    def displacement(self, bar: int, points): ...


class DeformingModel(Protocol):
    """A structural model of the design's partial structures (``barcli.fea.StructuralModel``)."""

    def deformed(self, elements) -> DeformedShape: ...


def bar_poses(shape: DeformedShape, network: BarNetwork, stations: int = STATIONS) -> dict[int, BarPose]:
    """The ``BarPose`` of every bar of a deformed partial structure (see the module doc): per bar one
    displacement query of its ``stations`` axis stations, mesh nodes and joint contact points."""
    net = network.in_metres()
    contacts: dict[int, list[tuple[int, np.ndarray]]] = {}
    for j, jt in enumerate(net.joints):
        for side in (0, 1):
            if jt.bars[side] in shape.bars:
                contacts.setdefault(jt.bars[side], []).append((j, np.asarray(jt.points[side], float)))
    t = np.linspace(0.0, 1.0, stations)[:, None]
    out = {}
    for b, db in shape.bars.items():
        bar = net.bar(b)
        p0, p1 = np.asarray(bar.axis.start, float), np.asarray(bar.axis.end, float)
        own = contacts.get(int(b), [])
        pts = np.vstack([p0 + t * (p1 - p0), np.asarray(db.node_points, float).reshape(-1, 3)]
                        + [p[None, :] for _, p in own])
        u = np.asarray(shape.displacement(b, pts), float)
        moved = pts + u
        n_axis = stations + len(db.node_points)
        axis, curve = moved[:stations], moved[:n_axis]
        a, e = axis[0], axis[-1]
        d = e - a
        Lc = float(np.linalg.norm(d))
        x = d / Lc
        s = np.clip((curve - a) @ x, 0.0, Lc)
        deviation = float(np.linalg.norm(curve - a - np.outer(s, x), axis=1).max())
        seg = np.diff(axis, axis=0)
        sin_tilt = float(np.linalg.norm(np.cross(seg / np.linalg.norm(seg, axis=1)[:, None], x), axis=1).max())
        grow = deviation + max(0.0, 0.5 * (Lc - bar.axis.length)) + bar.radius * sin_tilt
        slack = {j: float(np.linalg.norm(u[n_axis + k])) + grow for k, (j, _) in enumerate(own)}
        out[int(b)] = BarPose(start=a, end=e, grow=grow, joint_slack=slack)
    return out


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
                out = bar_poses(self.model.deformed(sorted(key)), self.network)
            except StructureError:      # infeasible (floating, a mechanism): no deformed shape
                out = None
        if len(self._cache) >= self.cache_limit:
            self._cache.clear()
        self._cache[key] = out
        self.computed += 1
        self.seconds += time.perf_counter() - t0
        return out
