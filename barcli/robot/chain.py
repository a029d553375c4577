"""A serial chain as URDF writes it: fixed transforms between moving joints, vectorised FK.

``Chain`` is what FK needs and nothing more: for each moving joint the fixed transform from the
previous joint's frame (fixed URDF joints collapsed into it), the joint type and axis, and the
fixed transform from the last joint to the tip link. The same numbers PyBullet reads from the
URDF, multiplied in the same order, so FK agrees with PyBullet's link frames to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

_I4 = np.eye(4)
_I3 = np.eye(3)


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """3x3 rotation by ``angle`` (rad) about the unit ``axis`` (Rodrigues)."""
    K = skew(axis)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


@dataclass(frozen=True)
class Chain:
    """Moving joints in order; ``before[k]`` is the fixed 4x4 before joint k, ``after`` after the last."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]  # "revolute" | "prismatic"
    axes: np.ndarray  # (n, 3), joint frame
    before: np.ndarray  # (n, 4, 4)
    after: np.ndarray  # (4, 4)

    @property
    def dof(self) -> int:
        return len(self.names)

    def fk_batch(self, q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """(m, n) joint values -> (m, 4, 4) tip poses, optionally premultiplied by ``base`` (4x4)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        m = q.shape[0]
        T = np.empty((m, 4, 4))
        T[:] = _I4 if base is None else base
        K3, KK3 = self._k3()
        for k in range(self.dof):
            T = T @ self.before[k]
            if self.kinds[k] == "prismatic":
                T[:, :3, 3] += (T[:, :3, :3] @ self.axes[k]) * q[:, k:k + 1]
            else:
                s = np.sin(q[:, k])[:, None, None]
                c = (1.0 - np.cos(q[:, k]))[:, None, None]
                R = _I3 + s * K3[k] + c * KK3[k]
                T[:, :3, :3] = T[:, :3, :3] @ R
        return T @ self.after

    def fk_many(self, q: np.ndarray) -> np.ndarray:
        """(m, n) joint values -> (m, 4, 4) tip poses, as ``fk_batch`` (to rounding) but column by column:
        joints about or along a coordinate axis of their frame mix two columns of the rotation, fixed
        transforms without rotation only add to the position, so the work is a few elementwise
        operations per joint instead of a 4x4 product per configuration (many configurations, such
        as the samples of a segment, at a fraction of the cost)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        m = q.shape[0]
        R = np.empty((m, 3, 3))
        R[:] = _I3
        p = np.zeros((m, 3))
        for k, (shift, turn, prismatic, i, sign, ax) in enumerate(self._columns()):
            for c, v in shift:
                p += R[:, :, c] * v
            if turn is not None:
                R = (R.reshape(m * 3, 3) @ turn).reshape(m, 3, 3)
            if prismatic:
                p += (R[:, :, i] * (sign * q[:, k:k + 1])) if i >= 0 else (R @ ax) * q[:, k:k + 1]
            elif i >= 0:
                j, l = (i + 1) % 3, (i + 2) % 3
                ang = q[:, k:k + 1] if sign > 0 else -q[:, k:k + 1]
                cos, sin = np.cos(ang), np.sin(ang)
                cj, cl = R[:, :, j].copy(), R[:, :, l]
                R[:, :, j] = cj * cos + cl * sin
                R[:, :, l] = cl * cos - cj * sin
            else:
                R = R @ np.stack([rotation(ax, float(x)) for x in q[:, k]])
        A = self.after
        T = np.zeros((m, 4, 4))
        T[:, :3, 3] = p + R @ A[:3, 3]
        T[:, :3, :3] = (R.reshape(m * 3, 3) @ A[:3, :3]).reshape(m, 3, 3)
        T[:, 3, 3] = 1.0
        return T

    def _columns(self) -> list[tuple]:
        """Per joint, made once: the fixed transform's translation terms (column, value) and rotation
        (None if identity), prismatic?, the coordinate axis (-1: a general axis), its sign, the axis."""
        cache = self.__dict__.get("_columns_cache")
        if cache is None:
            cache = []
            for k in range(self.dof):
                B, ax = self.before[k], np.asarray(self.axes[k], dtype=float)
                shift = tuple((c, float(B[c, 3])) for c in range(3) if B[c, 3] != 0.0)
                turn = None if np.array_equal(B[:3, :3], _I3) else np.array(B[:3, :3])
                i = int(np.argmax(np.abs(ax)))
                unit = abs(ax[i]) == 1.0 and np.count_nonzero(ax) == 1
                cache.append((shift, turn, self.kinds[k] == "prismatic", i if unit else -1,
                              float(np.sign(ax[i])), ax))
            object.__setattr__(self, "_columns_cache", cache)
        return cache

    def fk_one(self, q, base: np.ndarray | None = None) -> np.ndarray:
        """FK of one configuration (faster than ``fk_batch`` for a single q): the tip pose, 4x4."""
        T = _I4 if base is None else np.array(base, dtype=float)
        K4, K24 = self._k4()
        for k in range(self.dof):
            v = float(q[k])
            if self.kinds[k] == "prismatic":
                M = np.eye(4)
                M[:3, 3] = self.axes[k] * v
            else:
                M = _I4 + math.sin(v) * K4[k] + (1.0 - math.cos(v)) * K24[k]
            T = T @ self.before[k] @ M
        return T @ self.after

    def _k4(self) -> tuple[np.ndarray, np.ndarray]:
        cache = self.__dict__.get("_k4_cache")
        if cache is None:
            K4 = np.zeros((self.dof, 4, 4))
            K24 = np.zeros((self.dof, 4, 4))
            for k in range(self.dof):
                K = skew(self.axes[k])
                K4[k, :3, :3] = K
                K24[k, :3, :3] = K @ K
            cache = (K4, K24)
            object.__setattr__(self, "_k4_cache", cache)
        return cache

    def _k3(self) -> tuple[list, list]:
        """Per joint the 3x3 cross-product matrix K of its axis and K @ K (Rodrigues' terms), made once."""
        cache = self.__dict__.get("_k3_cache")
        if cache is None:
            K3 = [skew(a) for a in self.axes]
            cache = (K3, [K @ K for K in K3])
            object.__setattr__(self, "_k3_cache", cache)
        return cache

    def joint_frames(self, q: np.ndarray, base: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World axis directions (n, 3) and points on them (n, 3) at one configuration, plus the tip pose."""
        T = np.eye(4) if base is None else np.array(base, dtype=float)
        axes = np.zeros((self.dof, 3))
        points = np.zeros((self.dof, 3))
        for k in range(self.dof):
            T = T @ self.before[k]
            a = self.axes[k]
            axes[k] = T[:3, :3] @ a
            points[k] = T[:3, 3]
            M = np.eye(4)
            if self.kinds[k] == "prismatic":
                M[:3, 3] = a * q[k]
            else:
                M[:3, :3] = rotation(a, q[k])
            T = T @ M
        return axes, points, T @ self.after

    def jacobian(self, q: np.ndarray, base: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Geometric Jacobian (6, n) of the tip (linear rows first) and the tip pose."""
        axes, points, T = self.joint_frames(q, base)
        J = np.zeros((6, self.dof))
        p = T[:3, 3]
        for k in range(self.dof):
            if self.kinds[k] == "prismatic":
                J[:3, k] = axes[k]
            else:
                J[:3, k] = np.cross(axes[k], p - points[k])
                J[3:, k] = axes[k]
        return J, T
