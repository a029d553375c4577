"""CollisionWorld with real geometry: link meshes, bars, joints, floor, segments; checked against
independent geometry (scipy convex hulls of the compas_fab meshes, analytic distances, finer re-checks)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial import Delaunay

from barcli.collision import CollisionWorld, Contact
from barcli.errors import InputError
from barcli.model import Bar, BarNetwork, Joint, Line, Material, Support, bar_frame, segment_segment_distances
from barcli.robot import RobotKinematics, load_cell

MAT = Material(id="wood", E=10.5e9, G=3.6e9, density=611.8)


def network(bars, joints=()) -> BarNetwork:
    return BarNetwork(materials=[MAT], bars=[Bar(id=i, axis=Line(start=s, end=e), radius=r, material="wood")
                                             for i, (s, e, r) in enumerate(bars)],
                      joints=[Joint(bars=b, points=p) for b, p in joints])


def _stl_vertices(path: str) -> np.ndarray:
    raw = open(path, "rb").read()
    n = int.from_bytes(raw[80:84], "little")
    rec = np.frombuffer(raw[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return rec["v"].reshape(-1, 3).astype(float)


@pytest.fixture(scope="module")
def fixed_cell():
    return load_cell("abb_irb4600_40_255")


def test_bar_through_link_collides_and_moved_away_is_free(fixed_cell) -> None:
    """A bar through link_1's convex hull (scipy says so) collides with link_1; 1 m away it is free."""
    kin = RobotKinematics.from_cell(fixed_cell)
    link1 = kin.urdf.links["link_1"].collisions[0].mesh
    hull = Delaunay(_stl_vertices(str(link1)))  # link_1 frame == world at joint_1 = 0
    inside = ((-0.5, 0.05, 0.45), (0.5, 0.05, 0.45))
    away = ((-0.5, 1.05, 0.45), (0.5, 1.05, 0.45))
    axis_pts = np.linspace(inside[0], inside[1], 50)
    assert (hull.find_simplex(axis_pts) >= 0).any()
    far_pts = np.linspace(away[0], away[1], 50)
    assert np.min(np.linalg.norm(_stl_vertices(str(link1))[:, None, :2] - far_pts[None, :, :2], axis=2)) > 0.5
    with CollisionWorld(fixed_cell, network([(inside[0], inside[1], 0.01), (away[0], away[1], 0.01)])) as w:
        q = np.zeros(6)
        w.set_built([0])
        assert not w.is_free(q)
        assert any(set(p) == {"link_1", "element 0"} for p in w.collisions(q))
        w.set_built([1])
        assert w.is_free(q) and w.collisions(q) == []
        # turning joint 1 by 180 deg keeps link_1 round the joint axis: the bar through it still collides
        w.set_built([0])
        assert not w.is_free(np.array([math.pi, 0, 0, 0, 0, 0]))
        w.set_built([])
        assert w.is_free(q)


def test_joined_bars_may_touch_at_the_joint_as_designed(fixed_cell) -> None:
    """A bar at its design pose may overlap a bar it is joined to as much as the design does (the insert
    rule: design overlap + contact_tolerance); a bar it is not joined to must keep ``clearance`` (1 mm)."""
    r = 0.013
    a = ((1.2, -0.3, 0.8), (1.2, 0.3, 0.8))  # along y
    for overlap, joined, expect in [(0.0002, True, True), (0.003, True, True), (0.0002, False, False),
                                    (-0.0005, False, False), (-0.0015, False, True)]:
        z = 0.8 + 2 * r - overlap
        b = ((1.0, 0.0, z), (1.4, 0.0, z))  # along x, on top of a
        joints = [((0, 1), ((1.2, 0.0, 0.8), (1.2, 0.0, z)))] if joined else []
        with CollisionWorld(fixed_cell, network([a + (r,), b + (r,)], joints)) as w:
            assert w.element_free(1, built=[0]) is expect, (overlap, joined)
            if not expect:
                assert w.element_collisions(1, built=[0]) == [("element 1", "element 0")]
        with CollisionWorld(fixed_cell, network([a + (r,), b + (r,)], joints), exact=True) as w:
            assert w.element_free(1, built=[0]) is expect, (overlap, joined, "exact")


