"""RRT-Connect wrapper on toy joint spaces with analytic box obstacles (exact segment tests)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from barcli.motion.rrt import plan_joint_path


def _segment_hits_box(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Exact: does the segment a-b meet the open box (lo, hi)? (slab method)"""
    t0, t1 = 0.0, 1.0
    d = b - a
    for i in range(a.size):
        if abs(d[i]) < 1e-15:
            if not (lo[i] < a[i] < hi[i]):
                return False
            continue
        u, v = (lo[i] - a[i]) / d[i], (hi[i] - a[i]) / d[i]
        if u > v:
            u, v = v, u
        t0, t1 = max(t0, u), min(t1, v)
        if t0 >= t1:
            return False
    return True


class BoxWorld:
    """Axis-aligned box obstacles in an n-D joint space."""

    def __init__(self, boxes):
        self.boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]
        self.states = 0

    def is_valid(self, q) -> bool:
        self.states += 1
        q = np.asarray(q)
        return not any(np.all(q > lo) and np.all(q < hi) for lo, hi in self.boxes)

    def segment_valid(self, a, b) -> bool:
        a, b = np.asarray(a, float), np.asarray(b, float)
        return not any(_segment_hits_box(a, b, lo, hi) for lo, hi in self.boxes)


def _assert_path_ok(path, world, qs, qg, lower, upper):
    assert path is not None
    assert np.allclose(path[0], qs) and np.allclose(path[-1], qg)
    for q in path:
        assert np.all(q >= np.asarray(lower) - 1e-12) and np.all(q <= np.asarray(upper) + 1e-12)
    for a, b in zip(path[:-1], path[1:]):
        assert world.segment_valid(a, b)
        # independent re-check: dense sampling at 1 mm in joint space
        n = int(np.ceil(np.linalg.norm(b - a) / 1e-3)) + 1
        assert all(world.is_valid(a + (b - a) * t) for t in np.linspace(0.0, 1.0, n))


WALL_2D = [((0.4, -0.1), (0.6, 0.8))]


def test_2d_wall_detour_is_collision_free_and_shortened():
    world = BoxWorld(WALL_2D)
    qs, qg = np.array([0.1, 0.1]), np.array([0.9, 0.1])
    stats = {}
    path = plan_joint_path(qs, qg, world.is_valid, world.segment_valid, [0, 0], [1, 1], 2.0, seed=3, stats=stats)
    _assert_path_ok(path, world, qs, qg, [0, 0], [1, 1])
    assert stats["status"] == "solved" and stats["motions_checked"] > 0
    # the shortest detour passes over the wall's top corners (0.4, 0.8) and (0.6, 0.8)
    shortest = np.hypot(0.3, 0.7) * 2 + 0.2
    length = sum(np.linalg.norm(b - a) for a, b in zip(path[:-1], path[1:]))
    assert shortest - 1e-9 <= length < 1.15 * shortest
    assert len(path) <= 6


def test_same_seed_same_path_and_direct_segment_shortcut():
    world = BoxWorld(WALL_2D)
    args = ([0.1, 0.1], [0.9, 0.1], world.is_valid, world.segment_valid, [0, 0], [1, 1], 2.0)
    p1 = plan_joint_path(*args, seed=11)
    p2 = plan_joint_path(*args, seed=11)
    assert len(p1) == len(p2) and all(np.array_equal(a, b) for a, b in zip(p1, p2))
    stats = {}
    direct = plan_joint_path([0.1, 0.1], [0.1, 0.9], world.is_valid, world.segment_valid, [0, 0], [1, 1],
                             stats=stats)
    assert stats["status"] == "direct" and len(direct) == 2


def test_7d_narrow_window():
    # a wall across q0 in (0.45, 0.55) with one window |q_i - 0.8| < 0.15 for i = 1..6
    lo, hi = np.zeros(7), np.ones(7)
    boxes = []
    for i in range(1, 7):
        for side in (0, 1):
            blo, bhi = np.full(7, -0.1), np.full(7, 1.1)
            blo[0], bhi[0] = 0.45, 0.55
            if side == 0:
                bhi[i] = 0.65
            else:
                blo[i] = 0.95
            boxes.append((blo, bhi))
    world = BoxWorld(boxes)
    qs, qg = np.full(7, 0.1), np.r_[0.9, np.full(6, 0.1)]
    assert not world.segment_valid(qs, qg)
    path = plan_joint_path(qs, qg, world.is_valid, world.segment_valid, lo, hi, 30.0, seed=1)  # 6000 iterations
    _assert_path_ok(path, world, qs, qg, lo, hi)
    crossing = [q for q in path if 0.45 < q[0] < 0.55]
    for a, b in zip(path[:-1], path[1:]):  # every segment crossing the wall plane goes through the window
        if (a[0] - 0.5) * (b[0] - 0.5) < 0:
            t = (0.5 - a[0]) / (b[0] - a[0])
            crossing.append(a + (b - a) * t)
    assert crossing and all(np.all(np.abs(c[1:] - 0.8) < 0.15) for c in crossing)


