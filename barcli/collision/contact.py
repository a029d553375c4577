"""The contact rule: where robot, tool and held bar may come closer than ``clearance`` to what is built.

One definition, used by the planner's collision checks (``CollisionWorld`` in its fast, inflated
mode) and by ``barcli check`` (exact closest points); each phase of an action template declares its
:data:`ContactKind` (``barcli.motion.templates.Phase.contact``):

- ``clear`` (transit, pick, transfer, the place approach until its last ``insertion_length``,
  the place retreat after the release): robot, tool and held bar keep at least ``clearance``
  (signed distance, no penetration allowance) from every built bar, obstacle and the floor;
- ``insert`` (the last ``insertion_length`` of the place approach, ending at the release pose):
  as ``clear``, except that the held bar may touch the bars it is joined to, at their joint, no
  deeper than the design's own overlap there plus ``contact_tolerance`` (a grounded bar likewise
  the floor); never any other bar;
- ``release`` (the first configuration of the place retreat and the segment after it, where the
  gripper opens around the bar and slides off it): as ``clear``, except that the tool may touch the
  element just placed;
- ``nozzle`` (extrusion approach, print and retreat): the cell's declared nozzle tip may touch the
  element being printed, the elements meeting at its current node and, within ``CROSSING_ZONE`` of
  the crossing, an element it crosses closer than the sum of their radii (filaments printed that
  close fuse: the pair touches by design there, ``crossing_contacts``); no other tool part, and no
  robot link, touches any element, obstacle or the floor (distance >= 0: issue 13 names no clearance
  for these phases), the element being or just printed included.

Robot self-collision is always overlap (d < 0), with no clearance. Depths of joined bars are
measured analytically on the bar axes (capsules, :func:`barcli.model.segment_segment_distances`):
a 0.05 mm tolerance is below the accuracy of a physics engine's penetration depth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np

from ..model import BarNetwork, Crossing, crossings, segment_segment_distance, segment_segment_distances

ContactKind = Literal["clear", "insert", "release", "nozzle"]
CONTACT_KINDS: tuple[str, ...] = ("clear", "insert", "release", "nozzle")

DEFAULT_CLEARANCE = 0.001  # m
DEFAULT_INSERTION_LENGTH = 0.01  # m
DEFAULT_CONTACT_TOLERANCE = 0.00005  # m
NODE_ZONE = 0.01  # m: a nozzle-tip contact within this of a node is "at" the node
CROSSING_ZONE = NODE_ZONE  # m: ... within this of a crossing's closest point on the crossed element, "at" it
PARALLEL_SIN = 1e-3  # bars whose axes make a smaller angle (sin) lie along each other: no crossing point


def _norm(v: np.ndarray) -> float:
    """Length of one 3-vector: what ``np.linalg.norm`` computes for it (sqrt of its dot), without the overhead."""
    return math.sqrt(float(v.dot(v)))


@dataclass(frozen=True)
class ContactRule:
    """The three numbers of the rule (m); see the module doc."""

    clearance: float = DEFAULT_CLEARANCE
    insertion_length: float = DEFAULT_INSERTION_LENGTH
    contact_tolerance: float = DEFAULT_CONTACT_TOLERANCE

    @classmethod
    def of(cls, doc) -> "ContactRule":
        """The rule a ``PlanRequest`` or ``Plan`` names; a field that is None (a plan made before barcli
        recorded it) takes the default."""
        def pick(name: str, default: float) -> float:
            v = getattr(doc, name, None)
            return float(default if v is None else v)

        return cls(pick("clearance", DEFAULT_CLEARANCE), pick("insertion_length", DEFAULT_INSERTION_LENGTH),
                   pick("contact_tolerance", DEFAULT_CONTACT_TOLERANCE))

    def as_dict(self) -> dict:
        return {"clearance": self.clearance, "insertion_length": self.insertion_length,
                "contact_tolerance": self.contact_tolerance}


@dataclass(frozen=True)
class Contact:
    """What one configuration may touch: the phase's kind and the element it concerns (the element
    inserted, released or printed; None for ``clear``). ``printing_from``: while an element is being
    printed, the point (m, world) its print started from; the printed part, from there up to the
    TCP, then stands (the rest does not exist yet)."""

    kind: ContactKind = "clear"
    element: Optional[int] = None
    printing_from: Optional[tuple[float, float, float]] = None


CLEAR = Contact()


@dataclass(frozen=True)
class JoinedDepth:
    """A held bar against a bar it is joined to: the depth (m, > 0 overlapping), the design's own
    overlap at their joint, the extra depth allowed where the built bar has sagged (``slack``, the
    displacement of its contact point), and whether the closest approach lies in the joint's zone."""

    depth: float
    design_overlap: float
    at_joint: bool
    slack: float = 0.0

    def allowed(self, rule: ContactRule) -> bool:
        return self.at_joint and self.depth <= self.design_overlap + self.slack + rule.contact_tolerance


