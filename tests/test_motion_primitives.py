"""Pick/place/extrude primitives and transit/transfer on small scenes built in code, real IK and collision.

Every trajectory is re-checked at double the collision layer's resolution, within joint limits,
continuous, and its ends are where the neighbouring actions need them; impossible primitives fail
with a reason.
"""

from __future__ import annotations

import numpy as np
import pytest

from barcli.collision import DEFAULT_ANGLE_STEP, DEFAULT_RESOLUTION
from barcli.model import BarNetwork, PlanRequest, bar_frame
from barcli.motion import PROCESSES, Held, MotionPlanner, Scene
from barcli.motion.cartesian import MAX_JOINT_STEP
from barcli.motion.frames import rotation_angle
from barcli.robot import load_cell

R = 0.013  # bar radius, m


def _bars_network(bars, joints, nodes=(), process="assembly", radius=R):
    return BarNetwork.model_validate({
        "process": process,
        "materials": [{"id": "m", "E": 1.05e10, "G": 3.6e9, "density": 600.0}],
        "bars": [{"id": i, "axis": {"start": s, "end": e}, "radius": radius, "material": "m",
                  **({"nodes": list(n)} if n else {})} for i, (s, e, n) in enumerate(bars)],
        "joints": [{"bars": list(b), "points": [p, q], "kind": "ball" if nodes else "tangent"} for b, p, q in joints],
        "nodes": [{"id": i, "point": p} for i, p in enumerate(nodes)],
    })


def assembly_scene() -> BarNetwork:
    """Bars 0, 1 lie across y; bar 2 rests tangent on both; bars 3-11: bar 3 inside a cage of 8; bar 12 out of reach."""
    bars = [((1.25, -1.65, 0.05), (1.25, -1.35, 0.05), None),
            ((1.45, -1.65, 0.05), (1.45, -1.35, 0.05), None),
            ((1.10, -1.50, 0.05 + 2 * R), (1.60, -1.50, 0.05 + 2 * R), None)]
    c = np.array([0.0, -0.9, 0.45])
    bars.append(((1.2, c[1], c[2]), (1.5, c[1], c[2]), None))
    for k in range(8):
        a = 2 * np.pi * k / 8 + np.pi / 8
        off = 0.045 * np.array([0.0, np.cos(a), np.sin(a)])
        bars.append((tuple([1.15, c[1] + off[1], c[2] + off[2]]), tuple([1.55, c[1] + off[1], c[2] + off[2]]), None))
    bars.append(((7.0, 4.0, 3.0), (7.3, 4.0, 3.0), None))
    joints = [((0, 2), (1.25, -1.5, 0.05), (1.25, -1.5, 0.05 + 2 * R)),
              ((1, 2), (1.45, -1.5, 0.05), (1.45, -1.5, 0.05 + 2 * R))]
    return _bars_network(bars, joints)


@pytest.fixture(scope="module")
def assembly():
    cell = load_cell("abb_irb4600_40_255_track")
    net = assembly_scene()
    with MotionPlanner(cell, net, PlanRequest(process="assembly"), seed=0) as mp:
        yield mp


def _check_plan_motions(mp, ep, built):
    """Each motion: collision-free at double resolution, within limits, on one continuous branch."""
    for m in ep.motions:
        assert mp.check_motion(m, ep.element, ep.grasp_T, built, resolution=mp.resolution / 2,
                              angle_step=mp.angle_step / 2) == "", m.phase
        for q in m.configs:
            assert mp.kin.within_limits(q)
        if len(m.configs) > 1:
            assert np.abs(np.diff(np.array(m.configs), axis=0)).max() <= MAX_JOINT_STEP + 1e-12


