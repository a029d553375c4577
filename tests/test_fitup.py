"""Deformed geometry of partial structures and the fit-up gap at placement, against analytic beams and PyNite."""

from __future__ import annotations

import json

import numpy as np
import pytest

from barcli import api
from barcli.errors import StructureError
from barcli.fea import Mesh, StructuralModel, fit_up, fit_up_history
from barcli.fea.mesh import SEGMENT
from barcli.model import (Bar, BarNetwork, G_STANDARD, Joint, Line, Material, Node, Section, Support,
                          save_document)

E, G_MOD = 210e9, 81e9
STEEL = Material(id="steel", E=E, G=G_MOD, density=7850.0)
R = 0.01          # m: a solid 20 mm steel rod ...
L = 1.0           # m: ... 1 m long sags w L^4 / 8 EI = 1.83 mm at its free tip
Z = 1.0           # m, height of the cantilever
A, I, _, J = Section().properties(R)
W = STEEL.density * A * G_STANDARD   # N/m
TIP = W * L**4 / (8 * E * I)


def cantilever_curve(x):
    """Analytic Euler-Bernoulli deflection (m, downwards) of a cantilever under its own weight."""
    return W * x**2 * (6 * L**2 - 4 * L * x + x**2) / (24 * E * I)


def two_bar_cantilever() -> BarNetwork:
    """Bar 0 horizontal along x, fixed at its root; bar 1 crosses above its tip, joined tangentially there."""
    bars = [Bar(id=0, axis=Line(start=(0, 0, Z), end=(L, 0, Z)), radius=R, material="steel"),
            Bar(id=1, axis=Line(start=(L, -0.3, Z + 2 * R), end=(L, 0.3, Z + 2 * R)), radius=R, material="steel")]
    return BarNetwork(materials=[STEEL], bars=bars, supports=[Support(bar=0, point=(0, 0, Z))],
                      joints=[Joint(bars=(0, 1), points=((L, 0, Z), (L, 0, Z + 2 * R)))])


def pynite_cantilever_tip() -> float:
    """Tip deflection (m) of the same cantilever by PyNite (an independent FE code)."""
    Pynite = pytest.importorskip("Pynite")
    fe = Pynite.FEModel3D()
    fe.add_material("steel", E, G_MOD, E / (2 * G_MOD) - 1, STEEL.density * G_STANDARD)
    fe.add_section("rod", A, I, I, J)
    fe.add_node("root", 0.0, 0.0, Z)
    fe.add_node("tip", L, 0.0, Z)
    fe.add_member("bar", "root", "tip", "steel", "rod")
    fe.add_member_dist_load("bar", "FZ", -W, -W)
    fe.def_support("root", True, True, True, True, True, True)
    fe.analyze_linear(check_stability=False)
    return -fe.nodes["tip"].DZ["Combo 1"]


def test_fit_up_gap_of_a_bar_joined_at_a_cantilever_tip_is_the_tip_deflection():
    net = two_bar_cantilever()
    model = StructuralModel.from_network(net)
    first, second = fit_up_history(model, net, [0, 1])
    assert first.gap == 0.0 and first.neighbour is None      # on the ground: nothing built to fit to
    assert 1e-3 < TIP < 3e-3
    assert second.gap == pytest.approx(TIP, rel=1e-6)
    assert second.gap == pytest.approx(pynite_cantilever_tip(), rel=1e-6)
    assert second.neighbour == 0 and second.joint == 0
    np.testing.assert_allclose(second.point, (L, 0, Z))
    # the order matters: bar 1 alone floats, so bar 0 placed after it has no deformed shape to fit to
    assert fit_up(model, net, [1], 0) is None