def test_held_bar_touch_rule_and_attachment(fixed_cell) -> None:
    """A held bar at its place touches its joined neighbour: allowed only in the insert phase, and no
    deeper than the design's overlap + 0.05 mm; 0.2 mm deeper, or in any other phase, it breaks the rule."""
    from barcli.collision import Contact

    kin = RobotKinematics.from_cell(fixed_cell)
    r = 0.013
    a = ((1.2, -0.3, 0.8), (1.2, 0.3, 0.8))
    # grasp: bar axis along the TCP x axis, TCP z pointing down onto the bar
    grasp = np.eye(4)
    grasp[:3, :3] = np.diag([1.0, -1.0, -1.0])  # bar frame in the TCP frame
    z = 0.8 + 2 * r
    b = ((1.0, 0.0, z), (1.4, 0.0, z))
    net = network([a + (r,), b + (r,)], [((0, 1), ((1.2, 0.0, 0.8), (1.2, 0.0, z)))])
    T_tcp = bar_frame(*b) @ np.linalg.inv(grasp)
    q = kin.ik_closest(T_tcp, np.zeros(6))
    assert q is not None
    for exact in (False, True):
        with CollisionWorld(fixed_cell, net, kinematics=kin, exact=exact) as w:
            w.set_built([0])
            assert w.is_free(q)  # nothing held: the gripper is above the bars
            w.attach(1, grasp)
            assert not w.is_free(q)  # a transfer (clear) may not touch even a joined bar
            assert ("element 0", "held element 1") in [tuple(sorted(p)) for p in w.collisions(q)]
            w.set_contact(Contact("insert", 1))
            assert w.is_free(q)
            for sink, expect in [(0.00004, True), (0.0002, False)]:
                T_low = T_tcp.copy()
                T_low[2, 3] -= sink
                assert w.is_free(kin.ik_closest(T_low, q)) is expect, (sink, exact)
            w.set_contact(Contact("insert", 0))  # the rule is about the element being inserted
            assert not w.is_free(q)
            w.set_contact()
            assert w.is_free(q, ignore_elements=[0])
            # 5 cm lower the held bar is driven through the built one: not allowed even though joined
            w.set_contact(Contact("insert", 1))
            T_low = T_tcp.copy()
            T_low[2, 3] -= 0.05
            assert not w.is_free(kin.ik_closest(T_low, q))
            w.detach()
            assert w.held is None


def test_floor_and_table(fixed_cell) -> None:
    kin = RobotKinematics.from_cell(fixed_cell)
    down = np.eye(4)
    down[:3, :3] = np.diag([1.0, -1.0, -1.0])
    with CollisionWorld(fixed_cell) as w:
        for z, expect in [(0.05, True), (-0.02, False)]:
            down[:3, 3] = [1.3, 0.2, z]
            q = kin.ik_closest(down, np.zeros(6))
            assert q is not None and w.is_free(q) is expect, z
            if not expect:
                assert any("floor" in p for p in w.collisions(q))
    track = load_cell("abb_irb4600_40_255_track")
    tk = RobotKinematics.from_cell(track)
    with CollisionWorld(track, kinematics=tk) as w:
        down[:3, 3] = [1.3, -2.0, 0.002]  # above the floor, inside the table (top z 0.004)
        q = tk.ik_closest(down, np.zeros(7))
        assert q is not None
        assert any("table" in p for p in w.collisions(q))
        down[:3, 3] = [1.3, -2.0, 0.10]
        assert w.is_free(tk.ik_closest(down, np.zeros(7)))
        assert w.is_free(np.zeros(7))  # home is free


def test_self_collision_and_disabled_pairs(fixed_cell) -> None:
    with CollisionWorld(fixed_cell) as w:
        assert ("link_1", "link_2") in w.disabled_pairs and ("link_6", "tool") in w.disabled_pairs
        assert w.is_free(np.zeros(6))
        # wrist bent fully back (joint 5 at +120 deg): the gripper adapter meets the forearm fork
        assert w.collisions(np.array([0, 0, 0, 0, math.radians(120), 0])) == [("tool", "link_4")]
        assert w.is_free(np.array([0, 0, 0, 0, math.radians(60), 0]))


def test_segment_free_against_finer_recheck(fixed_cell) -> None:
    """A vertical post in front of the robot: sweeping joint 1 across it is caught; a sweep beside it is
    free, and a re-check at 0.1 deg agrees."""
    post = ((1.5, 0.0, 0.0), (1.5, 0.0, 2.5))
    kin = RobotKinematics.from_cell(fixed_cell)
    with CollisionWorld(fixed_cell, network([post + (0.02,)]), kinematics=kin) as w:
        w.set_built([0])
        q1 = np.radians([-40, 0, 0, 0, 0, 0])
        q2 = np.radians([40, 0, 0, 0, 0, 0])
        q3 = np.radians([60, 0, 0, 0, 0, 0])
        q4 = np.radians([120, 0, 0, 0, 0, 0])
        assert w.is_free(q1) and w.is_free(q2)
        assert not w.segment_free(q1, q2)
        assert w.segment_free(q3, q4)
        fine = [w.is_free(q3 + (q4 - q3) * t) for t in np.linspace(0, 1, 601)]
        assert all(fine)
        n = w.segment_steps(q3, q4)
        P = kin.fk(q3 + (q4 - q3) * np.linspace(0, 1, n + 1)[:, None])[:, :3, 3]
        assert np.linalg.norm(np.diff(P, axis=0), axis=1).max() <= 0.01 + 1e-12
        assert np.max(np.abs(np.diff(np.linspace(q3, q4, n + 1), axis=0))) <= math.radians(1) + 1e-12