def test_place_onto_two_bars(assembly):
    mp = assembly
    built = frozenset({0, 1})
    ep = mp.plan_element(2, built)
    assert ep is not None, mp.failure_reason(2)
    _check_plan_motions(mp, ep, built)
    phases = [(a.template, a.parameters["phase"]) for a in ep.actions]
    assert phases == [("pick", "handover"), ("place", "approach"), ("place", "insert"), ("place", "retreat")]
    # the hand-over is at home (no pick station) with the gripper closed on the bar
    assert np.allclose(ep.start_conf, mp.home) and ep.actions[0].tool_on and ep.actions[0].attached == 2
    approach, insert, retreat = ep.motions[1], ep.motions[2], ep.motions[3]
    assert np.allclose(approach.end, insert.start)
    # independent truth by FK: at the end of the insertion the held bar is at its final pose, having
    # travelled insertion_length from where the insertion starts
    T_final = bar_frame(mp.network.bar(2).axis.start, mp.network.bar(2).axis.end)
    T_bar = mp.kin.fk(insert.end) @ ep.grasp.T_tcp_bar
    T_ins = mp.kin.fk(insert.start) @ ep.grasp.T_tcp_bar
    half = 0.5 * mp.network.bar(2).axis.length
    ends = [np.array([-half, 0, 0, 1.0]), np.array([half, 0, 0, 1.0])]
    travel = max(np.linalg.norm((T_ins @ e - T_bar @ e)[:3]) for e in ends)
    assert travel == pytest.approx(mp.request.insertion_length, abs=1e-6)
    assert np.allclose(T_bar[:3, 3], T_final[:3, 3], atol=1e-7) and rotation_angle(T_bar[:3, :3], T_final[:3, :3]) < 1e-6
    # it starts approach_distance away, along a direction leaving both supports (d . +z > 0)
    T_start = mp.kin.fk(approach.start) @ ep.grasp.T_tcp_bar
    d = T_start[:3, 3] - T_final[:3, 3]
    assert np.linalg.norm(d) == pytest.approx(mp.request.approach_distance, abs=1e-7) and d[2] > 0
    # the retreat moves the TCP straight back along its -z by retreat_distance
    Ta, Tb = mp.kin.fk(retreat.start), mp.kin.fk(retreat.end)
    assert np.allclose(Tb[:3, 3] - Ta[:3, 3], -Ta[:3, 2] * mp.request.retreat_distance, atol=1e-7)
    for q in retreat.configs:
        T = mp.kin.fk(q)
        assert rotation_angle(T[:3, :3], Ta[:3, :3]) < 1e-6
    assert ep.actions[1].grasp is not None and ep.actions[1].attached == 2 and ep.actions[2].attached == 2
    assert ep.actions[3].tool_on is False


def test_cache_reuses_a_plan_with_fewer_obstacles(assembly):
    mp = assembly
    ep = mp.plan_element(2, frozenset({0, 1}))
    hits = mp.stats.cache_hits
    assert mp.plan_element(2, frozenset({0})) is ep
    assert mp.stats.cache_hits == hits + 1


def test_unreachable_bar_fails_cleanly(assembly):
    mp = assembly
    assert mp.plan_element(12, frozenset()) is None
    assert "unreachable" in mp.failure_reason(12)


def test_boxed_in_bar_fails_and_names_the_collision(assembly):
    mp = assembly
    cage = frozenset(range(4, 12))
    assert mp.plan_element(3, frozenset()) is not None  # without the cage the bar is placeable ...
    assert mp.plan_element(3, cage) is None  # ... boxed in it is not
    why = mp.failure_reason(3)
    assert "collision" in why and "element" in why, why


def test_reachability_paths_are_rechecked_finely_when_a_plan_asks(assembly):
    """A search-time reachability query (``fine=False``) is checked at the planning spacing only; the same
    query asked for a plan's connection gets the fine re-check then (4 times finer: every new sample is a
    collision query, the planning ones are not asked again), the same path, and asked once more, nothing."""
    from barcli.motion.checker import FINE

    mp = assembly
    built = frozenset({0, 1})
    ep = mp.plan_element(2, built)
    assert ep is not None, mp.failure_reason(2)
    q_end = np.array(ep.motions[-1].configs[-1])
    scene = Scene(built | {2})
    asked = []
    contacts = mp.world._contacts
    mp.world._contacts = lambda *a, **k: asked.append(1) or contacts(*a, **k)
    try:
        path = mp.transit.plan(q_end, mp.home, scene, fine=False)
        assert path is not None
        asked.clear()
        again = mp.transit.plan(q_end, mp.home, scene)  # a plan's connection: fine
        n_fine = len(asked)
        asked.clear()
        once_more = mp.transit.plan(q_end, mp.home, scene)
    finally:
        mp.world._contacts = contacts
    assert all(np.array_equal(a, b) for a, b in zip(path, again)) and len(path) == len(again)
    assert not asked and all(np.array_equal(a, b) for a, b in zip(path, once_more))
    w = mp.world
    segments = list(zip(path[:-1], path[1:]))
    planning = sum(w.segment_steps(a, b, mp.resolution, mp.angle_step) for a, b in segments)
    fine = sum(w.segment_steps(a, b, mp.resolution / FINE, mp.angle_step / FINE) for a, b in segments)
    assert fine - planning <= n_fine <= fine + FINE * planning  # the new samples (n a multiple of planning's)
    assert n_fine > 2 * planning