class JointContacts:
    """The joined bar pairs of a network with their design overlaps: judges insert-phase contacts."""

    def __init__(self, network: BarNetwork, rule: ContactRule) -> None:
        self.network = network
        self.rule = rule
        self._neigh = network.neighbours()
        self._bars = {b.id: b for b in network.bars}
        self._points: dict[tuple[int, int], list[np.ndarray]] = {}
        for j in network.joints:
            self._points.setdefault(tuple(sorted(j.bars)), []).extend(np.asarray(p, dtype=float) for p in j.points)
        self._overlap: dict[tuple[int, int], float] = {}
        self._nodes = {n.id: np.asarray(n.point, dtype=float) for n in (network.nodes or [])}
        self._crossings: Optional[dict[tuple[int, int], Crossing]] = None  # made on first use

    def joined(self, a: int, b: int) -> bool:
        return b in self._neigh.get(a, ())

    def nodes_shared(self, a: int, b: int) -> list[int]:
        """Extrusion nodes the two elements share."""
        na, nb = self._bars[a].nodes, self._bars[b].nodes
        if na is None or nb is None:
            return []
        return sorted(set(na) & set(nb))

    def design_overlap(self, a: int, b: int) -> float:
        """How deep (m) the two bars overlap at their design poses (0 when they do not)."""
        key = (min(a, b), max(a, b))
        v = self._overlap.get(key)
        if v is None:
            A, B = self._bars[a], self._bars[b]
            d = float(segment_segment_distances(A.axis.start, A.axis.end, B.axis.start, B.axis.end)[0])
            v = max(0.0, A.radius + B.radius - d)
            self._overlap[key] = v
        return v

    def depth(self, moving: int, p0: np.ndarray, p1: np.ndarray, other: int, chord=None,
              slack: float = 0.0) -> JoinedDepth:
        """Bar ``moving`` with its axis at ``p0``-``p1`` (m, world) against the built bar ``other``, on its
        design axis or, when it has sagged, on ``chord`` (its displaced axis ends) with ``slack`` (m)."""
        A, B = self._bars[moving], self._bars[other]
        if chord is None:
            q0, q1 = B.axis.start, B.axis.end
        else:
            q0, q1 = chord
        p0, p1, q0, q1 = (np.asarray(v, dtype=float) for v in (p0, p1, q0, q1))
        d, s, t = segment_segment_distance(p0, p1, q0, q1)  # one pair: plain floats, numpy's bits
        ca = p0 + s * (p1 - p0)
        cb = q0 + t * (q1 - q0)
        pts = self._points.get((min(moving, other), max(moving, other)), [])
        zone = 2.0 * (A.radius + B.radius) + self.rule.insertion_length + slack
        at_joint = bool(pts) and all(min(_norm(x - p) for p in pts) <= zone for x in (ca, cb))
        return JoinedDepth(A.radius + B.radius - d, self.design_overlap(moving, other), at_joint, slack)

    def floor_depth(self, element: int, p0: np.ndarray, p1: np.ndarray, floor_z: float) -> tuple[float, float]:
        """(depth now, depth at the design pose) of a bar below the floor plane (m; capsule, > 0 below)."""
        bar = self._bars[element]
        now = floor_z - (min(float(p0[2]), float(p1[2])) - bar.radius)
        design = floor_z - (min(float(bar.axis.start[2]), float(bar.axis.end[2])) - bar.radius)
        return now, max(0.0, design)

    def at_node(self, printed: int, other: int, point: np.ndarray) -> bool:
        """Is ``point`` (m, on ``other``) at a node that ``other`` shares with the element ``printed``?"""
        if other == printed:
            return True
        for n in self.nodes_shared(printed, other):
            if n in self._nodes and float(np.linalg.norm(np.asarray(point) - self._nodes[n])) <= NODE_ZONE:
                return True
        return False

    def crossings(self) -> dict[tuple[int, int], Crossing]:
        """The network's crossings that touch by design (``crossing_contacts``), by bar pair (a < b)."""
        if self._crossings is None:
            self._crossings = crossing_contacts(self.network)
        return self._crossings

    def at_crossing(self, printed: int, other: int, point: np.ndarray, margin: float = 0.0) -> bool:
        """Is ``point`` (m, on ``other``) within ``CROSSING_ZONE - margin`` of where the element ``printed``
        crosses ``other`` (their axes' closest point on ``other``)? ``margin`` (m): the planner's inflated
        shapes report points up to that far from the true surface, so it asks for that much less."""
        c = self.crossings().get((min(printed, other), max(printed, other)))
        if c is None:
            return False
        on_other = np.asarray(c.points[0] if c.bars[0] == other else c.points[1], dtype=float)
        return float(np.linalg.norm(np.asarray(point, dtype=float) - on_other)) <= CROSSING_ZONE - margin