def test_displaced_contact_points_and_the_cantilever_curve():
    net = two_bar_cantilever()
    shape = StructuralModel.from_network(net).deformed([0])
    (c,) = shape.contact_points(net)
    assert (c.joint, c.side, c.bar) == (0, 0, 0)
    np.testing.assert_allclose(c.displaced, (L, 0, Z - TIP), rtol=0, atol=1e-9 * TIP)
    # midspan: one beam element from root to tip. Hermite + own-weight bubble is the exact EB field
    mid = (L / 2, 0, Z)
    exact = cantilever_curve(L / 2)
    np.testing.assert_allclose(shape.displaced(0, mid, "hermite"), (L / 2, 0, Z - exact), rtol=0, atol=1e-9 * exact)
    xs = np.linspace(0, L, 9)
    pts = np.c_[xs, 0 * xs, Z + 0 * xs]
    np.testing.assert_allclose(-shape.displacement(0, pts, "hermite")[:, 2], cantilever_curve(xs),
                               rtol=1e-9, atol=1e-15)
    # linear: the chord between the nodes, within its bound h^2/8 max|v''| (v'' = w L^2 / 2 EI at the root)
    lin = -shape.displacement(0, mid, "linear")[2]
    assert lin == pytest.approx(TIP / 2, rel=1e-9)
    assert abs(lin - exact) <= L**2 / 8 * W * L**2 / (2 * E * I)
    with pytest.raises(StructureError, match="not built"):
        shape.displacement(1, mid)


def fine_cantilever_model(n: int) -> StructuralModel:
    """The cantilever as one bar of n beam elements, by hand (no network: axes from the chain)."""
    pts = np.c_[np.linspace(0, L, n + 1), np.zeros(n + 1), np.full(n + 1, Z)]
    ends = np.c_[np.arange(n), np.arange(1, n + 1)][::-1]          # listed tip first: order must not matter
    mesh = Mesh(points=pts, ends=ends, kind=np.full(n, SEGMENT), owner=np.zeros((n, 2), dtype=np.int64),
                props=np.tile((A, I, I, J, E, G_MOD), (n, 1)), weight=np.full(n, W), fixed=np.arange(n + 1) == 0,
                node_bar=np.zeros(n + 1, dtype=np.int64), bar_ids=np.array([0]), node_ids=np.full(n + 1, -1))
    return StructuralModel.from_mesh(mesh)


def test_linear_and_hermite_interpolation_agree_within_the_linear_bound_on_a_fine_chain():
    n = 16
    shape = fine_cantilever_model(n).deformed([0])
    h = L / n
    xs = (np.arange(n) + 0.5) * h                                  # segment midpoints: worst for linear
    pts = np.c_[xs, 0 * xs, Z + 0 * xs]
    lin = -shape.displacement(0, pts, "linear")[:, 2]
    her = -shape.displacement(0, pts, "hermite")[:, 2]
    np.testing.assert_allclose(her, cantilever_curve(xs), rtol=1e-9)
    bound = h**2 / 8 * W * L**2 / (2 * E * I)
    assert np.abs(lin - her).max() <= bound
    assert np.abs(lin - her).max() > 0.1 * bound                   # and the bound is not vacuous
    np.testing.assert_allclose(shape.displacement(0, (0, 0, Z)), 0.0, atol=1e-18)


def space_frame(split: int) -> BarNetwork:
    """A 3D frame with inclined members, every member split into ``split`` collinear elements."""
    corners = [(0, 0, 0), (1.2, 0, 0), (0.3, 1.0, 0), (0.5, 0.4, 0.9), (1.4, 0.9, 1.1)]
    members = [(0, 3), (1, 3), (2, 3), (3, 4), (1, 4)]
    pts = [np.array(p, float) for p in corners]
    nodes = [Node(id=i, point=tuple(p)) for i, p in enumerate(pts)]
    bars = []
    for a, b in members:
        ids = [a]
        for k in range(1, split):
            nodes.append(Node(id=len(nodes), point=tuple(pts[a] + (pts[b] - pts[a]) * k / split)))
            ids.append(len(nodes) - 1)
        ids.append(b)
        for i0, i1 in zip(ids[:-1], ids[1:]):
            bars.append(Bar(id=len(bars), axis=Line(start=nodes[i0].point, end=nodes[i1].point), radius=0.012,
                            material="steel", nodes=(i0, i1)))
    sup = [Support(bar=k, point=nodes[n].point) for n in (0, 1, 2) for k, b in enumerate(bars) if n in b.nodes]
    return BarNetwork(materials=[STEEL], bars=bars, supports=sup, nodes=nodes)