def test_no_motion_checks_end_poses_only(assembly):
    mp = assembly
    built = frozenset({0, 1})
    with MotionPlanner(mp.cell, mp.network, mp.request, kin=mp.kin, world=mp.world) as fresh:
        ep = fresh.plan_element(2, built, full_motion=False)
        assert ep is not None and not ep.full_motion
        approach = next(m for m in ep.motions if m.phase == "approach")
        assert len(approach.configs) == 2
        for m in ep.motions:
            assert fresh.check_motion(m, 2, ep.grasp_T, built, endpoints_only=True) == ""
        assert all(a.parameters.get("full_motion") is False for a in ep.actions)


def _check_connections(mp, seq, steps, process):
    """Each action starts where the previous ended, from home back to home; every transit/transfer
    segment is free at double resolution with the right bar held; templates follow the skeleton."""
    q = mp.home
    for k, acts in enumerate(steps):
        templates = []
        for a in acts:
            pts = [np.array(p.joint_values) for p in a.trajectory.points]
            assert np.allclose(pts[0], q, atol=1e-9), (k, a.template)
            q = pts[-1]
            if a.template not in templates:
                templates.append(a.template)
            for p in pts:
                assert mp.kin.within_limits(p)
            if a.template in ("transit", "transfer"):
                held = Held(seq[k], np.asarray(a.grasp.matrix())) if a.template == "transfer" else None
                if held:
                    assert a.attached == seq[k] and a.tool_on
                built = frozenset(seq[:k]) if not a.parameters.get("to_home") else frozenset(seq)
                for qa, qb in zip(pts[:-1], pts[1:]):
                    assert mp.segment_free(qa, qb, Scene(built, held), resolution=mp.resolution / 2,
                                           angle_step=mp.angle_step / 2)
        skeleton = list(PROCESSES[process].skeleton)
        assert templates[:len(skeleton)] == skeleton
    assert np.allclose(q, mp.home)


def test_connections_join_primitives_from_and_to_home(assembly):
    mp = assembly
    seq = [0, 1, 2]
    plans = {e: mp.plan_element(e, frozenset(seq[:k])) for k, e in enumerate(seq)}
    assert all(plans.values())
    res = mp.plan_connections(seq, plans)
    steps = res.actions
    assert steps is not None, res.failure
    assert [a.template for a in steps[0]][:2] == ["transit", "pick"]
    assert steps[-1][-1].template == "transit" and steps[-1][-1].parameters["to_home"]
    _check_connections(mp, seq, steps, "assembly")


def test_transit_is_deterministic(assembly):
    mp = assembly
    ep = mp.plan_element(2, frozenset({0, 1}))
    a = mp.plan_transit(ep.end_conf, mp.home, frozenset({0, 1, 2}))
    b = mp.plan_transit(ep.end_conf, mp.home, frozenset({0, 1, 2}))
    assert a is not None and len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_transit_into_collision_fails_cleanly(assembly):
    mp = assembly
    T = np.diag([1.0, -1.0, -1.0, 1.0])  # TCP pointing down, 2 cm into the table (top at z = 4 mm)
    T[:3, 3] = (1.3, -1.0, -0.016)
    q_bad = mp.kin.ik_closest(T, mp.home)
    assert mp.collision.checker(Scene(frozenset())).reason(q_bad)  # shows the empty scene
    assert any("table" in pair for pair in mp.world.collisions(q_bad))
    st = {}
    assert mp.plan_transit(mp.home, q_bad, frozenset(), stats=st) is None
    assert st["status"] == "goal in collision"