def crossing_contacts(network: BarNetwork) -> dict[tuple[int, int], Crossing]:
    """Pairs of elements that touch by design at a crossing (the nozzle rule; ``barcli.model.crossings``:
    neither joined nor sharing a node, axes closer than the sum of their radii), by bar pair (a < b).
    Pairs along each other (axes within ``PARALLEL_SIN``) have no one crossing point and are left out."""
    bars = {b.id: b for b in network.bars}
    out = {}
    for c in crossings(network):
        A, B = bars[c.bars[0]], bars[c.bars[1]]
        u = np.asarray(A.axis.end, float) - np.asarray(A.axis.start, float)
        v = np.asarray(B.axis.end, float) - np.asarray(B.axis.start, float)
        if float(np.linalg.norm(np.cross(u, v))) > PARALLEL_SIN * float(np.linalg.norm(u) * np.linalg.norm(v)):
            out[c.bars] = c
    return out


def near_unjoined_pairs(network: BarNetwork, rule: ContactRule, skip=()) -> list[tuple[int, int, float]]:
    """Pairs of bars not joined whose axis capsules the design puts closer than ``clearance``: (a, b,
    capsule gap m), a < b, sorted; pairs in ``skip`` ((a, b), a < b: touching by design) left out. A capsule
    contains its cylinder, so the pairs whose cylinders are that close are among these
    (``CollisionWorld.design_conflicts`` measures the cylinders)."""
    from ..model import segment_segment_distances as ssd

    bars = list(network.bars)
    neigh = network.neighbours()
    if len(bars) < 2:
        return []
    P0 = np.array([b.axis.start for b in bars], dtype=float)
    P1 = np.array([b.axis.end for b in bars], dtype=float)
    r = np.array([b.radius for b in bars], dtype=float)
    out = []
    for i in range(len(bars) - 1):
        gap = ssd(P0[i], P1[i], P0[i + 1:], P1[i + 1:])[0] - r[i] - r[i + 1:]
        for k in np.nonzero(gap < rule.clearance)[0]:
            a, b = bars[i].id, bars[i + 1 + int(k)].id
            if b not in neigh.get(a, ()) and (min(a, b), max(a, b)) not in skip:
                out.append((min(a, b), max(a, b), float(gap[k])))
    return sorted(out)