def test_hermite_inside_a_coarse_element_is_the_fine_mesh_solution_in_3d():
    """Any orientation, both bending planes, axial: the coarse model's field equals the split model's nodes."""
    split = 4
    coarse, fine = space_frame(1), space_frame(split)
    cs = StructuralModel.from_network(coarse).deformed(coarse.bar_ids)
    fm = StructuralModel.from_network(fine)
    fr = fm.analyze(fine.bar_ids, full=True)
    scale = np.nanmax(np.abs(fr.displacements[:, :3]))
    assert scale > 1e-5
    checked = 0
    for node in fine.nodes[len(coarse.nodes):]:
        member = (node.id - len(coarse.nodes)) // (split - 1)
        got = cs.displacement(member, node.point, "hermite")
        want = fr.displacements[int(np.flatnonzero(fm.mesh.node_ids == node.id)[0]), :3]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-7 * scale)
        checked += 1
    assert checked == 5 * (split - 1)


def extrusion_cantilever() -> BarNetwork:
    """Extrusion: element 0 from the fixed node 0 out to node 1 (a 1 m cantilever), element 1 on to node 2."""
    pts = [(0, 0, Z), (L, 0, Z), (L, 0.2, Z)]
    nodes = [Node(id=i, point=p) for i, p in enumerate(pts)]
    bars = [Bar(id=0, axis=Line(start=pts[0], end=pts[1]), radius=R, material="steel", nodes=(0, 1)),
            Bar(id=1, axis=Line(start=pts[1], end=pts[2]), radius=R, material="steel", nodes=(1, 2))]
    return BarNetwork(process="extrusion", materials=[STEEL], bars=bars, nodes=nodes,
                      supports=[Support(bar=0, point=pts[0])])


def test_extrusion_fit_up_is_the_start_node_displacement():
    net = extrusion_cantilever()
    model = StructuralModel.from_network(net)
    first, second = fit_up_history(model, net, [0, 1], from_node=True, start_nodes={0: 0, 1: 1})
    assert first.gap == 0.0 and first.node == 0             # printed from the support, which does not move
    assert second.node == 1 and second.gap == pytest.approx(TIP, rel=1e-6)
    assert second.gap == pytest.approx(pynite_cantilever_tip(), rel=1e-6)
    # printed from its free end (node 2, which nothing built has): nothing to fit to
    assert fit_up(model, net, [0], 1, from_node=True, start_node=2).gap == 0.0
    # no recorded direction: the worse of its two nodes
    assert fit_up(model, net, [0], 1, from_node=True).gap == pytest.approx(TIP, rel=1e-6)


# -- plans: recorded by barcli plan, recomputed by barcli check and analyze -------------------------

CELL = "abb_irb4600_40_255_track"


@pytest.fixture(scope="module")
def arch(repo_root):
    return api.load_design(repo_root / "examples" / "tet_arch.json")


@pytest.fixture(scope="module")
def arch_plan(arch):
    return api.plan(arch, CELL, {"motion": False, "seed": 0})


def test_plan_records_gaps_that_match_an_independent_nodal_computation(arch, arch_plan):
    """Each gap = the largest translation of a built neighbour's contact node, by the direct FEA path."""
    model = StructuralModel.from_network(arch)
    pts = model.mesh.points
    built = []
    gaps = []
    for step in arch_plan.steps:
        want, scale = 0.0, 0.0
        if built:
            res = model.analyze(built, full=True, nodal_loads=np.zeros((model.mesh.n_nodes, 6)))  # SuperLU path
            scale = res.max_displacement
            for jt in arch.joints:
                for side in (0, 1):
                    if jt.bars[1 - side] == step.element and jt.bars[side] in built:
                        node = int(np.argmin(np.linalg.norm(pts - np.asarray(jt.points[side]), axis=1)))
                        want = max(want, float(np.linalg.norm(res.displacements[node, :3])))
        assert step.fit_up_gap == pytest.approx(want, rel=1e-9, abs=1e-9 * scale + 1e-15)
        gaps.append(want)
        built.append(step.element)
    assert arch_plan.steps[0].fit_up_gap == 0.0
    assert 1e-5 < max(gaps) < 5e-3


