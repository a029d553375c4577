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
