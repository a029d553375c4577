"""Fit-up at placement: how far the built structure's connection points have sagged away from the design (m).

When an element is placed at its design pose, the partial structure built before it has deformed
under its own weight, so the points it must meet are no longer where the design puts them:

- assembly: the **fit-up gap** of a step is the largest distance between a joint contact point on
  an already-built neighbour at its design position (where the placed bar, at its design pose,
  expects it) and where the FEA of the partial structure *before* the bar puts it. The design's
  own offset across a joint (the two axis points of a tangent joint are two radii apart) is not
  part of the gap;
- extrusion (``from_node``: the element is built from a node, as a process whose phase traces the
  element declares, ``barcli.motion.processes.Process.from_node``): the translation of the element's
  start node (the node it is printed from, the plan's extrude action ``direction[0]``); without a
  recorded direction, the larger of its two nodes.

An element that touches nothing built (it stands on the ground, or starts from a node no built
element has) has gap 0: the ground does not move. Supports are rigid, so a bar's support point
never adds to its gap.

``compensation`` gives the pose that closes the gap: the rigid least-squares fit of the element
onto the displaced contacts (``rigid_fit``), for a planner that places elements where the
structure actually is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Mapping, Optional, Sequence

import numpy as np

from ..errors import StructureError

if TYPE_CHECKING:
    from ..model import BarNetwork
    from .model import StructuralModel


@dataclass(frozen=True)
class FitUp:
    """The fit-up of one element placed onto a partial structure."""

    element: int
    gap: float                        # m
    neighbour: Optional[int] = None   # assembly: the built bar whose contact point moved most
    joint: Optional[int] = None       # assembly: index of that joint in ``network.joints``
    node: Optional[int] = None        # extrusion: the design node whose displacement is the gap
    point: Optional[tuple[float, float, float]] = None  # m, design position of that contact point / node


def fit_up(model: "StructuralModel", network: "BarNetwork", built: Iterable[int], element: int, *,
           from_node: bool = False, start_node: Optional[int] = None) -> Optional[FitUp]:
    """Fit-up of ``element`` placed onto the partial structure ``built`` (bar ids, without the element).

    ``from_node``: the element is built from a node (extrusion): its gap is that node's displacement,
    not its joints'; ``start_node``: the design node it is built from (None: the larger of its two).
    Returns None when the partial structure before the element is infeasible (floating or a mechanism:
    no deformed shape).
    """
    net = network.in_metres()
    built = [int(b) for b in built if int(b) != int(element)]
    try:
        shape = model.deformed(built)
    except StructureError:
        return None
    if from_node:
        bar = net.bar(int(element))
        nodes = [int(start_node)] if start_node is not None else list(bar.nodes or ())
        best = FitUp(element=int(element), gap=0.0)
        points = {n.id: n.point for n in net.nodes}
        for nid in nodes:
            u = shape.node_displacement(nid)
            g = float(np.linalg.norm(u)) if u is not None else 0.0
            if best.node is None or g > best.gap:
                best = FitUp(element=int(element), gap=g, node=nid,
                             point=tuple(float(c) for c in points[nid]) if nid in points else None)
        return best
    best = FitUp(element=int(element), gap=0.0)
    best_joint = None
    for jt, side, other in net.joints_of(int(element)):
        if other not in shape.bars:
            continue
        p = np.asarray(jt.points[1 - side], float)  # the neighbour's contact point
        g = float(np.linalg.norm(shape.displacement(other, p, "hermite")))
        if best_joint is None or g > best.gap:
            best_joint = jt
            best = FitUp(element=int(element), gap=g, neighbour=other, point=tuple(float(c) for c in p))
    if best_joint is not None:  # its index in ``network.joints``
        j = next(k for k, jt in enumerate(net.joints) if jt is best_joint)
        best = FitUp(element=best.element, gap=best.gap, neighbour=best.neighbour, joint=j, point=best.point)
    return best


def fit_up_history(model: "StructuralModel", network: "BarNetwork", sequence: Sequence[int], *,
                   from_node: bool = False, start_nodes: Optional[Mapping[int, int]] = None
                   ) -> list[Optional[FitUp]]:
    """Fit-up of every step of a construction sequence (bar ids); ``from_node`` as in :func:`fit_up`,
    ``start_nodes``: element -> start node."""
    net = network.in_metres()
    seq = [int(b) for b in sequence]
    starts = dict(start_nodes or {})
    return [fit_up(model, net, seq[:k], e, from_node=from_node, start_node=starts.get(e))
            for k, e in enumerate(seq)]


def rigid_fit(points, targets) -> tuple[np.ndarray, float]:
    """The rigid motion (4x4) that moves ``points`` onto ``targets`` (m, (k, 3) each) in least squares,
    and its largest residual (m).

    Three or more non-collinear points: Kabsch (SVD, no reflection). Collinear points leave the spin
    about their line free: the smallest rotation is taken. One point: a translation; none: identity.
    """
    p = np.atleast_2d(np.asarray(points, float)).reshape(-1, 3)
    q = np.atleast_2d(np.asarray(targets, float)).reshape(-1, 3)
    T = np.eye(4)
    if len(p) == 0:
        return T, 0.0
    cp, cq = p.mean(axis=0), q.mean(axis=0)
    a, b = p - cp, q - cq
    sv = np.linalg.svd(a, compute_uv=False) if len(p) > 1 else np.zeros(3)
    scale = max(float(sv[0]) if len(sv) else 0.0, 1e-300)
    if len(p) >= 3 and sv[1] > 1e-9 * scale:
        U, _, Vt = np.linalg.svd(a.T @ b)
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0])
        R = Vt.T @ D @ U.T
    elif len(p) >= 2 and sv[0] > 0:
        _, _, vt = np.linalg.svd(a)
        d = vt[0]                                 # the points' line
        s = a @ d
        d2 = (s[:, None] * b).sum(axis=0)         # best direction of the moved line
        R = _smallest_rotation(d, d2 / np.linalg.norm(d2)) if np.linalg.norm(d2) > 0 else np.eye(3)
    else:
        R = np.eye(3)
    T[:3, :3] = R
    T[:3, 3] = cq - R @ cp
    res = float(np.linalg.norm(p @ R.T + T[:3, 3] - q, axis=1).max())
    return T, res


def _smallest_rotation(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The rotation by the smallest angle that turns unit vector ``u`` into unit vector ``v`` (Rodrigues)."""
    w = np.cross(u, v)
    c = float(u @ v)
    s = float(np.linalg.norm(w))
    if s < 1e-15:
        if c > 0:
            return np.eye(3)
        perp = np.cross(u, [1.0, 0, 0] if abs(u[0]) < 0.9 else [0, 1.0, 0])   # half turn about any normal
        perp /= np.linalg.norm(perp)
        return 2 * np.outer(perp, perp) - np.eye(3)
    k = w / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