# -- extrusion ------------------------------------------------------------------------------
def extrusion_scene() -> BarNetwork:
    """A desk-scale tripod with a base triangle: nodes 0-2 on the desk, node 3 on top."""
    c = np.array([0.35, 0.0, 0.0])
    nodes = [tuple(c + v) for v in ([-0.02, -0.015, 0.0], [0.02, -0.015, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.03])]
    elems = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]
    bars = [(nodes[a], nodes[b], (a, b)) for a, b in elems]
    joints = []
    for i in range(len(elems)):
        for j in range(i + 1, len(elems)):
            shared = set(elems[i]) & set(elems[j])
            if shared:
                n = shared.pop()
                joints.append(((i, j), nodes[n], nodes[n]))
    return _bars_network(bars, joints, nodes=nodes, process="extrusion", radius=0.00075)


@pytest.fixture(scope="module")
def extrusion():
    cell = load_cell("abb_irb120_3_58/extruder")
    net = extrusion_scene()
    req = PlanRequest(process="extrusion", approach_distance=0.02, retreat_distance=0.02)
    with MotionPlanner(cell, net, req, seed=0) as mp:
        yield mp


def test_check_spacing_follows_the_bar_size(assembly, extrusion):
    assert assembly.resolution == DEFAULT_RESOLUTION and assembly.angle_step == DEFAULT_ANGLE_STEP
    assert extrusion.resolution == pytest.approx(0.0015) and extrusion.angle_step < DEFAULT_ANGLE_STEP


def test_extrude_each_element_in_order(extrusion):
    mp = extrusion
    for k in range(6):
        built = frozenset(range(k))
        ep = mp.plan_element(k, built)
        assert ep is not None, (k, mp.failure_reason(k))
        _check_plan_motions(mp, ep, built)
        assert [a.parameters["phase"] for a in ep.actions] == ["approach", "extrude", "retreat"]
        assert [a.tool_on for a in ep.actions] == [False, True, False]
        ext = ep.motions[1]
        bar = mp.network.bar(k)
        a, b = ep.direction
        assert {a, b} == set(bar.nodes)
        p_from = np.asarray(mp.network.nodes[a].point)
        p_to = np.asarray(mp.network.nodes[b].point)
        T0 = mp.kin.fk(ext.start)
        assert np.allclose(T0[:3, 3], p_from, atol=1e-7) and np.allclose(mp.kin.fk(ext.end)[:3, 3], p_to, atol=1e-7)
        axis = -np.asarray(ep.parameters["tool_axis"])
        for q in ext.configs:  # on the element, at constant orientation
            T = mp.kin.fk(q)
            assert rotation_angle(T[:3, :3], T0[:3, :3]) < 1e-6
            d = T[:3, 3] - p_from
            u = (p_to - p_from) / np.linalg.norm(p_to - p_from)
            assert np.linalg.norm(d - u * (d @ u)) < 1e-7
        assert np.allclose(T0[:3, 2], -axis, atol=1e-9)
        assert np.degrees(np.arccos(np.clip(axis @ [0, 0, 1], -1, 1))) <= 50 + 27  # cone about a tilted 'away'


def test_banned_choice_gives_another_plan(assembly):
    mp = assembly
    with MotionPlanner(mp.cell, mp.network, mp.request, kin=mp.kin, world=mp.world) as fresh:
        first = fresh.plan_element(2, frozenset({0, 1}))
        fresh.reject(first)  # what plan_connections does when a transit/transfer into it fails
        second = fresh.plan_element(2, frozenset({0, 1}))  # the same generator, one candidate on
        assert second is not None and second is not first
        assert second.parameters["choice"] != first.parameters["choice"]
        assert first.parameters["choice"] in fresh.elements.rejected(2)
    with MotionPlanner(mp.cell, mp.network, mp.request, kin=mp.kin, world=mp.world) as other:
        # a fresh generator that skips the rejected choice offers the same second plan
        first_again = other.plan_element(2, frozenset({0, 1}))
        other.reject(first_again)
        other.elements._resume.clear()
        again = other.plan_element(2, frozenset({0, 1}))
        assert [a.model_dump_json() for a in again.actions] == [a.model_dump_json() for a in second.actions]


def test_extrusion_connections(extrusion):
    mp = extrusion
    seq = list(range(6))
    plans = {e: mp.plan_element(e, frozenset(seq[:k])) for k, e in enumerate(seq)}
    assert all(plans.values())
    res = mp.plan_connections(seq, plans)
    steps = res.actions
    assert steps is not None, res.failure
    _check_connections(mp, seq, steps, "extrusion")


