"""Caches and vectorised kernels that keep the per-element cost flat in structure size (issue 14), each
against the plain computation it replaces: same values, so same plans."""

from __future__ import annotations

import numpy as np
import pytest

from barcli.examples import synthetic_extrusion
from barcli.motion.extrude import OrientationSampler, sample_orientations
from barcli.robot import load_cell
from barcli.search.planner import near_elements


def _brute_near(net, distance: float) -> dict[int, frozenset]:
    """All pairs of 9 samples per axis, in plain Python: the relation near_elements documents."""
    ends = net.endpoints()
    t = np.linspace(0.0, 1.0, 9)
    S = [[e[0] * (1 - x) + e[1] * x for x in t] for e in ends]
    spacing = max(float(np.linalg.norm(e[1] - e[0])) for e in ends) / 8
    ids = net.bar_ids
    out = {i: set() for i in ids}
    for a in range(len(ids)):
        for b in range(a + 1, len(ids)):
            if min(float(np.linalg.norm(p - q)) for p in S[a] for q in S[b]) <= distance + spacing:
                out[ids[a]].add(ids[b])
                out[ids[b]].add(ids[a])
    return {i: frozenset(v) for i, v in out.items()}


@pytest.mark.parametrize("distance", [0.02, 0.06])
def test_near_elements_is_the_sample_pair_relation(distance: float) -> None:
    net = synthetic_extrusion("tower", 100)
    got = near_elements(net, distance)
    assert got == _brute_near(net, distance)
    assert 0 < sum(map(len, got.values())) < len(got) * (len(got) - 1)  # neither empty nor everything


@pytest.mark.parametrize("kind", ["tower", "lattice", "shell"])
def test_orientation_sampler_gives_the_orientations_of_sample_orientations(kind: str) -> None:
    net = synthetic_extrusion(kind, 100)
    cell = load_cell("abb_irb120_3_58/extruder")
    sampler = OrientationSampler(net, cell.tool, cell.floor_z)
    rng = np.random.default_rng(1)
    ids = net.bar_ids
    for _ in range(25):
        e = int(rng.choice(ids))
        built = frozenset(int(x) for x in rng.choice(ids, size=int(rng.integers(0, len(ids))), replace=False))
        want = sample_orientations(net, e, built, cell.tool, cell.floor_z)
        got = sampler.sample(e, built)
        assert [(o.index, o.yaw, tuple(o.away)) for o in got] == [(o.index, o.yaw, tuple(o.away)) for o in want]
    # and with everything built the ranking really depends on the structure (not all axes clear)
    full = sampler.sample(ids[0], frozenset(ids))
    empty = sampler.sample(ids[0], frozenset())
    assert [tuple(o.away) for o in full] != [tuple(o.away) for o in empty]


def test_approach_waypoints_are_split_poses_computed_once() -> None:
    """Samplers.approach_waypoints: the place-approach waypoints of ApproachPath.split_poses (the same
    poses for a copy of the path), computed once per path and final pose; the insertion starts where
    the bar's ends have at most insertion_length (m) of straight-line travel left."""
    from pathlib import Path

    from barcli import api
    from barcli.model import PlanRequest, bar_frame
    from barcli.motion.approach import ApproachPath
    from barcli.motion.samplers import Samplers

    net = api.load_design(Path(__file__).resolve().parents[1] / "examples" / "tet_arch.json")
    req = PlanRequest()
    cell = load_cell("abb_irb4600_40_255_track")
    s = Samplers(net, req, cell.tool)
    e = net.bars[-1].id
    bar = net.bar(e)
    T_final = bar_frame(bar.axis.start, bar.axis.end)
    half, L = 0.5 * bar.axis.length, req.insertion_length
    paths = s.approaches(e, frozenset(net.bar_ids) - {e})
    assert any(float(np.linalg.norm(p.rotvec)) > 0 for p in paths)
    for p in paths[:6]:
        got = s.approach_waypoints(p, T_final, half, L, 0.01, np.radians(5.0))
        assert s.approach_waypoints(p, T_final, half, L, 0.01, np.radians(5.0)) is got
        copy = ApproachPath(p.index, p.offset.copy(), p.rotvec.copy())
        want = copy.split_poses(T_final, half, L, 0.01, np.radians(5.0))
        assert all(np.array_equal(a, b) for a, b in zip(got[0] + got[1], want[0] + want[1]))
        assert len(got[0]) == len(want[0]) and len(got[1]) == len(want[1])
        P = got[1][0]  # the insertion start: each end moves back to its final place rigidly
        ends = [np.array([-half, 0.0, 0.0]), np.array([half, 0.0, 0.0])]
        travel = max(float(np.linalg.norm(P[:3, :3] @ x + P[:3, 3] - (T_final[:3, :3] @ x + T_final[:3, 3])))
                     for x in ends)
        assert travel <= L + 1e-9
        if len(got[0]) > 1:  # the approach's last waypoint before it had more than insertion_length left
            Q = got[0][-2]
            assert max(float(np.linalg.norm(Q[:3, :3] @ x + Q[:3, 3] - (T_final[:3, :3] @ x + T_final[:3, 3])))
                       for x in ends) > L - 1e-9
        assert np.allclose(got[1][-1], T_final, atol=1e-12)
