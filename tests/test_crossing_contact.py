"""Filaments crossing closer than their diameter touch by design at the crossing (issue 14): the nozzle
rule lets the nozzle tip, and nothing else, touch the crossed element within ``CROSSING_ZONE`` of the
crossing. Real PyBullet (the planner's inflated world and ``barcli check``'s exact one), real IK, the
real planner and checker; truth: the analytic depth of the tip's flat end in the crossed filament."""

from __future__ import annotations

import numpy as np
import pytest

from barcli import api
from barcli.collision import CROSSING_ZONE, CollisionWorld, Contact, ContactRule, crossing_contacts
from barcli.collision.contact import near_unjoined_pairs
from barcli.examples import PLA
from barcli.export.check import check_plan
from barcli.model import Bar, BarNetwork, Line, Node, PlanRequest, Support
from barcli.motion.extrude import ToolOrientation
from barcli.robot import RobotKinematics, load_cell

CELL = "abb_irb120_3_58/extruder"
R = 0.0015  # m, 3 mm filament
X0, H = 0.35, 0.05  # m: the crossing's x (and y = 0) and the printed filament's height
GAP = 0.00209  # m between the axes: closer than the diameter, the filaments fuse
TIP_BELOW_TCP = 0.003  # m: the extruder's tip cylinder ends 3 mm short of the TCP along the nozzle axis
CONE_BELOW_TCP = 0.0055  # m: where the cone above the tip ends
HULL = 0.001  # m: PyBullet collides the tool's URDF cylinders as convex hulls with a 1 mm margin (world doc)


def crossed(gap: float = GAP) -> BarNetwork:
    """Element 0 along x, ``gap`` above element 1 (along y), crossing it at (X0, 0); each cantilevered
    from a support of its own (30 mm each side of the crossing)."""
    pts = [(X0 - 0.03, 0.0, H + gap), (X0 + 0.03, 0.0, H + gap), (X0, -0.03, H), (X0, 0.03, H)]
    return BarNetwork(process="extrusion", units="m", materials=[PLA],
                      nodes=[Node(id=i, point=p) for i, p in enumerate(pts)],
                      bars=[Bar(id=0, axis=Line(start=pts[0], end=pts[1]), radius=R, material=PLA.id, nodes=(0, 1)),
                            Bar(id=1, axis=Line(start=pts[2], end=pts[3]), radius=R, material=PLA.id, nodes=(2, 3))],
                      supports=[Support(bar=0, point=pts[0]), Support(bar=1, point=pts[2])])


@pytest.fixture(scope="module")
def cell():
    return load_cell(CELL)


def _down(kin, x: float, y: float, z: float) -> np.ndarray:
    """A configuration with the TCP at (x, y, z), nozzle pointing straight down."""
    T = np.eye(4)
    T[:3, :3] = ToolOrientation(0, np.array([0.0, 0.0, 1.0]), 0.0).rotation()
    T[:3, 3] = (x, y, z)
    return kin.ik(T)[0]


def _pairs(world: CollisionWorld, q) -> dict[tuple[str, str], float]:
    return {(p.a, p.b): p.distance for p in world.distances(q) if p.violates}


def test_crossing_is_a_contact_by_design_and_nothing_else_is(cell) -> None:
    net = crossed()
    (c,) = crossing_contacts(net).values()
    assert c.bars == (0, 1) and c.distance == pytest.approx(GAP, abs=1e-12)
    assert crossing_contacts(crossed(2 * R + 1e-4)) == {}  # 3.1 mm apart: no crossing
    # an assembly-style design check lists the pair, the crossing rule leaves it out
    assert [p[:2] for p in near_unjoined_pairs(net, ContactRule())] == [(0, 1)]
    assert near_unjoined_pairs(net, ContactRule(), skip=crossing_contacts(net)) == []
    kin = RobotKinematics.from_cell(cell)
    at = _down(kin, X0, 0.0, H)                       # printing element 1 right under element 0
    off = _down(kin, X0 + 0.015, 0.0, H)              # 15 mm along element 0 from the crossing
    low = _down(kin, X0, 0.0, H - TIP_BELOW_TCP)      # 3 mm lower: the cone reaches element 0 too
    # truth: the tip's flat end 3 mm above the TCP, element 0's top 2.09 + 1.5 mm above it, plus the hull margin
    tip_depth = GAP + R - TIP_BELOW_TCP + HULL              # 1.59 mm
    cone_depth = GAP + R - (CONE_BELOW_TCP - TIP_BELOW_TCP) + HULL  # 2.09 mm
    for exact in (True, False):
        with CollisionWorld(cell, net, exact=exact) as w:
            w.set_built([0])
            w.set_contact(Contact("nozzle", 1))
            assert w.is_free(at), w.collisions(at)
            assert w.collisions(off) == [("tool_nozzle_tip", "element 0")]
            assert w.collisions(low) == [("tool", "element 0")]
    with CollisionWorld(cell, net, exact=True) as w:  # barcli check's exact distances
        w.set_built([0])
        w.set_contact(Contact("nozzle", 1))
        assert _pairs(w, at) == {}
        assert _pairs(w, off)[("tool_nozzle_tip", "element 0")] == pytest.approx(-tip_depth, abs=5e-5)
        assert _pairs(w, low)[("tool", "element 0")] == pytest.approx(-cone_depth, abs=5e-5)
        everything = {(p.a, p.b): p.distance for p in w.distances(at)}
        assert ("tool_nozzle_tip", "element 0") not in everything  # allowed: not a constraint at all
    with CollisionWorld(cell, crossed(2 * R + 1e-4), exact=True) as w:  # 3.1 mm apart: not fused, no allowance
        w.set_built([0])
        w.set_contact(Contact("nozzle", 1))
        assert _pairs(w, at)[("tool_nozzle_tip", "element 0")] == pytest.approx(
            -(2 * R + 1e-4 + R - TIP_BELOW_TCP + HULL), abs=5e-5)


def test_crossing_zone_edge_planner_is_stricter_than_check(cell) -> None:
    """The tip slid along element 0 away from the crossing: the exact world allows its contact while the
    contact point lies within ``CROSSING_ZONE`` (10 mm) of the crossing, the planner's inflated world, whose
    contact points lie up to its inflation (1.25 mm) off the true surface, only within 10 - 1.25 mm."""
    net = crossed()
    kin = RobotKinematics.from_cell(cell)
    with CollisionWorld(cell, net, exact=True) as exact, CollisionWorld(cell, net) as planner:
        assert planner.inflate == pytest.approx(0.00125)
        for w in (exact, planner):
            w.set_built([0])
            w.set_contact(Contact("nozzle", 1))
        free = {dx: (exact.is_free(q), planner.is_free(q))
                for dx in (0.008, 0.009, 0.011) for q in [_down(kin, X0 + dx, 0.0, H)]}
    assert free == {0.008: (True, True), 0.009: (True, False), 0.011: (False, False)}


def test_crossed_frame_plans_and_passes_check(cell) -> None:
    """Before the rule the crossing made the design unplannable ("contact rule", before any search)."""
    net = crossed()
    plan = api.plan(net, cell, PlanRequest(process="extrusion", tolerance=0.0015, time_limit=120, seed=0),
                    design_name="crossed", cell_name=CELL)
    assert plan.status == "solved", plan.report
    report = check_plan(plan, net, cell)
    assert report.ok, [p.as_dict() for p in report.problems]