def test_cached_plan_is_rechecked_against_new_obstacles(assembly):
    mp = assembly
    with MotionPlanner(mp.cell, mp.network, mp.request, kin=mp.kin, world=mp.world) as fresh:
        ep = fresh.plan_element(3, frozenset())
        assert ep is not None
        # a far-away bar does not touch the plan: reused after a re-check, not re-planned
        again = fresh.plan_element(3, frozenset({12}))
        assert again is ep and fresh.stats.cache_rechecks == 1
        # the cage does: the cached plan fails its re-check and planning fails with a reason
        assert fresh.plan_element(3, frozenset(range(4, 12))) is None
        assert "element" in fresh.failure_reason(3)


def test_pick_at_a_pick_station(assembly):
    mp = assembly
    from barcli.model import Frame

    station = Frame(point=(0.4, 0.9, 0.45), xaxis=(1.0, 0.0, 0.0), yaxis=(0.0, 1.0, 0.0))
    cell = mp.cell.model_copy(update={"pick_station": station})
    with MotionPlanner(cell, mp.network, mp.request, kin=mp.kin, world=mp.world) as sp:
        built = frozenset({0, 1})
        ep = sp.plan_element(2, built)
        assert ep is not None, sp.failure_reason(2)
        _check_plan_motions(sp, ep, built)
        phases = [(a.template, a.parameters["phase"]) for a in ep.actions]
        assert phases == [("pick", "approach"), ("pick", "retreat"), ("place", "approach"), ("place", "insert"),
                          ("place", "retreat")]
        approach, retreat = ep.motions[0], ep.motions[1]
        assert not approach.held and not ep.actions[0].tool_on and ep.actions[1].tool_on and ep.actions[1].attached == 2
        # FK: at the grasp the bar frame (TCP x grasp) is the station frame; approach/retreat are straight lines
        T_bar = sp.kin.fk(approach.end) @ ep.grasp.T_tcp_bar
        assert np.allclose(T_bar, station.matrix(), atol=1e-7)
        Tg = sp.kin.fk(approach.end)
        for m, dist in ((approach, sp.request.approach_distance), (retreat, sp.request.retreat_distance)):
            far = m.start if m is approach else m.end
            assert np.allclose(sp.kin.fk(far)[:3, 3] - Tg[:3, 3], -Tg[:3, 2] * dist, atol=1e-7)
        assert np.allclose(retreat.start, approach.end)
        # the transfer joins the pick retreat to the place approach, holding the bar
        res = sp.plan_connections([2], {2: ep})
        steps = res.actions
        assert steps is not None, res.failure
        names = [a.template for a in steps[0]]
        assert names[:3] == ["transit", "pick", "pick"] and "transfer" in names
        transfer = steps[0][names.index("transfer")]
        assert transfer.attached == 2 and np.allclose(transfer.trajectory.points[0].joint_values, retreat.end)
        assert np.allclose(transfer.trajectory.points[-1].joint_values, ep.motions[2].start)


def test_failed_connection_is_retried_with_more_time(assembly):
    with MotionPlanner(assembly.cell, assembly.network, assembly.request, kin=assembly.kin,
                       world=assembly.world) as mp:
        T = np.diag([1.0, -1.0, -1.0, 1.0])
        T[:3, 3] = (1.3, -1.0, -0.016)  # a goal inside the table: fails fast, cached with its limit
        q_bad = mp.kin.ik_closest(T, mp.home)
        st1, st2, st3 = {}, {}, {}
        assert mp.plan_transit(mp.home, q_bad, frozenset(), budget=0.5, stats=st1) is None
        assert mp.plan_transit(mp.home, q_bad, frozenset(), budget=0.5, stats=st2) is None and st2.get("cached")
        assert mp.plan_transit(mp.home, q_bad, frozenset(), budget=1.0, stats=st3) is None
        assert not st3.get("cached")


def test_same_input_same_element_plan(assembly):
    plans = []
    for _ in range(2):
        with MotionPlanner(assembly.cell, assembly.network, assembly.request, kin=assembly.kin,
                           world=assembly.world) as mp:
            ep = mp.plan_element(2, frozenset({0, 1}))
            plans.append([a.model_dump_json() for a in ep.actions])
    assert plans[0] == plans[1]
