"""Failures that hold whatever is built (issue 14): remembered by the planner, never re-checked.

A configuration in robot self-collision stays so in every partial structure, and an extrusion
candidate none of whose IK solutions can be followed (no IK, self-collision) fails everywhere. The
planner remembers both; these tests hold the memo to the verdict a fresh planner gives (same
answer, same reason), with real PyBullet and IK, and to the exact world of ``barcli check``
(independent truth: its fresh closest points). Also: the printed part of an element is one set
of PyBullet bodies for both print directions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from barcli.collision import Contact, CollisionWorld
from barcli.collision.world import PIECE_LENGTH
from barcli.fea import StructuralModel
from barcli.importers.benchmark import load_case, read_cases
from barcli.model import PlanRequest
from barcli.motion import MotionPlanner
from barcli.motion.element_plan import choice_key
from barcli.motion.processes import extrusion
from barcli.motion.scene import Scene
from barcli.robot import load_cell

CASE = "topopt-101_tiny"  # the TopOpt extrusion vault (76 elements), on the IRB 120 with an extruder


@pytest.fixture(scope="module")
def vault(shared_cases):
    case = load_case(shared_cases, CASE, read_cases(shared_cases))
    return case, load_cell(case.cell)


def _planner(case, cell) -> MotionPlanner:
    req = PlanRequest(process=case.process, tolerance=case.tolerance, seed=0)
    return MotionPlanner(cell, case.network, req, seed=0, structure=StructuralModel.from_network(case.network))


def _configurations(kin, n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(kin.lower, dtype=float), np.asarray(kin.upper, dtype=float)
    lo, hi = np.maximum(lo, -math.pi), np.minimum(hi, math.pi)
    return lo + (hi - lo) * rng.random((n, len(lo)))


def _pose(R: np.ndarray, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.asarray(p, dtype=float)
    return T


def test_a_remembered_self_collision_is_the_verdict_of_a_fresh_checker(vault) -> None:
    """Configurations colliding with themselves (or the floor) in one partial structure get the same
    reason in another without a collision query, the reason a fresh planner gives there; the exact
    world finds those pairs overlapping too; configurations that collide only with built elements are
    not remembered (they are free with nothing built)."""
    case, cell = vault
    ids = case.network.bar_ids
    full, half = frozenset(ids), frozenset(ids[: len(ids) // 2])
    nozzle = Contact("nozzle", ids[-1])
    with _planner(case, cell) as a, _planner(case, cell) as b, \
            CollisionWorld(cell, case.network, exact=True) as exact:
        # random configurations (many fold onto themselves) and the nozzle tip on each element's midpoint
        down = np.diag([1.0, -1.0, -1.0])
        tips = [q for j in ids[::3] for q in a.kin.ik(_pose(down, case.network.bar(j).axis.midpoint))[:2]]
        qs = list(_configurations(a.kin, 300)) + tips
        here, there = a.collision.checker(Scene(full, None, nozzle)), a.collision.checker(Scene(half, None, nozzle))
        first = [here.reason(q) for q in qs]
        fixed = [i for i, q in enumerate(qs) if here.fixed(q, ask=False)]
        only_built = [i for i, q in enumerate(qs) if first[i] and not here.fixed(q, ask=False)]
        assert len(fixed) >= 20 and len(only_built) >= 5, (len(fixed), len(only_built))
        hits = a.stats.fixed_hits
        again = [there.reason(qs[i]) for i in fixed]
        assert a.stats.fixed_hits == hits + len(fixed)  # answered from the memo
        fresh = b.collision.checker(Scene(half, None, nozzle))
        assert again == [fresh.reason(qs[i]) for i in fixed] == [first[i] for i in fixed]
        assert all(not there.is_free(qs[i]) and not fresh.is_free(qs[i]) for i in fixed)
        # independent truth: the exact world (true shapes) has the remembered pair among its violations
        exact.set_built([])
        exact.set_contact(nozzle)
        for i in fixed:
            if first[i] == "outside joint limits":
                continue
            pairs = {(p.a, p.b) for p in exact.distances(qs[i]) if p.violates}
            name_a, name_b = first[i].split(" vs ")
            assert (name_a, name_b) in pairs or (name_b, name_a) in pairs, (first[i], pairs)
        # collisions with built elements only: not remembered, and free where nothing is built
        empty = b.collision.checker(Scene(frozenset(), None, nozzle))
        assert all("element" in first[i] for i in only_built)
        assert sum(empty.reason(qs[i]) == "" for i in only_built) == len(only_built)


def _choices(mp: MotionPlanner, element: int, built: frozenset, limit: int = 10 ** 6) -> tuple[list, str]:
    """The candidates the extrusion generator yields (choice keys, in order, up to ``limit``) and its
    closing reason ("" if it was not exhausted)."""
    gen = extrusion.candidates(mp.elements.ctx, element, built - {element}, True, set())
    out: list = []
    while len(out) < limit:
        try:
            out.append(next(gen).parameters["choice"])
        except StopIteration as stop:
            return out, stop.value
    return out, ""


def test_doomed_extrusion_candidates_fail_for_a_fresh_planner_too(vault) -> None:
    """Elements 11 and 26 of the vault cannot be printed with the rest standing: every nozzle
    candidate there fails by itself (no IK at the start node or along the print, self-collision).
    Remembered once, they fail in other partial structures at once (no collision check at all),
    with the same closing reason a fresh planner (no memo) gives after checking everything."""
    case, cell = vault
    net = case.network
    full = frozenset(net.bar_ids)
    rng = np.random.default_rng(0)
    with _planner(case, cell) as a, _planner(case, cell) as b:
        for e in (11, 26):
            assert a.plan_element(e, full - {e}) is None
        memo = a.elements.ctx.memo[extrusion.DOOMED]
        doomed = {k for k, why in memo.items() if why}
        assert {k[0] for k in doomed} == {11, 26} and len(doomed) >= 60, len(doomed)
        for e in (11, 26):
            for k in (1, 3):
                built = full - {e} - frozenset(int(x) for x in rng.choice(net.bar_ids, size=k, replace=False))
                n0, n1 = net.bar(e).nodes
                keys = [(e, choice_key(d, o.away, (o.yaw,)), np.round(np.eye(4), 12).tobytes(), True)
                        for o in a.elements.ctx.samplers.orientations(e, built - {e}, cell.floor_z)
                        for d in ((n0, n1), (n1, n0))]
                assert keys and all(k in doomed for k in keys)  # every candidate there is remembered
                checks = a.stats.collision_checks
                got = _choices(a, e, built)
                assert a.stats.collision_checks == checks  # failed at once
                fresh = _choices(b, e, built)
                assert got == fresh and got[0] == [], (got, fresh)
                assert got[1].startswith(f"all {len(keys)} nozzle orientations and directions failed")


def test_remembered_failures_change_no_candidate(vault) -> None:
    """With the memo filled by the queries of elements 20 and 51 in the full structure (over a hundred
    doomed candidates), they offer, in other partial structures, the very candidates (in order) of a
    fresh planner, the doomed ones skipped in between."""
    case, cell = vault
    net = case.network
    full = frozenset(net.bar_ids)
    with _planner(case, cell) as a, _planner(case, cell) as b:
        for e in (20, 51):
            a.plan_element(e, full - {e})
        doomed = {k[:2] for k, why in a.elements.ctx.memo[extrusion.DOOMED].items() if why}
        assert len(doomed) >= 100, len(doomed)
        for e, gone in ((20, (21, 52)), (51, (50,))):
            built = full - {e} - set(gone)
            got, fresh = _choices(a, e, built, 4), _choices(b, e, built, 4)
            assert got == fresh and len(got[0]) == 4
            assert not any((e, k) in doomed for k in got[0])
            n0, n1 = net.bar(e).nodes
            keys = [choice_key(d, o.away, (o.yaw,))
                    for o in a.elements.ctx.samplers.orientations(e, built - {e}, cell.floor_z)
                    for d in ((n0, n1), (n1, n0))]
            skipped = sum((e, k) in doomed for k in keys[:keys.index(got[0][-1])])
            assert skipped >= 4, skipped  # doomed candidates skipped before the fourth
        assert sum(k[0] == 20 for k in doomed) >= 40


def test_the_printed_part_is_one_set_of_bodies_for_both_directions(vault) -> None:
    """Printing an element from either end shows the same PyBullet bodies (ceil(L / PIECE_LENGTH)
    of them, numbered from the print's start), so alternating directions re-creates nothing, and the
    world answers as a fresh world printing only that direction."""
    case, cell = vault
    net = case.network
    e = 20
    bar = net.bar(e)
    s, t = np.asarray(bar.axis.start, dtype=float), np.asarray(bar.axis.end, dtype=float)
    n = math.ceil(float(np.linalg.norm(t - s)) / PIECE_LENGTH)
    with CollisionWorld(cell, net) as w:
        forward = w._element_pieces(e, s)
        backward = w._element_pieces(e, t)
        assert len(forward) == len(backward) == n
        assert [p[0] for p in backward] == [p[0] for p in reversed(forward)]
        L = float(np.linalg.norm(t - s))
        assert [p[1] for p in backward] == pytest.approx([L - p[2] for p in reversed(forward)], abs=1e-15)
        assert w._element_pieces(e, s) is forward  # nothing re-created
    built = frozenset(net.bar_ids) - {e} - {21, 52}
    with _planner(case, cell) as a:
        gen = extrusion.candidates(a.elements.ctx, e, built, True, set())
        cands = [next(gen) for _ in range(6)]
        prints = {c.direction: c.motions[1] for c in cands}  # the extrude phase, per direction
        assert len(prints) == 2
        qs = _configurations(a.kin, 100, seed=5)
        got = {d: [] for d in prints}
        for k in range(3):  # the directions alternate
            for d, m in prints.items():
                check = a.collision.checker(Scene(built, None, m.contact))
                got[d].append([check.reason(q) for q in list(m.configs) + list(qs[k::3])])
    for d, m in prints.items():
        with _planner(case, cell) as b:  # a fresh world, printing in this direction only
            check = b.collision.checker(Scene(built, None, m.contact))
            fresh = [[check.reason(q) for q in list(m.configs) + list(qs[k::3])] for k in range(3)]
        assert got[d] == fresh
        assert not any(fresh[0][:len(m.configs)])  # the print itself is free
        assert any(r for f in fresh for r in f)
