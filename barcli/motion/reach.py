"""IK and Cartesian paths of one robot, cached by pose (they do not depend on the scene).

Collision checks are the caller's: ``free_solutions`` and ``follow`` take a ``SceneChecker``.
"""

from __future__ import annotations

from collections import Counter
from typing import Optional, Sequence

import numpy as np

from .cartesian import MAX_JOINT_STEP, follow_poses
from .checker import SceneChecker
from .stats import MotionStats

N_TRACK_SAMPLES = 4  # track values tried by IK at a primitive's first pose


class ReachService:
    """IK solutions, nearest-branch IK and Cartesian IK paths of ``kin``; counts IK calls in ``stats``."""

    def __init__(self, kin, stats: MotionStats, max_joint_step: float = MAX_JOINT_STEP) -> None:
        self.kin = kin
        self.stats = stats
        self.home = np.array(kin.home, dtype=float)
        self.max_joint_step = max_joint_step
        self._ik: dict[bytes, list[np.ndarray]] = {}
        self._paths: dict[tuple, tuple] = {}
        self._ordered: dict[bytes, list[np.ndarray]] = {}

    def solutions(self, T_tcp: np.ndarray) -> list[np.ndarray]:
        """Every IK solution of a TCP pose (track sampled), cached by pose."""
        key = np.round(np.asarray(T_tcp)[:3], 9).tobytes()
        sols = self._ik.get(key)
        if sols is None:
            self.stats.ik_calls += 1
            sols = self.kin.ik(T_tcp, n_track_samples=N_TRACK_SAMPLES)
            self._ik[key] = sols
        return sols

    def ordered_solutions(self, T_tcp: np.ndarray) -> list[np.ndarray]:
        """The IK solutions of a TCP pose in the order ``free_solutions`` tries them: nearest home first
        (time-weighted), one per wrist class (+-2 pi twins collide alike); cached by pose."""
        key = np.round(np.asarray(T_tcp)[:3], 9).tobytes()
        got = self._ordered.get(key)
        if got is None:
            sols = self.solutions(T_tcp)
            w = 1.0 / np.asarray(self.kin.max_velocity, dtype=float)
            cost = [float(np.sum(((q - self.home) * w) ** 2)) for q in sols]  # time-weighted L2: no ties
            order = sorted(range(len(sols)), key=lambda i: (round(cost[i], 12), i))
            seen: set = set()
            got = []
            for i in order:
                twin = tuple(np.round(np.remainder(sols[i] + np.pi, 2 * np.pi), 6))
                if twin not in seen:
                    seen.add(twin)
                    got.append(sols[i])
            self._ordered[key] = got
        return got

    def free_solutions(self, T_tcp: np.ndarray, check: SceneChecker, ignore: Sequence[int], limit: int,
                       what: str) -> tuple[list[np.ndarray], str]:
        """Up to ``limit`` collision-free IK solutions of a TCP pose, nearest home first, one per wrist class."""
        sols = self.ordered_solutions(T_tcp)
        if not sols:
            return [], f"unreachable: no IK solution for the {what}"
        free: list[np.ndarray] = []
        reasons: Counter = Counter()
        tried = 0
        for q in sols:
            tried += 1
            why = check.reason(q, ignore)
            if why:
                reasons[why] += 1
                continue
            free.append(q)
            if len(free) >= limit:
                break
        if not free:
            top = ", ".join(w for w, _ in reasons.most_common(2))
            return [], f"{what} in collision ({tried} IK solutions): {top}"
        return free, ""

    def near(self, T_tcp: np.ndarray, q_ref: np.ndarray) -> Optional[np.ndarray]:
        """The IK solution nearest ``q_ref`` with the same track value, or None."""
        self.stats.ik_calls += 1
        track = float(q_ref[0]) if self.kin.has_track else None
        return self.kin.ik_closest(T_tcp, q_ref, track=track)

    def follow(self, poses: Sequence[np.ndarray], q0: np.ndarray, check: Optional[SceneChecker] = None
               ) -> tuple[Optional[list[np.ndarray]], str]:
        """Configurations along TCP ``poses`` from ``q0`` on one IK branch, track fixed (see ``cartesian``).

        With ``check``, each new configuration is collision-checked on the way, so a colliding path
        stops at its first bad waypoint.
        """
        key = (np.round(np.asarray(poses)[:, :3], 9).tobytes(), np.round(q0, 9).tobytes())
        hit = self._paths.get(key)
        if hit is None:  # the IK path depends on the poses only: solve once, check per query
            track = float(q0[0]) if self.kin.has_track else None

            def closest(T, q_ref):
                return self.kin.ik_closest(T, q_ref, track=track)

            counter = [0]
            hit = follow_poses(poses, q0, closest, self.max_joint_step, counter=counter)
            self.stats.ik_calls += counter[0]
            self._paths[key] = hit
        path, why = hit
        if path is None:
            return None, why
        if check is not None:
            for k in range(1, len(path)):
                why = check.reason(path[k])
                if why:
                    return None, f"{why} at waypoint {k}/{len(path) - 1}"
        return [q.copy() for q in path], ""

    def shifted(self, q: np.ndarray, d: np.ndarray) -> Optional[np.ndarray]:
        """The configuration with the TCP moved by ``d`` (m, world), same orientation and track, nearest ``q``."""
        T = self.kin.fk(q)
        T[:3, 3] += d
        return self.near(T, q)

    def tcp_direction(self, configs: Sequence[np.ndarray]) -> Optional[np.ndarray]:
        """Unit direction the TCP moves from the first to the last of ``configs`` (None if it does not)."""
        if len(configs) < 2:
            return None
        d = self.kin.fk(configs[-1])[:3, 3] - self.kin.fk(configs[0])[:3, 3]
        n = float(np.linalg.norm(d))
        return d / n if n > 1e-6 else None
