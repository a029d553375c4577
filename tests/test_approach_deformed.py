"""Place approaches sampled against the deformed partial structure: a cantilever whose tip sags 3 mm
(analytic w L^4 / 8 EI, barcli's FEA) onto the bar placed under it.

Bar 1 is placed tangent under bar 0, 5 cm from its tip. At the design pose a shallow approach that
leaves bar 0 by a little more than the clearance within its insertion is clear; against the sagged
bar 0 it is not. The truth is the FEA's own displaced axis of bar 0 (201 stations), measured to the
held bar's cylinder at exact poses, not the sampler's capsules.
"""

from __future__ import annotations

import numpy as np
import pytest

from barcli.collision import PLANNER_MARGIN, DeformedPoses
from barcli.fea import StructuralModel
from barcli.model import (Bar, BarNetwork, G_STANDARD, Joint, Line, Material, PlanRequest, Section, Support,
                          bar_frame, segment_segment_distances)
from barcli.motion import MotionPlanner
from barcli.motion.approach import sample_approaches
from barcli.motion.samplers import Samplers
from barcli.robot import load_cell

E = 210e9
STEEL = Material(id="steel", E=E, G=81e9, density=7850.0)
R = 0.01                                   # m, solid steel rods
A, I, _, _ = Section().properties(R)
W = STEEL.density * A * G_STANDARD         # N/m
TIP_SAG = 0.003                            # m: the length follows from w L^4 / 8 EI
L = (TIP_SAG * 8 * E * I / W) ** 0.25      # ~1.13 m
ROOT = np.array([2.0, -1.5, 0.6])          # fixed end; the rod points at the robot (-x)
TIP = ROOT - np.array([L, 0.0, 0.0])
HALF = 0.2                                 # m, half length of bar 1


def network(tip_sag: float = TIP_SAG) -> BarNetwork:
    """Bar 0: the cantilever (its tip sagging ``tip_sag`` m); bar 1 tangent under it (joined), along y,
    0.05 m from the tip."""
    root = ROOT
    tip = root - np.array([(tip_sag * 8 * E * I / W) ** 0.25, 0.0, 0.0])
    cross = tip + np.array([0.05, 0.0, 0.0])
    low = cross - np.array([0.0, 0.0, 2 * R])
    bars = [Bar(id=0, axis=Line(start=tuple(root), end=tuple(tip)), radius=R, material="steel"),
            Bar(id=1, axis=Line(start=tuple(low - [0, HALF, 0]), end=tuple(low + [0, HALF, 0])), radius=R,
                material="steel")]
    return BarNetwork(materials=[STEEL], bars=bars, supports=[Support(bar=0, point=tuple(root))],
                      joints=[Joint(bars=(0, 1), points=(tuple(cross), tuple(low)))])


def sagged_axis(model: StructuralModel) -> tuple[np.ndarray, np.ndarray]:
    """Bar 0's axis where the FEA of {0} puts it: (200, 3) segment starts and ends (m)."""
    pts = ROOT + np.linspace(0.0, 1.0, 201)[:, None] * (TIP - ROOT)
    moved = pts + np.asarray(model.deformed([0]).displacement(0, pts))
    return moved[:-1], moved[1:]


def approach_gap(ap, T_final: np.ndarray, axis: tuple[np.ndarray, np.ndarray], insertion_length: float) -> float:
    """Smallest surface gap (m) of bar 1's cylinder to bar 0 (on ``axis``) over the approach part of ``ap``
    (its start up to its exact insertion start, 41 poses)."""
    t_ins = ap.insertion_start(T_final, HALF, insertion_length)
    out = np.inf
    for t in np.linspace(0.0, t_ins, 41):
        P = ap.pose(T_final, float(t))
        a, b = P[:3, 3] - HALF * P[:3, 0], P[:3, 3] + HALF * P[:3, 0]
        d = segment_segment_distances(a[None], b[None], axis[0], axis[1])[0]
        out = min(out, float(d.min()) - 2 * R)
    return out


def test_the_tip_sags_by_the_analytic_deflection_onto_the_placed_bar():
    model = StructuralModel.from_network(network())
    u = model.deformed([0]).displacement(0, network().bar(0).axis.end)
    assert -u[2] == pytest.approx(W * L**4 / (8 * E * I), rel=1e-6)
    assert -u[2] == pytest.approx(TIP_SAG, rel=1e-9)


