"""Place-approach paths of a held bar: rigid motions from a free start pose into the final pose.

A candidate is a translation ``offset`` (m) plus a rotation vector ``rotvec`` (rad, about the
bar's midpoint) that take the final pose to the start pose; the path interpolates both linearly
back to zero. Pure translation comes first; for double-tangent joints a pure translation often
collides, so tilted directions and rotations follow (the reference implementation samples up to
+-60 deg per angle, coop_assembly ``stream.py``). Directions are spread over a cone around the
*separating direction*: the mean of the contact normals (from each built neighbour to the bar),
or straight up when the bar touches nothing built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

from ..collision.world import GROW_STEP
from ..model import BarNetwork, bar_frame, segment_segment_distances
from .frames import fibonacci_cone, perpendicular, rotvec_matrix, transform

LINEAR_STEP = 0.01  # m between waypoints of a Cartesian path
EXTEND = 4.0  # approach lines whose bar stays clear this many times further out are tried first
ANGULAR_STEP = np.radians(5.0)  # rad between waypoints


@dataclass(frozen=True)
class ApproachPath:
    """Start offset of a place-approach: the bar starts at ``T_final`` moved by ``offset`` and turned by ``rotvec``."""

    index: int
    offset: np.ndarray
    rotvec: np.ndarray

    def pose(self, T_final: np.ndarray, t: float) -> np.ndarray:
        """Bar pose at path parameter ``t`` (0: start, 1: final)."""
        s = 1.0 - t
        R = rotvec_matrix(s * self.rotvec)
        out = transform(R @ T_final[:3, :3], T_final[:3, 3] + s * self.offset)
        return out

    def travel(self, T_final: np.ndarray, half_length: float, t: np.ndarray) -> np.ndarray:
        """How far (m) the bar still travels from path parameter(s) ``t`` to its final pose: the larger
        straight-line displacement of its two axis ends (a rigid motion moves no axis point further)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ends = np.array([[-half_length, 0.0, 0.0, 1.0], [half_length, 0.0, 0.0, 1.0]])
        final = (T_final @ ends.T).T[:, :3]
        out = []
        for tk in t:
            P = (self.pose(T_final, float(tk)) @ ends.T).T[:, :3]
            out.append(float(np.linalg.norm(P - final, axis=1).max()))
        return np.array(out)

    def insertion_start(self, T_final: np.ndarray, half_length: float, insertion_length: float) -> float:
        """Path parameter from which the bar travels at most ``insertion_length`` (m) to its final pose:
        where the place approach's insertion phase begins (0 when the whole path is that short)."""
        ts = np.linspace(0.0, 1.0, 65)
        tr = self.travel(T_final, half_length, ts)
        far = np.nonzero(tr > insertion_length)[0]
        if len(far) == 0:
            return 0.0
        lo, hi = float(ts[far[-1]]), float(ts[far[-1] + 1])  # travel(lo) > L >= travel(hi)
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if self.travel(T_final, half_length, mid)[0] > insertion_length:
                lo = mid
            else:
                hi = mid
        return hi

    def split_poses(self, T_final: np.ndarray, half_length: float, insertion_length: float,
                    linear_step: float = LINEAR_STEP, angular_step: float = ANGULAR_STEP
                    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Waypoint bar poses of the approach part (start -> insertion start) and of the insertion
        (insertion start -> ``T_final``); they share the insertion-start pose."""
        t_ins = self.insertion_start(T_final, half_length, insertion_length)
        n = self.n_steps(linear_step, angular_step)
        n_app = max(1, int(np.ceil(n * t_ins - 1e-9))) if t_ins > 0 else 0
        n_ins = max(1, int(np.ceil(n * (1.0 - t_ins) - 1e-9)))
        app = [self.pose(T_final, t_ins * k / n_app) for k in range(n_app + 1)] if n_app else \
            [self.pose(T_final, 0.0)]
        ins = [self.pose(T_final, t_ins + (1.0 - t_ins) * k / n_ins) for k in range(n_ins + 1)]
        return app, ins

    def n_steps(self, linear_step: float = LINEAR_STEP, angular_step: float = ANGULAR_STEP) -> int:
        return max(1, int(np.ceil(np.linalg.norm(self.offset) / linear_step)),
                   int(np.ceil(np.linalg.norm(self.rotvec) / angular_step)))

    def poses(self, T_final: np.ndarray, linear_step: float = LINEAR_STEP,
              angular_step: float = ANGULAR_STEP) -> list[np.ndarray]:
        """Waypoint bar poses from the start to ``T_final`` (inclusive), at most one step apart."""
        n = self.n_steps(linear_step, angular_step)
        return [self.pose(T_final, k / n) for k in range(n + 1)]


def contact_normals(network: BarNetwork, element: int, built) -> np.ndarray:
    """(k, 3) unit normals pointing from each built neighbour's contact point to the element's."""
    built = set(built)
    out = []
    for j, k, other in network.joints_of(element):
        if other not in built:
            continue
        d = np.asarray(j.points[k], dtype=float) - np.asarray(j.points[1 - k], dtype=float)
        n = np.linalg.norm(d)
        if n < 1e-9:  # a ball/node joint: no normal, push away from the neighbour's axis midpoint
            b = network.bar(other)
            d = np.asarray(j.points[k]) - b.axis.midpoint
            axis = b.axis.vector / b.axis.length
            d = d - axis * (d @ axis)
            n = np.linalg.norm(d)
            if n < 1e-9:
                continue
        out.append(d / n)
    return np.array(out).reshape(-1, 3)


def contact_frames(network: BarNetwork, element: int, built) -> tuple[np.ndarray, np.ndarray]:
    """(u (k,), n (k, 3)) of each built bar the element is joined to: where along the element (0 start,
    1 end) their axes come closest, and the unit normal there from the neighbour's axis to the
    element's (the first-order change of their gap under a motion of the element)."""
    built = set(built)
    bar = network.bar(element)
    p0, p1 = np.asarray(bar.axis.start, dtype=float), np.asarray(bar.axis.end, dtype=float)
    us, ns = [], []
    for other in sorted(set(network.neighbours().get(element, ())) & built):
        b = network.bar(other)
        q0, q1 = np.asarray(b.axis.start, dtype=float), np.asarray(b.axis.end, dtype=float)
        _, sa, sb = segment_segment_distances(p0, p1, q0, q1)
        ca, cb = p0 + float(sa) * (p1 - p0), q0 + float(sb) * (q1 - q0)
        d = ca - cb
        if np.linalg.norm(d) < 1e-9:  # axes meet (a node): push away from the neighbour's axis direction
            ax = (q1 - q0) / np.linalg.norm(q1 - q0)
            d = perpendicular(ax) if abs(ax @ ((p1 - p0) / np.linalg.norm(p1 - p0))) > 0.999 else \
                np.cross(ax, np.cross(p1 - p0, ax))
        us.append(float(sa))
        ns.append(d / np.linalg.norm(d))
    return np.array(us), np.array(ns).reshape(-1, 3)


def separating_motions(network: BarNetwork, element: int, built, distance: float, up_weights=(0.0, 0.3)
                       ) -> list["ApproachPath"]:
    """Rigid motions (translation + rotation about an axis across the bar, the paper's rotational
    insertion) that leave every built contact as fast as possible: end displacements dA, dB with
    (1-u) dA + u dB . n >= t for every contact (u along the bar, n its normal), equal axial parts,
    t maximised (a linear program), then scaled so that the farther end travels ``distance`` (m).
    ``up_weights``: variants that also favour moving up (the structure is below). Empty when no
    motion separates (t <= 0)."""
    from scipy.optimize import linprog

    u, n = contact_frames(network, element, built)
    if len(u) == 0:
        return []
    bar = network.bar(element)
    x = np.asarray(bar.axis.vector, dtype=float) / bar.axis.length
    half = 0.5 * bar.axis.length
    out = []
    for w in up_weights:
        # variables: dA (3), dB (3), t; maximise t + w (dA_z + dB_z)
        c = np.zeros(7)
        c[6] = -1.0
        c[2] = c[5] = -w
        A = np.zeros((len(u), 7))
        A[:, 0:3] = -(1.0 - u)[:, None] * n
        A[:, 3:6] = -u[:, None] * n
        A[:, 6] = 1.0
        res = linprog(c, A_ub=A, b_ub=np.zeros(len(u)), A_eq=np.r_[x, -x, 0.0][None], b_eq=[0.0],
                      bounds=[(-1, 1)] * 6 + [(None, 1)], method="highs")
        if not res.success or res.x[6] <= 1e-6:
            continue
        dA, dB = res.x[0:3], res.x[3:6]
        scale = distance / max(np.linalg.norm(dA), np.linalg.norm(dB), 1e-12)
        dA, dB = dA * scale, dB * scale
        offset = 0.5 * (dA + dB)
        delta = 0.5 * (dB - dA)  # end B moves by offset + delta, end A by offset - delta (delta across the bar)
        rotvec = np.cross(x, delta) / half
        # the interpolation turns about the midpoint: keep the angle small enough that the ends move as asked
        if np.linalg.norm(rotvec) < np.radians(60.0):
            out.append(ApproachPath(0, offset, rotvec))
    return out


def separating_direction(network: BarNetwork, element: int, built) -> np.ndarray:
    """Unit direction in which the element leaves its built neighbours (world up if none)."""
    normals = contact_normals(network, element, built)
    up = np.array([0.0, 0.0, 1.0])
    if len(normals) == 0:
        return up
    d = normals.sum(axis=0)
    if np.linalg.norm(d) < 1e-6:
        return up
    return d / np.linalg.norm(d)


def standing_capsules(network: BarNetwork, ids, poses: Optional[Mapping] = None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q0 (k, 3), Q1 (k, 3), r (k,)): the built bars ``ids`` as capsules (m) where they stand.

    Without a pose: the design axis and radius. With a ``barcli.collision.BarPose`` in ``poses``: the
    body the collision world stands there (the design length centred on the displaced chord, grown by
    ``grow`` rounded up to the world's ``GROW_STEP``, in radius and at each end).
    """
    Q0, Q1, rr = [], [], []
    poses = poses or {}
    for j in ids:
        o = network.bar(j)
        p = poses.get(j)
        if p is None:
            Q0.append(o.axis.start)
            Q1.append(o.axis.end)
            rr.append(o.radius)
            continue
        g = max(0, math.ceil(float(p.grow) / GROW_STEP - 1e-9)) * GROW_STEP
        a, b = np.asarray(p.start, dtype=float), np.asarray(p.end, dtype=float)
        x = (b - a) / np.linalg.norm(b - a)
        h = 0.5 * o.axis.length + g
        Q0.append(0.5 * (a + b) - h * x)
        Q1.append(0.5 * (a + b) + h * x)
        rr.append(o.radius + g)
    return np.array(Q0, dtype=float).reshape(-1, 3), np.array(Q1, dtype=float).reshape(-1, 3), np.array(rr)


def path_clearance(network: BarNetwork, element: int, built, T_final: np.ndarray, paths: list["ApproachPath"],
                   n_samples: int = 8, joined=(), poses: Optional[Mapping] = None) -> np.ndarray:
    """Smallest surface gap (m) between the moving bar and the built bars along each path (final pose excluded).

    Bars as capsules on their axes (``standing_capsules``: where ``poses`` stands them): a quick filter
    before any IK. ``joined`` bars (touching at the final pose) are skipped: they are handled by the
    direction constraint d . n >= 0.
    """
    bar = network.bar(element)
    half = 0.5 * bar.axis.length
    skip = set(joined) | {element}
    ids = [j for j in sorted(built) if j not in skip]
    if not ids or not paths:
        return np.full(len(paths), np.inf)
    Q0, Q1, r = standing_capsules(network, ids, poses)
    rr = r + bar.radius
    ts = np.linspace(0.0, 1.0, n_samples + 1)[:-1]
    ends = np.array([[-half, 0, 0, 1.0], [half, 0, 0, 1.0]])
    P = np.array([[(ap.pose(T_final, t) @ ends.T).T[:, :3] for t in ts] for ap in paths])  # (n, m, 2, 3)
    d = segment_segment_distances(P[:, :, None, 0], P[:, :, None, 1], Q0[None, None], Q1[None, None])[0] - rr
    return d.min(axis=(1, 2))


def _rotations(W: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations of rotation vectors (..., 3) (Rodrigues)."""
    th = np.linalg.norm(W, axis=-1)
    k = W / np.where(th > 1e-12, th, 1.0)[..., None]
    K = np.zeros(W.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    s, c = np.sin(th)[..., None, None], np.cos(th)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _axis_ends(T_final: np.ndarray, half: float, offsets: np.ndarray, rotvecs: np.ndarray, ts: np.ndarray) -> np.ndarray:
    """(m, k, 2, 3) bar axis ends of m paths at their path parameters ts (m, k), as ``ApproachPath.pose``."""
    s = 1.0 - ts
    R = _rotations(s[..., None] * rotvecs[:, None, :])  # (m, k, 3, 3)
    x = T_final[:3, 0] * half
    mid = T_final[:3, 3] + s[..., None] * offsets[:, None, :]
    rx = np.einsum("mkij,j->mki", R, x)
    return np.stack([mid - rx, mid + rx], axis=2)


def insertion_starts(T_final: np.ndarray, half: float, paths: list["ApproachPath"], insertion_length: float,
                     n_grid: int = 64) -> np.ndarray:
    """Path parameters (m,) where each path's insertion begins (``ApproachPath.insertion_start``), to a
    grid of ``n_grid`` intervals interpolated linearly: for ranking and pruning candidates."""
    if not paths:
        return np.zeros(0)
    off = np.array([p.offset for p in paths])
    rv = np.array([p.rotvec for p in paths])
    ts = np.broadcast_to(np.linspace(0.0, 1.0, n_grid + 1), (len(paths), n_grid + 1))
    E = _axis_ends(T_final, half, off, rv, ts)
    tr = np.linalg.norm(E - E[:, -1:], axis=-1).max(axis=-1)  # (m, k) travel left
    out = np.zeros(len(paths))
    for i in range(len(paths)):
        far = np.nonzero(tr[i] > insertion_length)[0]
        if len(far) == 0:
            continue
        j = far[-1]
        a, b = tr[i, j], tr[i, j + 1]
        out[i] = ts[i, j] + (ts[i, j + 1] - ts[i, j]) * (a - insertion_length) / max(a - b, 1e-12)
    return out


def joined_clearance(network: BarNetwork, element: int, joined, T_final: np.ndarray, paths: list["ApproachPath"],
                     t_ins: np.ndarray, n_samples: int = 8, poses: Optional[Mapping] = None) -> np.ndarray:
    """Smallest surface gap (m) between the moving bar and the bars it is joined to over the approach part
    of each path (start up to its insertion start ``t_ins``, included): capsules on the axes, or where
    ``poses`` stands them (``standing_capsules``)."""
    bar = network.bar(element)
    ids = sorted(joined)
    if not ids or not paths:
        return np.full(len(paths), np.inf)
    Q0, Q1, r = standing_capsules(network, ids, poses)
    rr = r + bar.radius
    ts = np.asarray(t_ins)[:, None] * np.linspace(0.0, 1.0, n_samples + 1)[None, :]
    P = _axis_ends(T_final, 0.5 * bar.axis.length, np.array([p.offset for p in paths]),
                   np.array([p.rotvec for p in paths]), ts)
    d = segment_segment_distances(P[:, :, None, 0], P[:, :, None, 1], Q0[None, None], Q1[None, None])[0] - rr
    return d.min(axis=(1, 2))


@dataclass(frozen=True)
class ApproachCandidates:
    """The place-approach candidates of an element among its built neighbours before any clearance filter
    (``approach_candidates``), with what ``rank_approaches`` needs of them: they depend on the design
    only, their filters on where the built bars stand."""

    element: int
    built: tuple
    joined: tuple
    paths: list
    T_final: np.ndarray
    angles: list
    t_ins: Optional[np.ndarray]  # insertion starts at ``T_final`` (None without an insertion_length)
    insertion_length: Optional[float]


def approach_candidates(network: BarNetwork, element: int, built, distance: float, n_directions: int = 48,
                        rotations: tuple[float, ...] = (np.radians(20.0), np.radians(40.0), np.radians(60.0)),
                        n_rot_axes: int = 4, T_final: np.ndarray | None = None, slack: float = 0.01,
                        insertion_length: float | None = None) -> ApproachCandidates:
    """The unfiltered, unordered candidates of ``sample_approaches`` (same arguments)."""
    normals = contact_normals(network, element, built)
    sep = separating_direction(network, element, built)
    bar = network.bar(element)
    x = bar.axis.vector / bar.axis.length
    # sliding along its own axis keeps a tangent bar touching its neighbours at the same spot
    dirs = np.vstack([sep[None], fibonacci_cone(sep, np.pi, n_directions)[1:], x[None], -x[None]])
    if len(normals):
        keep = (dirs @ normals.T).min(axis=1) >= -slack
        dirs = dirs[keep]
    cands: list[ApproachPath] = [ApproachPath(0, distance * d, np.zeros(3)) for d in dirs]
    if insertion_length is not None:  # the motions leaving every contact fastest, turning the bar if need be
        cands += separating_motions(network, element, built, distance)
    for ang in rotations:
        for d in dirs:
            u = perpendicular(d)
            w = np.cross(d, u)
            for k in range(n_rot_axes):
                phi = np.pi * k / n_rot_axes
                axis = np.cos(phi) * u + np.sin(phi) * w
                if abs(axis @ x) > 0.99:  # spinning about its own axis does not free a bar
                    continue
                for sign in (1.0, -1.0):
                    cands.append(ApproachPath(0, distance * d, sign * ang * axis))
    if T_final is None:
        T_final = bar_frame(bar.axis.start, bar.axis.end)
    built = tuple(sorted(set(built)))
    joined = tuple(j for j in network.neighbours().get(element, ()) if j in set(built))
    angles = [round(float(np.linalg.norm(c.rotvec)), 6) for c in cands]
    t_ins = None
    if insertion_length is not None and joined:
        t_ins = insertion_starts(T_final, 0.5 * bar.axis.length, cands, insertion_length)
    return ApproachCandidates(element, built, joined, cands, T_final, angles, t_ins, insertion_length)


def rank_approaches(network: BarNetwork, cs: ApproachCandidates, min_clearance: float = 0.0,
                    poses: Optional[Mapping] = None, T_final: Optional[np.ndarray] = None) -> list[ApproachPath]:
    """``sample_approaches``'s filter and order of the candidates ``cs``, the built bars standing where
    ``poses`` puts them (element -> ``barcli.collision.BarPose``; None or a missing bar: its design pose),
    the element placed at ``T_final`` (None: ``cs.T_final``)."""
    cands, joined = cs.paths, cs.joined
    t_ins = cs.t_ins
    if T_final is None or np.array_equal(T_final, cs.T_final):
        T_final = cs.T_final
    elif t_ins is not None:
        t_ins = insertion_starts(T_final, 0.5 * network.bar(cs.element).axis.length, cands, cs.insertion_length)
    clear = path_clearance(network, cs.element, cs.built, T_final, cands, joined=joined, poses=poses)
    # can the bar also come from further out along the same line? (a start pose in a pocket of the
    # structure is reachable only through a narrow passage, hard for the transfer that follows)
    far = [ApproachPath(0, c.offset * EXTEND, c.rotvec) for c in cands]
    open_far = path_clearance(network, cs.element, cs.built, T_final, far, joined=joined, poses=poses) >= min_clearance
    angles = cs.angles
    ok = clear >= min_clearance
    if t_ins is not None:
        ok &= joined_clearance(network, cs.element, joined, T_final, cands, t_ins, poses=poses) >= min_clearance
    order = [i for i in sorted(range(len(cands)),
                               key=lambda i: (not open_far[i], angles[i], -min(float(clear[i]), 0.03), i))
             if ok[i]]
    return [ApproachPath(k, cands[i].offset, cands[i].rotvec) for k, i in enumerate(order)]


def sample_approaches(network: BarNetwork, element: int, built, distance: float, n_directions: int = 48,
                      rotations: tuple[float, ...] = (np.radians(20.0), np.radians(40.0), np.radians(60.0)),
                      n_rot_axes: int = 4, min_clearance: float = 0.0, T_final: np.ndarray | None = None,
                      slack: float = 0.01, insertion_length: float | None = None,
                      poses: Optional[Mapping] = None) -> list[ApproachPath]:
    """Place-approach candidates for ``element`` given the built set, most promising first.

    Directions: ``n_directions`` spread over the sphere, the separating direction itself and both
    senses of the bar's axis, kept when they leave (or slide along) every built contact,
    d . n >= -``slack`` (0.01: 0.7 mm of overlap over 7 cm, under the collision layer's 1 mm
    touch tolerance); each as a pure translation of
    ``distance`` (m) and combined with rotations of the given angles (rad) about ``n_rot_axes``
    axes perpendicular to it. Candidates whose bar comes closer than ``min_clearance`` (m) to a
    built bar it is not joined to before its final pose (``path_clearance``) are dropped; the
    rest are ordered: those whose line stays clear ``EXTEND`` times further out first, then by
    rotation angle, then by clearance (largest first, capped at 3 cm). With ``insertion_length`` (m),
    a candidate must also leave every bar it is joined to by ``min_clearance`` within its last
    ``insertion_length`` of bar travel (the contact rule's insertion, ``barcli.collision.contact``):
    sliding along its own axis against a tangent neighbour never does. ``poses``: every clearance is
    measured to the built bars where they stand (``barcli.collision.BarPose``: the displaced chord of a
    sagging partial structure, grown; None: their design poses).
    """
    cs = approach_candidates(network, element, built, distance, n_directions, rotations, n_rot_axes, T_final,
                             slack, insertion_length)
    return rank_approaches(network, cs, min_clearance, poses)
