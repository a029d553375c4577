"""Built bars where the FEA of the partial structure puts them: one conservative rigid cylinder per bar.

A built bar sags with its partial structure, so the collision world can stand it on its displaced
chord instead of its design axis (``CollisionWorld.set_built(ids, poses)``). The cylinder is the
design cylinder (radius r, length L) moved onto the chord from the displaced axis start ``a`` to the
displaced axis end ``b`` and grown by ``grow`` (m) in radius and at each end:

    grow = deviation + max(0, (|b - a| - L) / 2) + r sin(tilt)

``deviation``: largest distance of the deformed axis from the chord (41 stations and every mesh
node); ``tilt``: largest angle between the deformed axis and the chord (a cross-section of radius r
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


@dataclass(frozen=True)
class BarPose:
    """Where a built bar stands (m): its displaced axis ends, how much its cylinder grows, and the
    extra depth allowed at each of its joints (joint index in ``network.joints`` -> m)."""

    start: np.ndarray
    end: np.ndarray
    grow: float = 0.0
    joint_slack: Mapping[int, float] = field(default_factory=dict)


class DeformedShape(Protocol):
    """What :meth:`barcli.fea.StructuralModel.deformed` returns (``barcli.fea.DeformedStructure``)."""

    bars: Mapping[int, object]

    def chord(self, bar: int): ...

    def displacement(self, bar: int, points): ...


class DeformingModel(Protocol):
    """A structural model of the design's partial structures (``barcli.fea.StructuralModel``)."""

    def deformed(self, elements) -> DeformedShape: ...


def bar_poses(shape: DeformedShape, network: BarNetwork) -> dict[int, BarPose]:
    """The ``BarPose`` of every bar of a deformed partial structure (see the module doc)."""
    net = network.in_metres()
    slack: dict[int, dict[int, float]] = {}
    for j, jt in enumerate(net.joints):
        for side in (0, 1):
            b = jt.bars[side]
            if b in shape.bars:
                u = np.asarray(shape.displacement(b, np.asarray(jt.points[side], float)), float)
                slack.setdefault(b, {})[j] = float(np.linalg.norm(u))
    out = {}
    for b in shape.bars:
        bar = net.bar(b)
        ch = shape.chord(b)
        a, e = np.asarray(ch.start, float), np.asarray(ch.end, float)
        stretch = max(0.0, 0.5 * (float(np.linalg.norm(e - a)) - bar.axis.length))
        grow = float(ch.deviation) + stretch + bar.radius * float(np.sin(min(float(ch.tilt), np.pi / 2)))
        out[int(b)] = BarPose(start=a, end=e, grow=grow,
                              joint_slack={j: s + grow for j, s in slack.get(int(b), {}).items()})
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
        key = frozenset(int(b) for b in built)
        if key in self._cache:
            return self._cache[key]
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