def test_approaches_clear_at_the_design_pose_but_not_of_the_sagged_bar_are_dropped():
    net = network()
    model = StructuralModel.from_network(net)
    req = PlanRequest()
    m = req.clearance * (1.0 + PLANNER_MARGIN)       # the sampler's and the collision world's margin
    samplers = Samplers(net, req, load_cell("abb_irb4600_40_255_track").tool)
    poses = DeformedPoses(model, net)(frozenset({0}))
    design = samplers.approaches(1, {0})
    deformed = samplers.approaches(1, {0}, poses)
    T_final = bar_frame(net.bar(1).axis.start, net.bar(1).axis.end)
    axis = sagged_axis(model)
    key = lambda ap: (ap.offset.tobytes(), ap.rotvec.tobytes())  # noqa: E731
    kept = {key(ap) for ap in deformed}
    assert kept < {key(ap) for ap in design}         # a strict subset: nothing new, some dropped
    gaps = {key(ap): approach_gap(ap, T_final, axis, req.insertion_length) for ap in design}
    # every approach kept keeps the clearance to bar 0 where its FEA puts it (to the sampler's 9 samples
    # and grid insertion start: 0.05 mm)
    assert min(gaps[k] for k in kept) >= m - 5e-5
    # at the design pose some of those would have broken it: they are exactly the ones dropped (up to how
    # much the grown body overstates the sag there: its growth, 0.5 mm, rounded up to 0.05 mm)
    dropped = [g for k, g in gaps.items() if k not in kept]
    assert sum(g < m for g in dropped) >= 5
    assert max(dropped) < m + poses[0].grow + 1e-4
    assert all(k not in kept for k, g in gaps.items() if g < m - 5e-5)
    # the kept ones keep their design order
    order = [key(ap) for ap in design if key(ap) in kept]
    assert order == [key(ap) for ap in deformed] and [ap.index for ap in deformed] == list(range(len(deformed)))


def test_design_poses_sample_as_before_and_the_filter_is_cached_per_pose():
    net = network()
    model = StructuralModel.from_network(net)
    req = PlanRequest()
    samplers = Samplers(net, req, load_cell("abb_irb4600_40_255_track").tool)
    plain = sample_approaches(net, 1, {0}, req.approach_distance, min_clearance=req.clearance * (1 + PLANNER_MARGIN),
                              insertion_length=req.insertion_length)
    design = samplers.approaches(1, {0})
    assert [(a.offset.tobytes(), a.rotvec.tobytes()) for a in design] == \
        [(a.offset.tobytes(), a.rotvec.tobytes()) for a in plain]
    # no built neighbour posed (nothing built, or the poses of other bars only): the design candidates
    assert samplers.approaches(1, set(), {0: None}) is samplers.approaches(1, set())
    poses = DeformedPoses(model, net)(frozenset({0}))
    first = samplers.approaches(1, {0}, poses)
    assert samplers.approaches(1, {0}, dict(poses)) is first       # same poses: a hit
    assert (samplers.approach_queries, samplers.approach_rankings) == (5, 3)
    # the same bar standing elsewhere is sampled afresh: a different cache entry
    lifted = DeformedPoses(StructuralModel.from_network(net), net)(frozenset({0}))[0]
    from dataclasses import replace
    moved = replace(lifted, start=lifted.start + [0, 0, 0.002], end=lifted.end + [0, 0, 0.002], memo={})
    assert samplers.approaches(1, {0}, {0: moved}) is not first


def test_a_bar_pinned_under_a_sag_deeper_than_its_insertion_is_refused_before_any_ik():
    """Bar 0 sags 15 mm: at the insertion start (10 mm of travel from its final pose) bar 1 is still inside
    the sagged bar 0 whichever way it comes, so no approach is left; at the design pose it goes straight down."""
    net = network(0.015)
    model = StructuralModel.from_network(net)
    assert -model.deformed([0]).displacement(0, net.bar(0).axis.end)[2] == pytest.approx(0.015, rel=1e-9)
    cell = load_cell("abb_irb4600_40_255_track")
    with MotionPlanner(cell, net, PlanRequest(deformed_collision=False), structure=model) as mp:
        ep = mp.plan_element(1, frozenset({0}))
        assert ep is not None, mp.failure_reason(1)
        (place,) = [a for a in ep.actions if a.template == "place" and a.parameters.get("phase") == "approach"]
        assert np.allclose(place.parameters["offset"], [0, 0, -0.07]) and np.allclose(place.parameters["rotation_vector"], 0)
    with MotionPlanner(cell, net, PlanRequest(deformed_collision=True), structure=model) as mp:
        assert mp.plan_element(1, frozenset({0})) is None
        assert "no place-approach path" in mp.failure_reason(1) and "sag puts them" in mp.failure_reason(1)
        assert mp.stats.ik_calls == 0
