"""Grasps of a bar: transforms between the TCP and the bar, sampled along and about its axis.

Bar frame (``barcli.model.bar_frame``): origin at the axis midpoint, x along the axis (start -> end), z the
world-up direction made perpendicular to x (world x for vertical bars). A grasp holds the bar with
its axis along the TCP's x axis, the TCP on the axis at ``offset`` (m) from the midpoint, turned
``angle`` (rad) about the axis (angle 0: TCP z pointing against the bar frame's z, i.e. from above),
and ``flip`` turns the gripper end for end (TCP x against the bar's x). ``T_tcp_bar`` is what a
plan stores (the bar frame in the TCP frame, ``Action.grasp``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import BarNetwork, Tool, bar_frame
from .frames import invert, rotation_matrix, transform


@dataclass(frozen=True)
class Grasp:
    """One way to hold a bar: TCP at ``offset`` (m) along the axis from the midpoint, ``angle`` about it."""

    index: int
    offset: float
    angle: float
    flip: bool
    T_tcp_bar: np.ndarray = field(repr=False, compare=False)

    @property
    def T_bar_tcp(self) -> np.ndarray:
        """The TCP in the bar frame (inverted once: every candidate pose of the grasp asks for it)."""
        T = self.__dict__.get("_T_bar_tcp")
        if T is None:
            T = invert(self.T_tcp_bar)
            T.setflags(write=False)
            object.__setattr__(self, "_T_bar_tcp", T)
        return T

    def tcp_pose(self, T_world_bar: np.ndarray) -> np.ndarray:
        """World TCP pose that holds the bar at world pose ``T_world_bar``."""
        return T_world_bar @ self.T_bar_tcp


def grasp_transform(offset: float, angle: float, flip: bool) -> np.ndarray:
    """``T_tcp_bar`` of a grasp (see the module docstring)."""
    R = rotation_matrix((1.0, 0.0, 0.0), angle + np.pi)  # angle 0: TCP z = -bar z, TCP x = bar x
    if flip:
        R = R @ rotation_matrix((0.0, 0.0, 1.0), np.pi)
    T_bar_tcp = transform(R, (offset, 0.0, 0.0))
    return invert(T_bar_tcp)


def allowed_offsets(length: float, keep_out: list[tuple[float, float]], clearance: float) -> list[tuple[float, float]]:
    """Intervals of axis offsets (m from the midpoint) at least ``clearance`` from the ends and outside ``keep_out``."""
    lo, hi = -0.5 * length + clearance, 0.5 * length - clearance
    if lo > hi:
        return []
    intervals = [(lo, hi)]
    for a, b in sorted(keep_out):
        nxt = []
        for u, v in intervals:
            if b <= u or a >= v:
                nxt.append((u, v))
                continue
            if a > u:
                nxt.append((u, a))
            if b < v:
                nxt.append((b, v))
        intervals = nxt
    return [(u, v) for u, v in intervals if v >= u]


def jaw_half_width(tool: Tool, reach: float = 0.05) -> float:
    """Half the extent along the TCP x axis (the held bar's axis) of the tool parts within ``reach`` (m)
    behind the TCP: the fingers, which must not sit on a contact."""
    T_tcp_inv = invert(tool.tcp_frame.matrix())
    half = 0.0
    for shape in tool.collision:
        if shape.kind == "box":
            ext = 0.5 * np.asarray(shape.size)
        elif shape.kind == "cylinder":
            ext = np.array([shape.radius, shape.radius, 0.5 * shape.height])
        else:
            continue
        corners = np.array([[sx, sy, sz, 1.0] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * np.r_[ext, 1.0]
        pts = (T_tcp_inv @ shape.frame.matrix() @ corners.T).T[:, :3]
        if pts[:, 2].max() >= -reach:
            half = max(half, float(np.abs(pts[:, 0]).max()))
    return half


def contact_keep_out(network: BarNetwork, element: int, clearance: float, jaw: float = 0.0) -> list[tuple[float, float]]:
    """Axis-offset intervals around the element's contact points: neighbour radius + jaw half-width
    + clearance each side (m)."""
    bar = network.bar(element)
    T = bar_frame(bar.axis.start, bar.axis.end)
    x, mid = T[:3, 0], T[:3, 3]
    out = []
    for j, k, other in network.joints_of(element):
        try:
            r = network.bar(other).radius
        except KeyError:
            r = 0.0
        s = float((np.asarray(j.points[k]) - mid) @ x)
        out.append((s - r - jaw - clearance, s + r + jaw + clearance))
    return out


def sample_grasps(network: BarNetwork, element: int, clearance: float = 0.005, n_offsets: int = 5,
                  n_angles: int = 8, flips: bool = True, jaw: float = 0.0) -> list[Grasp]:
    """Grasps of ``element``: ``n_offsets`` positions spread over the free stretches of the axis
    (``clearance`` from the ends, ``clearance + jaw`` (m) plus the neighbour's radius from contacts),
    ``n_angles`` turns about it, both flips; ordered most promising first (gripper from above,
    near the midpoint), deterministically.
    """
    bar = network.bar(element)
    L = bar.axis.length
    intervals = allowed_offsets(L, contact_keep_out(network, element, clearance, jaw), clearance + jaw)
    if not intervals:
        return []
    total = sum(v - u for u, v in intervals)
    offsets: list[float] = []
    if total <= 1e-9:
        offsets = [0.5 * (intervals[0][0] + intervals[0][1])]
    else:
        # n_offsets points at the centres of equal shares of the free length
        for k in range(n_offsets):
            target = (k + 0.5) / n_offsets * total
            acc = 0.0
            for u, v in intervals:
                if acc + (v - u) >= target - 1e-12:
                    offsets.append(u + (target - acc))
                    break
                acc += v - u
    T_wb = bar_frame(bar.axis.start, bar.axis.end)
    cands = []
    for s in offsets:
        for a in range(n_angles):
            angle = 2.0 * np.pi * a / n_angles
            for flip in ((False, True) if flips else (False,)):
                T_tb = grasp_transform(s, angle, flip)
                tcp_z = (T_wb @ invert(T_tb))[:3, 2]
                score = (round(float(-tcp_z[2]), 9), -round(abs(s), 9))
                cands.append((score, s, angle, flip, T_tb))
    cands.sort(key=lambda c: (-c[0][0], -c[0][1], c[1], c[2], c[3]))
    return [Grasp(i, s, angle, flip, T) for i, (_, s, angle, flip, T) in enumerate(cands)]
