"""Extrusion tool orientations: the nozzle axis sampled in a cone around a direction away from the structure.

The TCP's z axis is the nozzle direction (pointing at the material); during extrusion it stays
constant while the TCP runs along the element from one node to the other (either direction).
The extruder body points *away*: an axis in a cone about world up, chosen as far as possible from
the built elements leaving the element's nodes, so it leans away from what is already printed
(Choreo samples orientations in such a cone and rejects colliding ones).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from typing import Optional

from ..model import BarNetwork, Tool, segment_segment_distances
from .frames import fibonacci_cone, invert, perpendicular, rotation_matrix, transform


@dataclass(frozen=True)
class ToolOrientation:
    """Nozzle pointing along ``-away`` (unit, world), turned ``yaw`` (rad) about it."""

    index: int
    away: np.ndarray
    yaw: float

    def rotation(self) -> np.ndarray:
        """World rotation of the TCP: z = -away, x a deterministic perpendicular turned by yaw."""
        z = -np.asarray(self.away, dtype=float)
        x0 = perpendicular(z)
        x = rotation_matrix(z, self.yaw) @ x0
        y = np.cross(z, x)
        return np.column_stack([x, y, z])


def tool_is_coaxial(tool: Tool) -> bool:
    """Are all tool shapes cylinders on the TCP z axis? Then the capsules of ``tool_capsules`` lie
    inside the tool, so a capsule overlap is a certain collision (and the tool is yaw-symmetric)."""
    T_inv = invert(tool.tcp_frame.matrix())
    for shape in tool.collision:
        if shape.kind != "cylinder":
            return False
        T = T_inv @ shape.frame.matrix()
        if np.linalg.norm(T[:2, 3]) > 1e-9 or abs(abs(T[2, 2]) - 1.0) > 1e-9:
            return False
    return bool(tool.collision)


def tool_capsules(tool: Tool) -> np.ndarray:
    """(k, 3) rows (z0, z1, radius): the tool's shapes as capsules on the TCP z axis (TCP frame, m).

    Each box or cylinder becomes a capsule on the axis of its largest distance from the axis, its
    round caps kept within the shape's axial extent; a coarse stand-in used only to rank and
    prune orientations (the collision world decides).
    """
    T_inv = invert(tool.tcp_frame.matrix())
    rows = []
    for shape in tool.collision:
        if shape.kind == "box":
            ext = 0.5 * np.asarray(shape.size, dtype=float)
            local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * ext
        elif shape.kind == "cylinder":
            ang = np.linspace(0.0, 2 * np.pi, 9)[:-1]
            ring = np.column_stack([shape.radius * np.cos(ang), shape.radius * np.sin(ang), np.zeros(8)])
            local = np.vstack([ring + [0, 0, -0.5 * shape.height], ring + [0, 0, 0.5 * shape.height]])
        else:
            continue
        pts = (T_inv @ shape.frame.matrix() @ np.column_stack([local, np.ones(len(local))]).T).T[:, :3]
        z0, z1, r = pts[:, 2].min(), pts[:, 2].max(), float(np.hypot(pts[:, 0], pts[:, 1]).max())
        shrink = min(r, 0.5 * (z1 - z0))  # keep the round caps inside the shape's axial extent
        rows.append((z0 + shrink, z1 - shrink, r))
    return np.array(rows, dtype=float).reshape(-1, 3)


def orientation_clearance(network: BarNetwork, element: int, built, axes: np.ndarray, capsules: np.ndarray,
                          floor_z: Optional[float] = None, n_samples: int = 3) -> np.ndarray:
    """Smallest gap (m) between the tool capsules and the built elements (and the floor) while the TCP
    runs along ``element``, for each candidate nozzle axis (rows of ``axes``: the extruder's *away*
    direction, the nozzle points along minus it)."""
    bar = network.bar(element)
    a, b = np.asarray(bar.axis.start, dtype=float), np.asarray(bar.axis.end, dtype=float)
    tcp = a[None] + (b - a)[None] * np.linspace(0.0, 1.0, n_samples + 1)[:, None]  # (m, 3)
    n, m, k = len(axes), len(tcp), len(capsules)
    if k == 0:
        return np.full(n, np.inf)
    # capsule ends: (n, m, k, 3)
    c0 = tcp[None, :, None, :] - axes[:, None, None, :] * capsules[None, None, :, 0, None]  # TCP z = -away
    c1 = tcp[None, :, None, :] - axes[:, None, None, :] * capsules[None, None, :, 1, None]
    gap = np.full(n, np.inf)
    reach = float(np.abs(capsules[:, :2]).max() + capsules[:, 2].max())
    others = [network.bar(j) for j in sorted(built) if j != element]
    if others:  # only elements the tool can reach from somewhere on the element
        Q0 = np.array([o.axis.start for o in others])
        Q1 = np.array([o.axis.end for o in others])
        near = segment_segment_distances(a[None], b[None], Q0, Q1)[0] <= reach + np.array([o.radius for o in others])
        others = [o for o, keep in zip(others, near) if keep]
    if others:
        Q0 = np.array([o.axis.start for o in others])
        Q1 = np.array([o.axis.end for o in others])
        rr = np.array([o.radius for o in others])
        d = segment_segment_distances(c0[..., None, :], c1[..., None, :], Q0, Q1)[0]  # (n, m, k, o)
        d = d - capsules[None, None, :, 2, None] - rr
        gap = np.minimum(gap, d.min(axis=(1, 2, 3)))
    if floor_z is not None:
        low = np.minimum(c0[..., 2], c1[..., 2]) - capsules[None, None, :, 2] * np.sqrt(
            np.clip(1.0 - axes[:, None, None, 2] ** 2, 0.0, 1.0))
        gap = np.minimum(gap, low.min(axis=(1, 2)) - floor_z)
    return gap


def sample_orientations(network: BarNetwork, element: int, built, tool: Optional[Tool] = None,
                        floor_z: Optional[float] = None, n_axes: int = 16, cone: float = np.radians(60.0),
                        n_yaw: int = 4, n_candidates: int = 96, enough: float = 0.003,
                        n_hopeless: int = 2) -> list[ToolOrientation]:
    """Nozzle orientations: ``n_axes`` axes within ``cone`` (rad) of world up, ``n_yaw`` turns each.

    With the ``tool`` given, candidate axes are ranked by the clearance of the tool capsules from
    the built elements and the floor along the element (``enough`` m and more count alike), then
    by tilt, and only ``n_hopeless`` of those whose capsules overlap something are kept (the
    capsules are coarse, the collision world decides; for a tool of coaxial cylinders an overlap
    deeper than a bar radius is certain and dropped); without it, by tilt alone.
    ``OrientationSampler`` gives the same orientations with the clearances cached per element pair.
    """
    cands = fibonacci_cone((0.0, 0.0, 1.0), cone, n_candidates)
    if tool is not None:
        gap = orientation_clearance(network, element, built, cands, tool_capsules(tool), floor_z)
    else:
        gap = np.full(len(cands), np.inf)
    return _ranked(network, element, built, tool, cands, gap, n_axes, n_yaw, enough, n_hopeless)


def _ranked(network: BarNetwork, element: int, built, tool: Optional[Tool], cands: np.ndarray, gap: np.ndarray,
            n_axes: int, n_yaw: int, enough: float, n_hopeless: int,
            coaxial: Optional[bool] = None) -> list[ToolOrientation]:
    """The orientations of ``sample_orientations`` from the candidate axes and their clearances ``gap`` (m)."""
    tilt = np.arccos(np.clip(cands[:, 2], -1.0, 1.0))
    score = np.minimum(gap, enough)
    order = sorted(range(len(cands)), key=lambda i: (-round(float(score[i]), 6), round(float(tilt[i]), 6), i))
    clear = [i for i in order if gap[i] > 0.0]
    doubtful = [i for i in order if gap[i] <= 0.0]
    if doubtful and tool is not None and (tool_is_coaxial(tool) if coaxial is None else coaxial):
        # the capsules lie inside the tool: a gap below minus the bar radius is a real overlap
        r_max = max((network.bar(j).radius for j in built if j != element), default=0.0)
        doubtful = [i for i in doubtful if gap[i] >= -r_max]
    order = (clear + doubtful[:max(0, n_hopeless)])[:n_axes]
    out = []
    for i in order:
        for k in range(n_yaw):
            out.append(ToolOrientation(len(out), cands[i], 2.0 * np.pi * k / n_yaw))
    return out


class OrientationSampler:
    """``sample_orientations`` for one design, tool and floor, with what does not depend on the partial
    structure computed once per element: the candidate axes, the floor clearance, which elements the
    tool can reach from the element, and the clearance from each of them (kept only where it is below
    ``enough``, the only part the ranking reads). A query then costs a minimum over the element's
    built neighbours instead of a capsule-distance pass over every built element; same orientations.
    """

    def __init__(self, network: BarNetwork, tool: Optional[Tool], floor_z: Optional[float] = None,
                 n_axes: int = 16, cone: float = np.radians(60.0), n_yaw: int = 4, n_candidates: int = 96,
                 enough: float = 0.003, n_hopeless: int = 2) -> None:
        self.network, self.tool, self.floor_z = network, tool, floor_z
        self.n_axes, self.n_yaw, self.enough, self.n_hopeless = n_axes, n_yaw, enough, n_hopeless
        self.cands = fibonacci_cone((0.0, 0.0, 1.0), cone, n_candidates)
        self.capsules = tool_capsules(tool) if tool is not None else np.zeros((0, 3))
        self.coaxial = tool_is_coaxial(tool) if tool is not None else False
        self._ids = [b.id for b in network.bars]
        self._Q0 = np.array([b.axis.start for b in network.bars], dtype=float).reshape(-1, 3)
        self._Q1 = np.array([b.axis.end for b in network.bars], dtype=float).reshape(-1, 3)
        self._rr = np.array([b.radius for b in network.bars], dtype=float)
        self._per_element: dict[int, tuple[np.ndarray, dict[int, np.ndarray]]] = {}

    def _element(self, element: int) -> tuple[np.ndarray, dict[int, np.ndarray]]:
        """(floor gap per axis, {neighbour id: its gap per axis, clipped at ``enough``}) of ``element``."""
        got = self._per_element.get(element)
        if got is not None:
            return got
        n = len(self.cands)
        caps = self.capsules
        floor_gap = np.full(n, np.inf)
        rows: dict[int, np.ndarray] = {}
        if len(caps):
            bar = self.network.bar(element)
            a, b = np.asarray(bar.axis.start, dtype=float), np.asarray(bar.axis.end, dtype=float)
            tcp = a[None] + (b - a)[None] * np.linspace(0.0, 1.0, 4)[:, None]  # as orientation_clearance
            axes = self.cands
            c0 = tcp[None, :, None, :] - axes[:, None, None, :] * caps[None, None, :, 0, None]
            c1 = tcp[None, :, None, :] - axes[:, None, None, :] * caps[None, None, :, 1, None]
            reach = float(np.abs(caps[:, :2]).max() + caps[:, 2].max())
            others = np.array([k for k, i in enumerate(self._ids) if i != element], dtype=np.int64)
            if len(others):
                dist = segment_segment_distances(a[None], b[None], self._Q0[others], self._Q1[others])[0]
                near = dist <= reach + self._rr[others]  # as orientation_clearance
                idx, dist = others[near], dist[near]
                best: dict[int, np.ndarray] = {}
                # a capsule lies within max |z| of the TCP path: gap >= dist - max|z| - r_capsule - r_other,
                # so a capsule whose bound reaches ``enough`` cannot lower the clipped gap and is skipped
                zmax = np.maximum(np.abs(caps[:, 0]), np.abs(caps[:, 1]))
                for c in range(len(caps)):
                    sel = dist - zmax[c] - caps[c, 2] - self._rr[idx] < self.enough
                    ks = idx[sel]
                    if not len(ks):
                        continue
                    d = segment_segment_distances(c0[:, :, c, None, :], c1[:, :, c, None, :],
                                                  self._Q0[ks], self._Q1[ks])[0]  # (n, m, o)
                    g = (d - caps[c, 2] - self._rr[ks]).min(axis=1)  # (n, o)
                    for col, k in enumerate(ks.tolist()):
                        prev = best.get(k)
                        best[k] = g[:, col] if prev is None else np.minimum(prev, g[:, col])
                for k in sorted(best):
                    if float(best[k].min()) < self.enough:
                        rows[self._ids[k]] = np.minimum(best[k], self.enough)
            if self.floor_z is not None:
                low = np.minimum(c0[..., 2], c1[..., 2]) - caps[None, None, :, 2] * np.sqrt(
                    np.clip(1.0 - axes[:, None, None, 2] ** 2, 0.0, 1.0))
                floor_gap = low.min(axis=(1, 2)) - self.floor_z
        got = (floor_gap, rows)
        self._per_element[element] = got
        return got

    def sample(self, element: int, built) -> list[ToolOrientation]:
        """The orientations ``sample_orientations(network, element, built, tool, floor_z)`` gives."""
        if self.tool is None or not len(self.capsules):
            gap = np.full(len(self.cands), np.inf)
        else:
            floor_gap, rows = self._element(element)
            gap = floor_gap.copy()
            for j in built:
                row = rows.get(j)
                if row is not None and j != element:
                    np.minimum(gap, row, out=gap)
        return _ranked(self.network, element, built, self.tool, self.cands, gap, self.n_axes, self.n_yaw,
                       self.enough, self.n_hopeless, coaxial=self.coaxial)


def extrusion_poses(p_from, p_to, R: np.ndarray, step: float = 0.005) -> list[np.ndarray]:
    """TCP poses along the element from ``p_from`` to ``p_to`` (m) at constant rotation ``R``."""
    a, b = np.asarray(p_from, dtype=float), np.asarray(p_to, dtype=float)
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)))
    return [transform(R, a + (b - a) * (k / n)) for k in range(n + 1)]