def test_segment_steps_follow_the_held_grasp(fixed_cell) -> None:
    """Holding a 2 m bar, its ends sweep further than the TCP: the steps grow so that they too move <= 1 cm
    per step (by FK here); the same segment asked with another grasp gets a fresh world's count for that
    grasp, not the one remembered for the first."""
    kin = RobotKinematics.from_cell(fixed_cell)
    bar = ((0.0, 0.0, 0.0), (2.0, 0.0, 0.0))
    net = network([bar + (0.01,)])
    q3, q4 = np.radians([60, -10, 10, 0, 30, 0]), np.radians([120, 0, 20, 10, 40, 30])
    by_end, by_middle = np.eye(4), np.eye(4)
    by_end[0, 3] = 1.0  # the bar's midpoint 1 m along the TCP's x: its far end 2 m out
    counts = {}
    with CollisionWorld(fixed_cell, net, kinematics=kin) as w:
        n_free = w.segment_steps(q3, q4)
        for name, T in (("end", by_end), ("middle", by_middle), ("end again", by_end)):
            w.attach(0, T)
            counts[name] = n = w.segment_steps(q3, q4)
            Q = q3 + (q4 - q3) * np.linspace(0, 1, n + 1)[:, None]
            for x in (-1.0, 1.0):  # the bar's two ends
                tips = kin.fk(Q) @ T @ np.array([x, 0.0, 0.0, 1.0])
                assert np.linalg.norm(np.diff(tips[:, :3], axis=0), axis=1).max() <= 0.01 + 1e-9, name
        w.detach()
        assert w.segment_steps(q3, q4) == n_free
    with CollisionWorld(fixed_cell, net, kinematics=kin) as fresh:
        fresh.attach(0, by_middle)
        assert counts["middle"] == fresh.segment_steps(q3, q4)
    assert counts["end"] == counts["end again"] != counts["middle"]
    assert min(counts["end"], counts["middle"]) > n_free


def test_batched_segment_samples_agree_with_one_by_one(fixed_cell) -> None:
    """``segment_free`` sets its samples in batches (the held bar's pose from batched FK once a few are
    free): on 120 segments through a field of posts, holding a 1.2 m bar and not, its verdict is the
    one of checking every sample ``a + (b - a) * (k / n)`` with ``is_free``, and after a free segment
    the held bar stands where PyBullet's flange frame puts it at the sample set last (to 1e-9 m)."""
    from barcli.collision.bullet import pb

    posts = [((x, y, 0.0), (x, y, 2.0), 0.03) for x in (1.2, 1.8) for y in (-0.8, 0.0, 0.8)]
    kin = RobotKinematics.from_cell(fixed_cell)
    rng = np.random.default_rng(3)
    grasp = np.eye(4)
    grasp[0, 3] = 0.3  # the bar's midpoint 0.3 m along the TCP's x
    verdicts = []
    with CollisionWorld(fixed_cell, network(posts + [((0.0, 0.0, 0.0), (1.2, 0.0, 0.0), 0.01)]),
                        kinematics=kin) as w:
        w.set_built(range(len(posts)))
        for held in (False, True):
            if held:
                w.attach(len(posts), grasp)
            for i in range(60):
                a = rng.uniform(kin.lower, kin.upper) * 0.5
                b = a + rng.normal(0.0, 0.25, kin.dof)
                # odd: the segment new (its samples' FK comes with its step count); even: the step count
                # remembered (FK of the samples left)
                if not i % 2:
                    w.segment_steps(a, b)
                batched = w.segment_free(a, b)
                if held and batched:
                    body = w._moving[len(posts)]
                    p, o = pb.getBasePositionAndOrientation(body, physicsClientId=w._cid)
                    last = w._q_all.copy()  # the sample set last (midpoints first: not b)
                    n = w.segment_steps(a, b)
                    assert any(np.array_equal(last, a + (b - a) * (k / n)) for k in range(n + 1))
                    w._q_key = None
                    w._set_q(last)  # the flange frame's pose of the bar there
                    p2, o2 = pb.getBasePositionAndOrientation(body, physicsClientId=w._cid)
                    assert np.allclose(p, p2, atol=1e-9) and min(np.abs(np.array(o) - o2).max(),
                                                                 np.abs(np.array(o) + o2).max()) < 1e-7
                n = w.segment_steps(a, b)
                assert batched == all(w.is_free(a + (b - a) * (k / n)) for k in range(n + 1))
                verdicts.append(batched)
    assert 20 < sum(verdicts) < 100  # both verdicts well represented


