"""The backward search: completeness against exhaustive enumeration, and real FEA plans."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from barcli.search import RegressionSearch, StructureVerdict
from barcli.search.heuristics import stiffness_sequence
from barcli.search.planner import plan_construction


def _toy(n: int, seed: int):
    """Random precedence rules: each element needs up to two elements that come before it in a
    hidden order, and may be blocked by one random element already being built; a partial
    structure holding exactly one element of a 'bad pair' is too soft."""
    rng = np.random.default_rng(seed)
    hidden = rng.permutation(n).tolist()
    needs = {e: set(rng.choice(hidden[:i], size=min(i, int(rng.integers(0, 3))), replace=False).tolist())
             if i else set() for i, e in enumerate(hidden)}
    blockers = {e: ({int(rng.choice([x for x in range(n) if x != e]))} if rng.random() < 0.3 else set())
                for e in range(n)}
    bad_pair = frozenset(rng.choice(n, size=2, replace=False).tolist()) if rng.random() < 0.5 else frozenset()

    def stiff(P: frozenset) -> StructureVerdict:
        ok = not (bad_pair and len(P & bad_pair) == 1 and len(P) < n - 1)
        return StructureVerdict(ok, 0.0 if ok else 1.0, "" if ok else "soft")

    def placeable(e: int, built: frozenset):
        return True if needs[e] <= built and not (blockers[e] & built) else None

    return stiff, placeable


def _brute_force_exists(n, stiff, placeable) -> bool:
    for order in itertools.permutations(range(n)):
        built: frozenset = frozenset()
        ok = True
        for e in order:
            if placeable(e, built) is None:
                ok = False
                break
            built = built | {e}
            if not stiff(built).ok:
                ok = False
                break
        if ok:
            return True
    return False


@pytest.mark.parametrize("seed", range(40))
def test_search_is_complete_against_exhaustive_enumeration(seed):
    n = 6
    stiff, placeable = _toy(n, seed)
    truth = _brute_force_exists(n, stiff, placeable)
    search = RegressionSearch(frozenset(range(n)), stiff, placeable, heuristic=lambda e, P: -e)
    out = search.run()
    assert out.found == truth
    if out.found:
        built: frozenset = frozenset()
        for e in out.sequence:  # replay forward: every step legal
            assert placeable(e, built) is not None
            built = built | {e}
            assert stiff(built).ok
        assert sorted(out.sequence) == list(range(n))
    else:
        assert out.stop_reason == "exhausted"


def test_ban_finds_another_order():
    n = 5
    search = RegressionSearch(frozenset(range(n)), lambda P: StructureVerdict(True), lambda e, b: True,
                              heuristic=lambda e, P: float(e))
    first = search.run()
    assert first.found
    search.ban(first.removal_order, 2)
    second = search.run()
    assert second.found and second.removal_order[:3] != first.removal_order[:3]
    assert sorted(second.removal_order) == list(range(n))


@pytest.fixture(scope="module")
def short_arch(shared_cases):
    from barcli.fea import StructuralModel
    from barcli.importers import import_file

    net = import_file(shared_cases / "raw" / "coop_assembly" / "SP_arch.json")
    return net, StructuralModel.from_network(net)


@pytest.mark.parametrize("heuristic", ["stiffplan", "z"])
def test_sequence_plan_of_short_arch_respects_tolerance(short_arch, heuristic):
    from barcli.fea import StructuralModel
    from barcli.model import PlanRequest

    net, model = short_arch
    plan = plan_construction(net, PlanRequest(heuristic=heuristic, tolerance=0.005), model)
    assert plan.status == "solved"
    assert sorted(plan.sequence) == sorted(net.bar_ids)
    fresh = StructuralModel.from_network(net)  # no cache shared with the planner
    built = []
    for step, e in zip(plan.steps, plan.sequence):
        built.append(e)
        r = fresh.analyze(built)
        assert r.feasible, r.reason
        assert r.max_displacement <= 0.005
        assert step.max_deformation == pytest.approx(r.max_displacement, rel=1e-9)


def test_stiffplan_is_stiffer_than_z_on_the_short_arch(short_arch):
    from barcli.model import PlanRequest

    net, model = short_arch
    worst = {}
    for h in ("stiffplan", "z"):
        plan = plan_construction(net, PlanRequest(heuristic=h, tolerance=0.005), model)
        worst[h] = max(s.max_deformation for s in plan.steps)
    # the greedy stiffness order keeps every partial structure far stiffer than building bottom-up by z
    assert worst["stiffplan"] < 0.5 * worst["z"]


def test_tight_tolerance_fails_with_a_report(short_arch):
    from barcli.model import PlanRequest

    net, model = short_arch
    full = model.analyze(net.bar_ids).max_displacement
    plan = plan_construction(net, PlanRequest(tolerance=0.5 * full, heuristic="z"), model)
    # even the complete structure exceeds the tolerance, so every first removal is infeasible
    assert plan.status == "failed"
    assert plan.report.infeasible_states and "exceeds tolerance" in plan.report.infeasible_states[0]["reason"]


def test_same_seed_same_sequence(short_arch):
    from barcli.model import PlanRequest

    net, model = short_arch
    a = plan_construction(net, PlanRequest(heuristic="random", seed=3, tolerance=0.05), model)
    b = plan_construction(net, PlanRequest(heuristic="random", seed=3, tolerance=0.05), model)
    c = plan_construction(net, PlanRequest(heuristic="random", seed=4, tolerance=0.05), model)
    assert a.status == b.status == c.status == "solved"
    assert a.sequence == b.sequence and a.sequence != c.sequence


def test_stiffness_sequence_starts_grounded_and_stays_connected(short_arch):
    net, model = short_arch
    seq = stiffness_sequence(net, lambda P: (model.analyze(sorted(P)).feasible,
                                             model.analyze(sorted(P)).max_displacement))
    grounded = net.grounded_bar_ids()
    nb = net.neighbours()
    assert seq[0] in grounded
    for k, e in enumerate(seq[1:], 1):
        assert e in grounded or nb[e] & set(seq[:k])


def test_near_elements_contains_every_pair_closer_than_the_distance(short_arch):
    from barcli.model import segment_segment_distance
    from barcli.search.planner import near_elements

    net, _ = short_arch
    near = near_elements(net, 0.25)
    for a in net.bars:
        for b in net.bars:
            if a.id < b.id:
                d, _, _ = segment_segment_distance(a.axis.start, a.axis.end, b.axis.start, b.axis.end)
                if d < 0.25:
                    assert b.id in near[a.id] and a.id in near[b.id]
                if d > 0.25 + 0.25:  # sampled axes: never much farther than asked (+ sample spacing)
                    assert b.id not in near[a.id]


def test_failure_memory_only_reorders():
    # the same toy problems as above, with a 'near' map: still complete and still correct
    for seed in range(40):
        n = 6
        stiff, placeable = _toy(n, seed)
        truth = _brute_force_exists(n, stiff, placeable)
        near = {e: frozenset({(e + 1) % n}) for e in range(n)}
        out = RegressionSearch(frozenset(range(n)), stiff, placeable, lambda e, P: -e, near=near).run()
        assert out.found == truth


def test_a_registered_heuristic_can_depend_on_the_search_state():
    """A heuristic of the state (remove first the element with the fewest neighbours left standing):
    registered by name, made from the context, and the search follows it step by step."""
    from barcli.model import BarNetwork
    from barcli.model.names import HEURISTIC_NAMES
    from barcli.search.heuristics import HEURISTICS, HeuristicContext, make_heuristic, register_heuristic

    # a chain 0-1-2-3-4: removing from the ends keeps it connected
    net = BarNetwork.model_validate({
        "materials": [{"id": "m", "E": 1e10, "G": 4e9, "density": 600.0}],
        "bars": [{"id": i, "axis": {"start": [i, 0, 0], "end": [i + 1, 0, 0]}, "radius": 0.01, "material": "m"}
                 for i in range(5)],
        "joints": [{"bars": [i, i + 1], "points": [[i + 1, 0, 0], [i + 1, 0, 0]], "kind": "ball"} for i in range(4)],
    })
    nb = net.neighbours()
    calls = []

    def factory(ctx):
        def h(e, state):
            calls.append((e, state))
            return float(len(nb[e] & (state - {e}))) + 0.01 * e
        return h

    register_heuristic("leaves_first", factory)
    try:
        h = make_heuristic("leaves_first", HeuristicContext(net, lambda P: (True, 0.0)))
        out = RegressionSearch(frozenset(range(5)), lambda P: StructureVerdict(True), lambda e, b: True, h).run()
    finally:
        HEURISTICS.pop("leaves_first")
        HEURISTIC_NAMES.unregister("leaves_first")
    assert out.found
    # each removal takes an end of what is left: 0 (one neighbour, lower id), then 1, 2, 3, 4
    assert out.removal_order == [0, 1, 2, 3, 4]
    assert {len(state) for _, state in calls} == {5, 4, 3, 2, 1}
    with pytest.raises(ValueError, match="unknown heuristic 'leaves_first'"):
        make_heuristic("leaves_first", HeuristicContext(net, lambda P: (True, 0.0)))


def _random_network(rng, n: int, p: float):
    from barcli.model import BarNetwork

    pts = rng.uniform(-1, 1, (n, 2, 3))
    joints = [{"bars": [a, b], "points": [list(pts[a, 1]), list(pts[b, 0])], "kind": "ball"}
              for a in range(n) for b in range(a + 1, n) if rng.random() < p]
    return BarNetwork.model_validate({
        "materials": [{"id": "m", "E": 1e10, "G": 4e9, "density": 600.0}],
        "bars": [{"id": i, "axis": {"start": list(pts[i, 0]), "end": list(pts[i, 1])}, "radius": 0.01, "material": "m"}
                 for i in range(n)],
        "joints": joints,
        "supports": [{"bar": i, "point": list(pts[i, 0])} for i in range(n) if rng.random() < 0.2] or
                    [{"bar": 0, "point": list(pts[0, 0])}],
    })


@pytest.mark.parametrize("seed", range(4))
def test_ground_distance_of_partial_structures_equals_floyd_warshall(seed):
    """The dijkstra heuristic's distances (scipy's Dijkstra on the state's subgraph) against an
    independent all-pairs Floyd-Warshall in numpy, on random contact graphs and random partial structures."""
    from barcli.search.heuristics import GroundDistance

    rng = np.random.default_rng(seed)
    net = _random_network(rng, 14, 0.25)
    dist = GroundDistance(net)
    mid = {b.id: np.asarray(b.axis.midpoint) for b in net.bars}
    nb = net.neighbours()
    ground = net.grounded_bar_ids()
    for _ in range(6):
        state = frozenset(int(i) for i in np.nonzero(rng.random(14) < 0.7)[0])
        ids = sorted(state)
        D = np.full((len(ids), len(ids)), np.inf)
        np.fill_diagonal(D, 0.0)
        for i, a in enumerate(ids):
            for j, b in enumerate(ids):
                if b in nb[a]:
                    D[i, j] = np.linalg.norm(mid[a] - mid[b])
        for k in range(len(ids)):
            D = np.minimum(D, D[:, k:k + 1] + D[k:k + 1, :])
        src = [i for i, a in enumerate(ids) if a in ground]
        want = D[src].min(axis=0) if src else np.full(len(ids), np.inf)
        got = dist(state)
        assert sorted(got) == ids
        for i, a in enumerate(ids):
            assert got[a] == pytest.approx(want[i], rel=1e-12) if np.isfinite(want[i]) else got[a] == np.inf


def test_dijkstra_removes_the_element_farthest_from_the_ground_through_what_stands():
    """A chain 0-1-2-3-4 grounded at both ends is taken down from its middle out; grounded at 0 only,
    from its free end (the distances of random partial structures: the Floyd-Warshall test above)."""
    from barcli.model import BarNetwork
    from barcli.search.heuristics import HeuristicContext, make_heuristic

    def chain(grounded):
        return BarNetwork.model_validate({
            "materials": [{"id": "m", "E": 1e10, "G": 4e9, "density": 600.0}],
            "bars": [{"id": i, "axis": {"start": [i, 0, 0], "end": [i + 1, 0, 0]}, "radius": 0.01, "material": "m"}
                     for i in range(5)],
            "joints": [{"bars": [i, i + 1], "points": [[i + 1, 0, 0], [i + 1, 0, 0]], "kind": "ball"}
                       for i in range(4)],
            "supports": [{"bar": g, "point": [g + 0.5, 0, 0]} for g in grounded]})

    def order(net):
        h = make_heuristic("dijkstra", HeuristicContext(net, lambda P: (True, 0.0)))
        out = RegressionSearch(frozenset(net.bar_ids), lambda P: StructureVerdict(True), lambda e, b: True, h).run()
        assert out.found
        return out.removal_order

    both = order(chain([0, 4]))
    assert both[0] == 2 and set(both[1:3]) == {1, 3}        # 2 m from either support, then the 1 m ones
    assert order(chain([0])) == [4, 3, 2, 1, 0]