def test_check_recomputes_fit_up_and_flags_a_tampered_gap(repo_root, arch, arch_plan, tmp_path, capsys):
    from barcli.cli.main import main

    report = api.check(arch_plan, arch, CELL, collisions=False)
    assert "fit-up" not in report.kinds()
    recorded = [s.fit_up_gap for s in arch_plan.steps]
    assert report.max_fit_up_gap == pytest.approx(max(recorded), rel=1e-9)
    assert [r["fit_up_gap_m"] for r in report.fit_up_gaps] == pytest.approx(recorded, rel=1e-9, abs=1e-15)
    k = int(np.argmax(recorded))
    steps = [s.model_copy(update={"fit_up_gap": s.fit_up_gap + 2e-9}) if s.index == k else s for s in arch_plan.steps]
    bad = arch_plan.model_copy(update={"steps": steps})
    report = api.check(bad, arch, CELL, collisions=False)
    fit = [p for p in report.problems if p.kind == "fit-up"]
    assert len(fit) == 1 and fit[0].step == k and fit[0].element == arch_plan.steps[k].element
    path = tmp_path / "tampered.json"
    save_document(bad, path)
    code = main(["check", str(path), "--design", str(repo_root / "examples" / "tet_arch.json"), "--cell", CELL,
                 "--no-collisions"])
    err = capsys.readouterr().err
    assert code == 1
    assert "fit-up: records a fit-up gap of" in err
    assert f"max fit-up gap {max(recorded) * 1000:.3f} mm" in err


def test_analyze_sequence_json_gives_the_fit_up_gap_per_step(repo_root, arch_plan, tmp_path, capsys):
    from barcli.cli.main import main

    path = tmp_path / "plan.json"
    save_document(arch_plan, path)
    code = main(["analyze", str(repo_root / "examples" / "tet_arch.json"), "--sequence", str(path), "--format", "json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    got = [s["fit_up_gap_m"] for s in out["steps"]]
    assert got == pytest.approx([s.fit_up_gap for s in arch_plan.steps], rel=1e-9, abs=1e-15)
    assert out["max_fit_up_gap_m"] == pytest.approx(max(got))


def test_extrusion_plan_records_the_start_node_displacement(repo_root):
    net = api.load_design(repo_root / "examples" / "extrusion_frame.json")
    plan = api.plan(net, "abb_irb4600_40_255_track/extruder", {"motion": False, "seed": 0})
    assert plan.status == "solved"
    model = StructuralModel.from_network(net)
    built = []
    for step in plan.steps:
        (a, _b), = [act.direction for act in step.actions if act.direction is not None]
        want, scale = 0.0, 0.0
        if built:
            res = model.analyze(built, full=True, nodal_loads=np.zeros((model.mesh.n_nodes, 6)))
            scale = res.max_displacement
            u = res.displacements[int(np.flatnonzero(model.mesh.node_ids == a)[0]), :3]
            want = 0.0 if np.isnan(u).any() else float(np.linalg.norm(u))
        assert step.fit_up_gap == pytest.approx(want, rel=1e-6, abs=1e-6 * scale + 1e-15)
        built.append(step.element)
    assert max(s.fit_up_gap for s in plan.steps) > 0.0


def test_chord_of_a_sagging_cantilever_encloses_the_analytic_curve():
    """Chord = displaced ends; deviation = max distance of the analytic curve from that chord."""
    net = two_bar_cantilever()
    ch = StructuralModel.from_network(net).deformed([0]).chord(0, n=401)
    np.testing.assert_allclose(ch.start, (0, 0, Z), atol=1e-15)
    np.testing.assert_allclose(ch.end, (L, 0, Z - TIP), rtol=0, atol=1e-9 * TIP)
    xs = np.linspace(0, L, 20001)
    curve = np.c_[xs, 0 * xs, Z - cantilever_curve(xs)]
    d = ch.end - ch.start
    t = np.clip((curve - ch.start) @ d / (d @ d), 0, 1)
    want = np.linalg.norm(curve - (ch.start + t[:, None] * d), axis=1).max()
    assert 0.1 * TIP < want < TIP
    assert ch.deviation == pytest.approx(want, rel=1e-4)


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_rigid_fit_recovers_a_rigid_motion_and_takes_the_smallest_rotation_for_a_line():
    from barcli.fea import rigid_fit

    rng = np.random.default_rng(7)
    R, t = random_rotation(rng), rng.normal(size=3)
    pts = rng.normal(size=(4, 3))
    T, res = rigid_fit(pts, pts @ R.T + t)
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], t, atol=1e-12)
    assert res < 1e-12
    # two points: their line is turned onto the target line by the smallest rotation (no spin about it)
    line = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    target = np.array([[0.0, 0, 0], [np.cos(0.3), np.sin(0.3), 0]]) + (0.1, 0.2, 0.3)
    T, res = rigid_fit(line, target)
    assert res < 1e-12
    np.testing.assert_allclose(T[:3, :3] @ (0, 0, 1.0), (0, 0, 1.0), atol=1e-12)   # rotation about z only
    T, res = rigid_fit([(1.0, 2, 3)], [(1.0, 2, 2.5)])
    np.testing.assert_allclose(T, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -0.5], [0, 0, 0, 1]], atol=1e-15)


