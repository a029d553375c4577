"""Transit and transfer paths between two configurations in a scene: direct segment, via
configurations (the TCP lifted out, the arm folded), then RRT-Connect (OMPL, in ``rrt``).

Results are cached per (start, goal, scene); a failure is final only for a budget no larger than
the one it failed with. Query seeds derive from the query itself, so a path does not depend on
the order of queries. Budgets are *nominal seconds*: RRT-Connect gets a fixed iteration count per
second (``rrt.ITERATIONS_PER_SECOND``), so the same query gives the same path on any machine.
"""

from __future__ import annotations

import time
import zlib
from typing import Optional, Sequence

import numpy as np

from .checker import FINE, CollisionService, SceneChecker
from .reach import ReachService
from .rrt import plan_joint_path
from .scene import Scene
from .stats import MotionStats

LIFT_HEIGHTS = (0.15, 0.3, 0.6)  # m: via configurations with the TCP moved out, tried before RRT-Connect
COARSE = 4  # RRT-Connect grows its trees checking edges this many times coarser; the path found is then
            # checked at the planning spacing (and FINE-times finer), so only the search is coarse


class TransitPlanner:
    """Joint-space paths of one robot among the scenes of ``collision``; counts queries in ``stats``.

    ``budget``: default nominal seconds of RRT-Connect effort per query (``PlanRequest.rrt_time_limit``).
    """

    def __init__(self, kin, reach: ReachService, collision: CollisionService, stats: MotionStats,
                 budget: float, seed: int = 0) -> None:
        self.kin = kin
        self.reach = reach
        self.collision = collision
        self.stats = stats
        self.budget = float(budget)
        self.seed = int(seed)
        self.home = reach.home
        self._results: dict[tuple, tuple] = {}

    def plan(self, q_from: np.ndarray, q_to: np.ndarray, scene: Scene, budget: Optional[float] = None,
             stats: Optional[dict] = None, leave=None, arrive=None, fine: bool = True) -> Optional[list[np.ndarray]]:
        """A collision-free path from ``q_from`` to ``q_to`` in ``scene``, or None within ``budget``.

        Before RRT-Connect, the direct segment and a few via configurations are tried: the TCP
        moved from ``q_from`` along ``leave`` and into ``q_to`` against ``arrive`` (world unit
        vectors, e.g. the place-approach direction), or lifted straight up, by 0.15-0.6 m.
        ``stats`` receives the query's ``status`` (and ``cached`` when answered from the cache).
        ``fine``: the path is re-checked ``FINE`` times finer (re-planned at that spacing if it grazes)
        before it is returned; False (a search-time reachability test, whose path no plan carries):
        checked at the planning spacing only, the fine re-check left to whoever asks the same query
        with ``fine`` (a plan's own connection), answered from the cache.
        """
        t0 = time.perf_counter()
        q_from, q_to = np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float)
        self.stats.motion_queries += 1
        if scene.held is None:
            check = self.collision.checker(scene)
            self.collision.show(scene)
        else:
            self.collision.show_afresh(scene)
            check = _ShownChecker(self.collision, scene)
        lo, hi = self.joint_bounds(q_from, q_to)
        st = stats if stats is not None else {}
        held = scene.held
        key = (np.round(q_from, 9).tobytes(), np.round(q_to, 9).tobytes(), scene.built,
               None if held is None else (held.element, held.key))
        limit = float(budget if budget is not None else self.budget)
        seed = self._query_seed(q_from, q_to, scene)
        if key in self._results:
            path, status, tried, fine_ok = self._results[key]
            if path is not None and fine and not fine_ok:  # found by a reachability test: re-checked now
                if self._fine_free(path, check, known=True):
                    self._results[key] = (path, status, tried, True)
                else:
                    path = self._plan_fine(q_from, q_to, check, lo, hi, limit, seed,
                                           self.via_candidates(q_from, q_to, leave, arrive), st)
                    self._results[key] = (path, st.get("status", ""), limit, True)
                    self.stats.time_in["transfer" if held is not None else "transit"] += time.perf_counter() - t0
                    return path
            if path is not None or tried >= limit:  # a failure is final only for a budget no larger
                st.update(status=status, time=0.0, states_checked=0, motions_checked=0, cached=True)
                self.stats.cache_hits += 1
                return None if path is None else [q.copy() for q in path]
        via = self.via_candidates(q_from, q_to, leave, arrive)
        res_c, ang_c = self.collision.resolution * COARSE, self.collision.angle_step * COARSE

        def interior(a, b) -> bool:
            return check.segment_free(a, b, ends=False)

        def interior_coarse(a, b) -> bool:
            return check.segment_free(a, b, res_c, ang_c, ends=False)

        path = plan_joint_path(q_from, q_to, check.is_free, check.segment_free, lo, hi, limit, seed, via=via, stats=st,
                               segment_interior=interior, coarse_interior=interior_coarse)
        if path is not None and fine and not self._fine_free(path, check):
            path = self._plan_fine(q_from, q_to, check, lo, hi, limit, seed, via, st)
        self._results[key] = (path, st.get("status", ""), limit, fine)
        self.stats.time_in["transfer" if held is not None else "transit"] += time.perf_counter() - t0
        return path

    def _plan_fine(self, q_from, q_to, check, lo, hi, limit: float, seed: int, via, st: dict
                   ) -> Optional[list[np.ndarray]]:
        """A path grazed between the planning samples: plan again with the fine spacing throughout."""
        res, ang = self.collision.resolution / FINE, self.collision.angle_step / FINE

        def seg_fine(a, b) -> bool:
            return check.segment_free(a, b, res, ang)

        def interior_fine(a, b) -> bool:
            return check.segment_free(a, b, res, ang, ends=False)

        path = plan_joint_path(q_from, q_to, check.is_free, seg_fine, lo, hi, limit, seed + 1, via=via, stats=st,
                               segment_interior=interior_fine)
        st["status"] = f"{st.get('status', '')} (re-planned at the fine spacing)"
        return path

    def _query_seed(self, q_from, q_to, scene: Scene) -> int:
        blob = np.round(np.r_[q_from, q_to], 9).tobytes() + repr(
            (sorted(scene.built), None if scene.held is None else scene.held.element)).encode()
        return zlib.crc32(blob, self.seed & 0xFFFFFFFF)

    def _fine_free(self, path: Sequence[np.ndarray], check, known: bool = False) -> bool:
        """Every segment of ``path`` free at ``FINE``-times finer spacing. Every segment was found free at
        the planning spacing in this scene as the path was planned, so only the new samples are checked:
        the world knows that while it shows the scene still, ``known`` says so for a cached path."""
        res, ang = self.collision.resolution / FINE, self.collision.angle_step / FINE
        at = (self.collision.resolution, self.collision.angle_step) if known else None
        return all(check.segment_free(a, b, res, ang, ends=False, checked_at=at)
                   for a, b in zip(path[:-1], path[1:]))

    def joint_bounds(self, q_from: np.ndarray, q_to: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sampling bounds: the joint limits, with joints of more than one turn narrowed to +-pi around the query."""
        lo, hi = np.array(self.kin.lower, dtype=float), np.array(self.kin.upper, dtype=float)
        wide = (hi - lo) > 2 * np.pi + 1e-9
        a, b = np.minimum(q_from, q_to) - np.pi, np.maximum(q_from, q_to) + np.pi
        lo[wide] = np.maximum(lo[wide], a[wide])
        hi[wide] = np.minimum(hi[wide], b[wide])
        return lo, hi

    def parked(self, q: np.ndarray) -> np.ndarray:
        """``q`` with the arm joints after the first (base rotation) as at home: folded, out of the way."""
        p = self.home.copy()
        k = 2 if self.kin.has_track else 1
        p[:k] = q[:k]
        return p

    def via_candidates(self, q_from: np.ndarray, q_to: np.ndarray, leave=None, arrive=None
                       ) -> list[list[np.ndarray]]:
        """Intermediate configurations tried before RRT: move the TCP out of the structure along the
        primitive's own direction (or straight up) on both sides, then join."""
        shifted = self.reach.shifted
        up = np.array([0.0, 0.0, 1.0])
        outs = [np.asarray(v, dtype=float) for v in (leave, up) if v is not None]
        ins = [-np.asarray(v, dtype=float) for v in (arrive,) if v is not None] + [up]
        out: list[list[np.ndarray]] = []
        # the arm folded as at home, at each end's track and base rotation: over the structure
        pa, pb = self.parked(q_from), self.parked(q_to)
        out.append([pa, pb])
        for v in ins:
            b_up = shifted(q_to, v * LIFT_HEIGHTS[1])
            for u in outs:
                a_up = shifted(q_from, u * LIFT_HEIGHTS[1])
                for mids in ([a_up, pa, pb, b_up], [pa, pb, b_up], [a_up, pa, pb]):
                    if all(m is not None for m in mids):
                        out.append(mids)
        for h in LIFT_HEIGHTS:
            for u in outs:
                for v in ins:
                    a, b = shifted(q_from, u * h), shifted(q_to, v * h)
                    if a is not None and b is not None:
                        out.append([a, b])
            for v in ins:
                b = shifted(q_to, v * h)
                if b is not None:
                    out.append([b])
                    if v is not ins[-1]:  # out along the approach, then up: two moves into the goal
                        c = shifted(b, up * LIFT_HEIGHTS[-1])
                        a = shifted(q_from, outs[0] * h)
                        if c is not None and a is not None:
                            out.append([a, c, b])
            for u in outs:
                a = shifted(q_from, u * h)
                if a is not None:
                    out.append([a])
        return out


class _ShownChecker(SceneChecker):
    """A checker of the scene the world shows already (put there by ``show_afresh``)."""

    def __init__(self, service: CollisionService, scene: Scene) -> None:
        super().__init__(service, scene)
        self._world = service.world

    def is_free(self, q: np.ndarray) -> bool:
        self.service.stats.collision_checks += 1
        return bool(self._world.is_free(q))

    def segment_free(self, qa: np.ndarray, qb: np.ndarray, resolution: Optional[float] = None,
                     angle_step: Optional[float] = None, ignore=(), ends: bool = True,
                     checked_at: Optional[tuple[float, float]] = None) -> bool:
        svc = self.service
        svc.stats.collision_checks += 1
        return bool(self._world.segment_free(qa, qb, ignore_elements=tuple(ignore),
                                             resolution=resolution or svc.resolution,
                                             angle_step=angle_step or svc.angle_step, include_ends=ends,
                                             checked_at=checked_at))