def test_enclosed_goal_fails_cleanly():
    ring = [((0.6, 0.6), (0.9, 0.65)), ((0.6, 0.85), (0.9, 0.9)), ((0.6, 0.6), (0.65, 0.9)), ((0.85, 0.6), (0.9, 0.9))]
    world = BoxWorld(ring)
    stats = {}
    path = plan_joint_path([0.1, 0.1], [0.75, 0.75], world.is_valid, world.segment_valid, [0, 0], [1, 1], 0.3,
                           seed=0, stats=stats)
    assert path is None and stats["status"].startswith("no path within 0.3 s")


@pytest.mark.parametrize("goal, why", [((0.5, 0.5), "goal in collision"), ((1.5, 0.5), "goal outside joint limits")])
def test_invalid_goal_is_reported(goal, why):
    world = BoxWorld(WALL_2D)
    stats = {}
    assert plan_joint_path([0.1, 0.1], goal, world.is_valid, world.segment_valid, [0, 0], [1, 1], 0.5,
                           stats=stats) is None
    assert stats["status"] == why


def test_a_slow_checker_gets_the_same_effort_as_a_fast_one():
    """The effort is an iteration count, never the wall clock: a loaded machine plans the same."""
    ring = [((0.6, 0.6), (0.9, 0.65)), ((0.6, 0.85), (0.9, 0.9)), ((0.6, 0.6), (0.65, 0.9)), ((0.85, 0.6), (0.9, 0.9))]
    fast, slow = BoxWorld(ring), BoxWorld(ring)

    def slow_valid(q) -> bool:  # a check 30 ms slow, as on a machine loaded many times over
        time.sleep(0.03)
        return slow.is_valid(q)

    runs = []
    for world, valid in ((fast, fast.is_valid), (slow, slow_valid)):
        stats = {}
        path = plan_joint_path([0.1, 0.1], [0.75, 0.75], valid, world.segment_valid, [0, 0], [1, 1], 0.05,
                               seed=4, stats=stats)
        runs.append((path, stats["iterations"], world.states))
    assert runs[0][0] is None and runs[1][0] is None  # the goal is enclosed: the whole budget is spent
    assert runs[0][1:] == runs[1][1:]


class SampledWorld(BoxWorld):
    """Segments checked as the collision layer does: samples every 0.01 rad, ends included; every
    configuration checked is recorded."""

    def __init__(self, boxes):
        super().__init__(boxes)
        self.seen: list[bytes] = []

    def is_valid(self, q) -> bool:
        self.seen.append(np.asarray(q, float).tobytes())
        return super().is_valid(q)

    def _samples(self, a, b, ends: bool) -> bool:
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(1, int(np.ceil(np.abs(b - a).max() / 0.01)))
        ks = range(n + 1) if ends else range(1, n)
        return all(self.is_valid(a + (b - a) * (k / n)) for k in ks)

    def segment_valid(self, a, b) -> bool:
        return self._samples(a, b, True)

    def interior(self, a, b) -> bool:
        return self._samples(a, b, False)


@pytest.mark.parametrize("via", [False, True])
def test_segment_interior_checks_each_configuration_once_and_keeps_the_path(via) -> None:
    """With ``segment_interior`` the ends of a segment that ``is_valid`` has passed (start, goal, via
    configurations, tree nodes) are not checked again: the same path as checking every segment whole,
    bit for bit, with fewer checks (the wall makes RRT-Connect work; with via, a via path that fails
    then one that passes), and the path passes a dense re-check."""
    boxes = [((0.4, -0.1, -1.0), (0.6, 0.8, 1.0))]
    qs, qg = np.array([0.1, 0.3, 0.0]), np.array([0.9, 0.3, 0.0])
    lo, hi = [-1.0] * 3, [1.0] * 3
    mids = [[[0.5, 0.5, 0.0]], [[0.3, 0.95, 0.0], [0.7, 0.95, 0.0]]] if via else []
    paths, counts = [], []
    for interior in (False, True):
        w = SampledWorld(boxes)
        st = {}
        path = plan_joint_path(qs, qg, w.is_valid, w.segment_valid, lo, hi, budget=2.0, seed=4, via=mids, stats=st,
                               segment_interior=w.interior if interior else None)
        assert st["status"] == ("via" if via else "solved")
        paths.append(path)
        counts.append(len(w.seen))
        if interior and via:
            # a configuration checked twice only where the first via path failed before reaching it
            assert len(w.seen) - len(set(w.seen)) <= 2
    assert len(paths[0]) == len(paths[1]) and all(np.array_equal(a, b) for a, b in zip(*paths))
    assert counts[1] < counts[0]
    _assert_path_ok(paths[1], BoxWorld(boxes), qs, qg, lo, hi)