def test_compensation_moves_the_bar_at_the_cantilever_tip_down_by_the_tip_deflection():
    from barcli.fea import compensation

    net = two_bar_cantilever()
    model = StructuralModel.from_network(net)
    c = compensation(model, net, [0], 1)
    np.testing.assert_allclose(c.transform[:3, :3], np.eye(3), atol=1e-15)     # one contact: a translation
    np.testing.assert_allclose(c.transform[:3, 3], (0, 0, -TIP), rtol=0, atol=1e-9 * TIP)
    assert c.shift == pytest.approx(TIP, rel=1e-6) and c.residual < 1e-15
    assert compensation(model, net, [], 0).shift == 0.0                          # nothing built: design pose
    ext = extrusion_cantilever()
    c = compensation(StructuralModel.from_network(ext), ext, [0], 1, from_node=True, start_node=1)
    np.testing.assert_allclose(c.transform[:3, 3], (0, 0, -TIP), rtol=0, atol=1e-6 * TIP)


def test_deformed_shapes_are_cached_per_set_of_bars_and_stay_the_analytic_cantilever():
    """The model keeps a deformed shape per set of bars (any order asks for the same one) and an infeasible
    set raises every time; a cached shape is the analytic cantilever, like a fresh model's."""
    net = two_bar_cantilever()
    model = StructuralModel.from_network(net)
    both = model.deformed([1, 0])
    assert model.deformed([0, 1]) is both and list(both.bars) == [0, 1]
    assert float(-both.displacement(0, (L, 0.0, Z))[2]) > TIP       # bar 1 hangs on the tip: it sags more
    alone = model.deformed([0])
    x = np.linspace(0.0, L, 9)
    pts = np.stack([x, np.zeros_like(x), np.full_like(x, Z)], axis=1)
    np.testing.assert_allclose(-alone.displacement(0, pts)[:, 2], cantilever_curve(x), rtol=1e-9, atol=1e-15)
    db = alone.bars[0]                       # the chain's nodes, gathered for all bars at once
    np.testing.assert_allclose(-db.node_displacements[:, 2], cantilever_curve(db.node_points[:, 0]), rtol=1e-9,
                               atol=1e-15)
    assert db.node_points[-1, 0] == pytest.approx(L) and not db.node_points.flags.writeable
    fresh = StructuralModel.from_network(net).deformed([0, 1])
    np.testing.assert_array_equal(fresh.result.displacements, model.deformed([0, 1]).result.displacements)
    for _ in range(2):
        with pytest.raises(StructureError, match="floating"):
            model.deformed([1])