@dataclass(frozen=True)
class Compensation:
    """Where to place an element so it meets the sagged structure: a rigid motion of its design pose."""

    element: int
    transform: np.ndarray     # (4, 4): compensated pose = transform @ design pose (world frame, m)
    residual: float           # m, largest distance left between a moved contact point and its target
    shift: float              # m, how far the element's axis ends move (max of the two)


def compensation(model: "StructuralModel", network: "BarNetwork", built: Iterable[int], element: int, *,
                 from_node: bool = False, start_node: Optional[int] = None) -> Optional[Compensation]:
    """The rigid least-squares fit of ``element`` onto the displaced contacts of the partial structure ``built``.

    Assembly: each of the element's own contact points with a built neighbour is to move as that
    neighbour's contact point moved (so the joint's design offset is kept); ``from_node`` (extrusion:
    the element is built from a node): the element is translated so it starts at its displaced start
    node (``start_node``, else its first node). None when the partial structure before it is infeasible.
    """
    net = network.in_metres()
    e = int(element)
    built = [int(b) for b in built if int(b) != e]
    try:
        shape = model.deformed(built)
    except StructureError:
        return None
    bar = net.bar(e)
    if from_node:
        nid = start_node if start_node is not None else (bar.nodes[0] if bar.nodes else None)
        u = shape.node_displacement(nid) if nid is not None else None
        T = np.eye(4)
        if u is not None:
            T[:3, 3] = u
        return Compensation(element=e, transform=T, residual=0.0, shift=float(np.linalg.norm(T[:3, 3])))
    own, target = [], []
    for jt, side, other in net.joints_of(e):
        if other in shape.bars:
            u = shape.displacement(other, jt.points[1 - side])  # as the neighbour's contact point moved
            own.append(np.asarray(jt.points[side], float))
            target.append(own[-1] + u)
    T, res = rigid_fit(own, target)
    ends = np.array([bar.axis.start, bar.axis.end], float)
    moved = ends @ T[:3, :3].T + T[:3, 3]
    return Compensation(element=e, transform=T, residual=res, shift=float(np.linalg.norm(moved - ends, axis=1).max()))


class Compensations:
    """``placement(element, built, start_node=None)`` -> 4x4: the compensated pose of an element placed
    onto the partial structure ``built`` as a rigid motion of its design pose (identity when the
    structure before it is infeasible or it touches nothing built); cached per (element, built, start).
    ``from_node``: the elements are built from a node (extrusion; see :func:`compensation`)."""

    def __init__(self, model: "StructuralModel", network: "BarNetwork", *, from_node: bool = False) -> None:
        self.model = model
        self.network = network.in_metres()
        self.from_node = from_node
        self._cache: dict[tuple, np.ndarray] = {}

    def __call__(self, element: int, built: Iterable[int], start_node: Optional[int] = None) -> np.ndarray:
        key = (int(element), frozenset(int(b) for b in built) - {int(element)},
               None if start_node is None else int(start_node))
        T = self._cache.get(key)
        if T is None:
            c = compensation(self.model, self.network, key[1], key[0], from_node=self.from_node, start_node=key[2])
            T = np.eye(4) if c is None else c.transform
            if len(self._cache) > 50000:
                self._cache.clear()
            self._cache[key] = T
        return T.copy()