def test_finer_recheck_of_a_known_free_segment_checks_only_new_samples(fixed_cell) -> None:
    """A segment found free at the planning spacing, re-checked 4 times finer in the same scene: its
    verdict is that of ``is_free`` at every one of its samples (n a multiple of the planning count, at
    least the fine count, the planning samples among them bit for bit), and the world is asked only
    about the samples that are new (n - n_planning of them); once the scene changes, about all."""
    # thin rods (2 mm), which a link sweeping 1 cm per planning sample can pass through between samples
    posts = [((x, y, 0.0), (x, y, 2.0), 0.002) for x in (1.0, 1.3, 1.6) for y in np.linspace(-0.9, 0.9, 7)]
    kin = RobotKinematics.from_cell(fixed_cell)
    rng = np.random.default_rng(5)
    res, ang = 0.01, math.radians(1.0)
    fine = (res / 4, ang / 4)
    verdicts = []
    with CollisionWorld(fixed_cell, network(posts), kinematics=kin) as w:
        w.set_built(range(len(posts)))
        asked = []
        contacts = w._contacts
        w._contacts = lambda *a, **k: asked.append(1) or contacts(*a, **k)
        while len(verdicts) < 40:
            a = rng.uniform(kin.lower, kin.upper) * 0.5
            b = a + rng.normal(0.0, 0.25, kin.dof)
            if not (w.is_free(a) and w.is_free(b) and w.segment_free(a, b, res, ang)):
                continue
            n_p, n_f = w.segment_steps(a, b, res, ang), w.segment_steps(a, b, *fine)
            m = -(-n_f // n_p)
            n = m * n_p
            asked.clear()
            nested = w.segment_free(a, b, *fine, include_ends=False)
            n_asked = len(asked)
            samples = [a + (b - a) * (k / n) for k in range(n + 1)]
            assert all(np.array_equal(samples[j * m], a + (b - a) * (j / n_p)) for j in range(n_p + 1))
            truth = all(w.is_free(q) for q in samples)
            assert nested == truth
            if nested:
                assert n_asked == n - n_p
                asked.clear()
                assert w.segment_free(a, b, *fine, include_ends=False) and not asked  # known free already
                w.set_built(range(len(posts)))  # the same bars, but a new scene: nothing is known
                assert w.segment_free(a, b, *fine, include_ends=False) and len(asked) == n_f - 1
            verdicts.append(nested)
    # a graze the planning samples miss: a 1 m held bar (2 mm radius) swept by joint 6 passes through a
    # 1 mm rod put across its path half-way between two planning samples (its point there moves ~9 mm
    # per planning sample, 4.25 mm clears it on either side)
    a, b = np.radians([0, 10, 10, 0, 60, 0]), np.radians([0, 10, 10, 0, 60, 20])
    grasp = np.eye(4)
    grasp[0, 3] = 0.5  # the bar's middle 0.5 m out along the TCP's x, its far end 1 m out
    held = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.002)
    with CollisionWorld(fixed_cell, network([held, ((5.0, 5.0, 0.0), (5.0, 5.0, 0.1), 0.001)]), kinematics=kin) as w:
        w.attach(0, grasp)
        n_p, n_f = w.segment_steps(a, b, res, ang), w.segment_steps(a, b, *fine)
    m = -(-n_f // n_p)
    Q = a + (b - a) * (np.arange(m * n_p + 1) / (m * n_p))[:, None]
    T = kin.fk(Q) @ grasp
    point = T[:, :3, 3] + 0.48 * T[:, :3, 0]  # 2 cm in from the far end
    j = n_p // 2
    k = j * m + m // 2
    across = np.cross(T[k, :3, 0], point[(j + 1) * m] - point[j * m])
    across /= np.linalg.norm(across)
    rod = (tuple(point[k] - 0.02 * across), tuple(point[k] + 0.02 * across), 0.001)
    with CollisionWorld(fixed_cell, network([held, rod]), kinematics=kin) as w:
        w.set_built([1])
        w.attach(0, grasp)
        assert w.is_free(a) and w.is_free(b) and not w.is_free(Q[k])
        assert w.segment_free(a, b, res, ang)  # missed at the planning spacing
        assert not w.segment_free(a, b, *fine, include_ends=False)  # only the new samples asked
        w.set_built([1])
        # a new scene: nothing known, unless the caller says so (a cached path): the graze is caught either way
        assert not w.segment_free(a, b, *fine, include_ends=False, checked_at=(res, ang))
        w.set_built([1])
        assert not w.segment_free(a, b, *fine)


def test_printed_pieces_and_built_bars_keep_their_own_bodies_as_ids_are_reused() -> None:
    """Printing short then long elements while bars leave and join the partial structure (PyBullet hands
    the ids of removed bodies to new ones): every piece stands on its element's axis, PIECE_LENGTH
    long, the pieces cover the axis end to end, and every built bar's body still stands at its place."""
    from barcli.collision.bullet import pb
    from barcli.collision.world import PIECE_LENGTH

    cell = load_cell("abb_irb120_3_58/extruder")
    bars = [((0.30 + 0.01 * i, -0.05, 0.02), (0.30 + 0.01 * i, 0.05, 0.02), 0.0015) for i in range(8)]
    bars += [((0.30, 0.10, 0.02), (0.30, 0.10, 0.02 + 0.03 * (k + 1)), 0.0015) for k in range(3)]  # 3, 6, 9 cm
    net = network(bars)
    with CollisionWorld(cell, net) as w:
        def centre(b):
            lo, hi = pb.getAABB(b, -1, physicsClientId=w._cid)
            return (np.array(lo) + np.array(hi)) / 2

        for built, printed in (([0, 1, 2, 3, 4, 5, 6, 7], 8), ([0, 1], 9), ([0, 1, 2, 3, 4, 5], 10), ([], 8)):
            w.set_built(built)
            bar = net.bar(printed)
            s0, s1 = np.array(bar.axis.start), np.array(bar.axis.end)
            pieces = w._element_pieces(printed, s0)
            L = float(np.linalg.norm(s1 - s0))
            assert len(pieces) == math.ceil(L / PIECE_LENGTH)
            assert pieces[0][1] == 0.0 and pieces[-1][2] == pytest.approx(L, abs=1e-12)
            assert all(a1 < a2 <= b1 + 1e-12 for (_, a1, b1), (_, a2, _) in zip(pieces, pieces[1:]))  # no gap
            for body, a, b in pieces:
                assert b - a == pytest.approx(PIECE_LENGTH)
                assert np.allclose(centre(body), s0 + (s1 - s0) * ((a + b) / 2 / L), atol=1e-9)
            for e in built:
                (body,) = w._active[e]
                assert np.allclose(centre(body), np.mean([net.bar(e).axis.start, net.bar(e).axis.end], axis=0),
                                   atol=1e-9)
            ids = [body for body, _, _ in pieces] + [w._active[e][0] for e in built]
            assert len(set(ids)) == len(ids)


def test_persistent_world_agrees_with_fresh_worlds(shared_cases) -> None:
    """Many queries on one world give the answers of a new world per query (no stale contacts)."""
    from barcli.importers import import_file, place_network

    cell = load_cell("abb_irb4600_40_255_track")
    net = import_file(shared_cases / "raw" / "coop_assembly" / "SP_arch.json")
    pl = json.loads((shared_cases / "cases.json").read_text())["cases"]["SP_arch"]["placement"]
    target = np.array(pl["build_plate_center"]) + [0, 0, net.bars[0].radius + pl["bottom_buffer"]]
    net = place_network(net, target, pl["roll"], pl["pitch"], pl["yaw"])
    kin = RobotKinematics.from_cell(cell)
    Q = []
    for e in net.bar_ids[::3]:
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = np.asarray(net.bar(e).axis.midpoint) + [0, 0, 0.05]
        Q += kin.ik(T)[:2]
    assert len(Q) >= 10
    with CollisionWorld(cell, net, kinematics=kin) as w:
        w.set_built(net.bar_ids)
        a = [w.is_free(q) for q in Q]
        # every bar at its place keeps the insert rule against the others (they only touch at joints), except
        # where the design itself puts two bars that are not joined within the 1 mm clearance (27 and 32:
        # 0.52 mm apart, by the capsule distance of their axes)
        close = set()
        for i, x in enumerate(net.bars):
            for y in net.bars[i + 1:]:
                gap = float(segment_segment_distances(x.axis.start, x.axis.end, y.axis.start, y.axis.end)[0])
                if gap - x.radius - y.radius < 0.001 and y.id not in net.neighbours()[x.id]:
                    close |= {x.id, y.id}
        assert close == {27, 32}
        assert {e for e in net.bar_ids if not w.element_free(e)} == close
    b = []
    for q in Q:
        with CollisionWorld(cell, net, kinematics=kin) as f:
            f.set_built(net.bar_ids)
            b.append(f.is_free(q))
    assert a == b
    assert 0 < sum(a) < len(a)  # both outcomes occur


def test_cell_paths_cannot_escape(tmp_path) -> None:
    from barcli.robot import find_cell

    cell = json.loads(find_cell("abb_irb4600_40_255").read_text())
    for bad in ["../../etc/passwd", "/etc/passwd", "sub/../../x.urdf"]:
        cell["data"]["robot"]["urdf"] = bad
        f = tmp_path / "cell.json"
        f.write_text(json.dumps(cell))
        with pytest.raises(InputError, match="leaves the cell's folder|not allowed"):
            load_cell(f)
    cell["data"]["robot"]["urdf"] = "missing.urdf"
    f.write_text(json.dumps(cell))
    with pytest.raises(InputError, match="file not found"):
        load_cell(f)
    # a URDF whose mesh path leaves its folder
    (tmp_path / "r.urdf").write_text('<robot name="r"><link name="base_link"><collision><geometry>'
                                     '<mesh filename="../secret.stl"/></geometry></collision></link></robot>')
    from barcli.robot import parse_urdf

    with pytest.raises(InputError, match="leaves its folder"):
        parse_urdf(tmp_path / "r.urdf")


def test_synthesized_track_world_matches_catalog_track_world() -> None:
    ref = load_cell("abb_irb4600_40_255_track")
    mine = load_cell("abb_irb4600_40_255").model_copy(update={"track": ref.track, "obstacles": ref.obstacles})
    rng = np.random.default_rng(3)
    with CollisionWorld(ref) as a, CollisionWorld(mine) as b:
        Q = rng.uniform(a.kin.lower, a.kin.upper, size=(300, 7))
        ra = [a.collisions(q) for q in Q]
        rb = [b.collisions(q) for q in Q]
    assert ra == rb
    assert sum(1 for r in ra if r) > 30 and sum(1 for r in ra if not r) > 30


def test_built_bar_through_the_robot_base_collides(fixed_cell) -> None:
    """The base link is tested against built bars too (not left static like the bars)."""
    kin = RobotKinematics.from_cell(fixed_cell)
    base_mesh = _stl_vertices(str(kin.urdf.links["base_link"].collisions[0].mesh))
    bar = ((-0.6, 0.0, 0.1), (0.6, 0.0, 0.1))
    assert (Delaunay(base_mesh).find_simplex(np.linspace(bar[0], bar[1], 30)) >= 0).any()
    with CollisionWorld(fixed_cell, network([bar + (0.01,)]), kinematics=kin) as w:
        w.set_built([0])
        assert ("base_link", "element 0") in {tuple(sorted(p)) for p in w.collisions(np.zeros(6))} | \
               {tuple(p) for p in w.collisions(np.zeros(6))}
        assert "floor" not in str(w.collisions(np.zeros(6)))  # the base stands on the floor by design


def test_elements_sharing_an_extrusion_node_may_overlap_there_only() -> None:
    """Extrusion elements meeting at a node overlap there by construction (allowed); an element that
    crosses another away from any shared node collides."""
    cell = load_cell("abb_irb120_3_58/extruder")
    r = 0.00075
    n0, n1, n2 = (0.35, 0.0, 0.0), (0.38, 0.0, 0.0), (0.35, 0.0, 0.03)
    net = BarNetwork(materials=[MAT], bars=[
        Bar(id=0, axis=Line(start=n0, end=n1), radius=r, material="wood", nodes=(0, 1)),
        Bar(id=1, axis=Line(start=n0, end=n2), radius=r, material="wood", nodes=(0, 2)),
        Bar(id=2, axis=Line(start=(0.365, -0.01, 0.0), end=(0.365, 0.01, 0.0)), radius=r, material="wood",
            nodes=(3, 4)),
    ], joints=[Joint(bars=(0, 1), points=(n0, n0), kind="ball", node=0)])
    # elements 0, 1 and 2 rest on the desk: grounded ones may sink in to their axis, others not
    grounded = net.model_copy(update={"supports": [Support(bar=0, point=n0), Support(bar=1, point=n0),
                                                   Support(bar=2, point=(0.365, 0, 0))]})
    with CollisionWorld(cell, grounded) as w:
        assert w.element_free(1, built=[0])  # 90 deg at node 0: the cylinders overlap around the node
        assert not w.element_free(2, built=[0])  # crosses element 0 mid-span, no joint
        assert w.element_collisions(2, built=[0]) == [("element 2", "element 0")]
        assert w.element_free(2, built=[1])  # 15 mm from element 1
    with CollisionWorld(cell, net) as w:
        assert w.element_collisions(2, built=[]) == [("element 2", "floor")]


def test_world_without_network_and_bad_input(fixed_cell) -> None:
    from barcli.errors import KinematicsError

    with CollisionWorld(fixed_cell) as w:
        with pytest.raises(KinematicsError, match="no bar network"):
            w.attach(0, np.eye(4))
        with pytest.raises(KinematicsError, match="6 joints"):
            w.is_free(np.zeros(7))
        assert w.segment_free(np.zeros(6), np.radians([30, 10, -10, 20, 30, 40]))
    with CollisionWorld(fixed_cell, network([((1, 0, 1), (1.2, 0, 1), 0.01)])) as w:
        with pytest.raises(KinematicsError, match="element 5 is not in the network"):
            w.set_built([5])


def test_element_free_leaves_the_partial_structure_alone(fixed_cell) -> None:
    net = network([((1.2, -0.3, 0.8), (1.2, 0.3, 0.8), 0.013), ((1.0, 0.0, 0.8), (1.4, 0.0, 0.8), 0.013)])
    with CollisionWorld(fixed_cell, net) as w:
        w.set_built([1])
        assert not w.element_free(0, built=[1])
        assert w.element_free(0, built=[])
        assert w.built == frozenset({1})
        assert not w.element_free(0)  # against the current partial structure
        assert w.built == frozenset({1})


def test_short_arch_bars_are_reachable_in_the_paper_cell(shared_cases) -> None:
    """Placed as bench/cases/cases.json says, every Short Arch bar can be held at its place (a grasp from
    above or the side, collision-free IK), and most still can with all the others built."""
    from barcli.importers import import_file, place_network
    from barcli.robot.chain import rotation

    cell = load_cell("abb_irb4600_40_255_track")
    kin = RobotKinematics.from_cell(cell)
    net = import_file(shared_cases / "raw" / "coop_assembly" / "SP_arch.json")
    pl = json.loads((shared_cases / "cases.json").read_text())["cases"]["SP_arch"]["placement"]
    net = place_network(net, np.array(pl["build_plate_center"]) + [0, 0, net.bars[0].radius + pl["bottom_buffer"]],
                        pl["roll"], pl["pitch"], pl["yaw"])
    alone = with_others = 0
    with CollisionWorld(cell, net, kinematics=kin) as w:
        for b in net.bars:
            T = bar_frame(b.axis.start, b.axis.end)
            f1 = f2 = False
            for ang in np.linspace(0, 2 * np.pi, 12, endpoint=False):
                T_bar_tcp = np.eye(4)
                T_bar_tcp[:3, :3] = rotation(np.array([1.0, 0, 0]), ang + np.pi)
                sols = kin.ik(T @ T_bar_tcp)[:40]
                if not sols:
                    continue
                w.attach(b.id, np.linalg.inv(T_bar_tcp))
                w.set_built([])
                f1 = f1 or any(w.is_free(s) for s in sols)
                w.set_built([e for e in net.bar_ids if e != b.id])
                w.set_contact(Contact("insert", b.id))  # at its final pose it may touch its joined bars
                f2 = f2 or any(w.is_free(s) for s in sols)
                w.set_contact()
                if f1 and f2:
                    break
            alone += f1
            with_others += f2
    assert alone == len(net.bars)
    assert with_others >= 0.8 * len(net.bars)


def test_user_cell_with_relative_mesh_obstacle(tmp_path) -> None:
    """A cell file beside its mesh: the path resolves relative to the cell, the mesh collides by name."""
    import shutil

    from barcli.robot import find_cell

    kin = RobotKinematics.from_cell(load_cell("abb_irb4600_40_255"))
    (tmp_path / "meshes").mkdir()
    shutil.copy(kin.urdf.links["link_5"].collisions[0].mesh, tmp_path / "meshes" / "rock.stl")  # a 16 cm blob
    doc = json.loads(find_cell("abb_irb4600_40_255").read_text())
    doc["data"]["robot"] = {"model": "abb_irb4600_40_255"}  # the catalog's URDF and SRDF
    doc["data"]["obstacles"] = [{"kind": "mesh", "name": "rock", "path": "meshes/rock.stl",
                                 "frame": {"point": [1.58 + 0.3705 + 0.05, 0.0, 1.765]}}]
    (tmp_path / "cell.json").write_text(json.dumps(doc))
    cell = load_cell(tmp_path / "cell.json")
    assert cell.obstacles[0].path == str((tmp_path / "meshes" / "rock.stl").resolve())
    with CollisionWorld(cell) as w:
        assert ("rock", "tool") in {tuple(sorted(p)) for p in w.collisions(np.zeros(6))}
        assert w.is_free(np.radians([90, 0, 0, 0, 0, 0]))
    doc["data"]["obstacles"][0]["path"] = "../rock.stl"
    (tmp_path / "cell.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"\$\.data\.obstacles\[0\]\.path: path '../rock.stl' leaves"):
        load_cell(tmp_path / "cell.json")


def test_batched_quaternions_are_pybullets() -> None:
    """``quaternions`` (many rotations at once) agrees with ``bullet.quaternion`` row by row, every branch
    (random rotations and the half turns about each axis, whose trace is -1), and PyBullet turns each
    back into its matrix."""
    from scipy.spatial.transform import Rotation

    from barcli.collision.bullet import pb, quaternion
    from barcli.collision.world import quaternions

    R = np.concatenate([Rotation.random(2000, random_state=5).as_matrix(),
                        np.array([np.diag(d) for d in ((1, -1, -1), (-1, 1, -1), (-1, -1, 1), (1, 1, 1))], float)])
    Q = quaternions(R)
    assert np.abs(Q - np.array([quaternion(r) for r in R])).max() < 1e-15
    for r, q in zip(R[::50], Q[::50]):
        assert np.abs(np.array(pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3) - r).max() < 1e-12


def test_world_keeps_few_moving_bodies_and_the_same_verdicts(fixed_cell) -> None:
    """Holding eight bars in turn (and probing one at its place) leaves at most ``MOVING_KEPT`` moving
    bodies in PyBullet (each body costs every query), and each held bar gives the verdicts of a fresh
    world holding it, at 40 configurations near a post, also after its body was removed and made again."""
    from barcli.collision.bullet import pb
    from barcli.collision.world import MOVING_KEPT

    kin = RobotKinematics.from_cell(fixed_cell)
    bars = [((1.4, 0.0, 0.0), (1.4, 0.0, 2.0), 0.03)] + [((0.0, 0.0, 3.0), (0.4 + 0.1 * i, 0.0, 3.0), 0.01)
                                                        for i in range(8)]
    net = network(bars)
    rng = np.random.default_rng(2)
    Q = [np.radians([0, 20, 10, 0, 30, 0]) + rng.normal(0.0, 0.3, 6) for _ in range(40)]
    grasp = np.eye(4)
    with CollisionWorld(fixed_cell, net, kinematics=kin) as w:
        w.set_built([0])
        start = pb.getNumBodies(physicsClientId=w._cid)
        got = {}
        for e in list(range(1, 9)) + [1]:
            w.attach(e, grasp)
            got[e] = [w.is_free(q) for q in Q]
            w.detach()
            assert len(w._moving) <= MOVING_KEPT
            assert pb.getNumBodies(physicsClientId=w._cid) <= start + MOVING_KEPT
        assert w.element_free(5, built=[0])
        assert len(w._moving) <= MOVING_KEPT
    for e in (1, 4, 8):
        with CollisionWorld(fixed_cell, net, kinematics=kin) as fresh:
            fresh.set_built([0])
            fresh.attach(e, grasp)
            assert got[e] == [fresh.is_free(q) for q in Q]
    assert 5 < sum(got[8]) < 35


def test_design_pose_bodies_stand_only_while_built(fixed_cell) -> None:
    """A bar's design-pose body exists only while a partial structure stands it there (every body costs
    each query its bounding box even while switched off); made again when built again, it stands where
    the bar is: its bounding box is the analytic one of the inflated cylinder on the bar's axis."""
    from barcli.collision.bullet import pb

    net = network([((1.0, -0.3, 0.8), (1.0, 0.3, 0.8), 0.02), ((1.2, 0.0, 0.5), (1.2, 0.0, 1.1), 0.015),
                   ((0.9, 0.2, 0.6), (1.3, -0.2, 0.6), 0.01)])
    with CollisionWorld(fixed_cell, net) as w:
        n0 = pb.getNumBodies(physicsClientId=w._cid)
        w.set_built([1])
        assert pb.getNumBodies(physicsClientId=w._cid) == n0 + 1
        w.set_built([0, 1])
        assert pb.getNumBodies(physicsClientId=w._cid) == n0 + 2
        box0 = pb.getAABB(w._static[0], -1, physicsClientId=w._cid)
        w.set_built([1])
        assert pb.getNumBodies(physicsClientId=w._cid) == n0 + 1  # bar 0 left the world
        w.set_built([1, 0])
        assert np.allclose(pb.getAABB(w._static[0], -1, physicsClientId=w._cid), box0, atol=1e-12)
        w.set_built([1])
        k = w.inflate
        lo, hi = pb.getAABB(w._static[1], -1, physicsClientId=w._cid)
        r, half = 0.015 + k, 0.3 + k  # bar 1 runs along z from 0.5 to 1.1 m
        assert np.allclose(lo, (1.2 - r, -r, 0.8 - half), atol=2e-3) and np.allclose(hi, (1.2 + r, r, 0.8 + half),
                                                                                      atol=2e-3)
        with pytest.raises(Exception):
            w.set_built([7])
