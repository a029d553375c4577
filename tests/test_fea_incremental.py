"""One-bar additions from one factorisation (barcli.fea.incremental) against full solves, and the
stiffplan sequence they speed up against the sequence of full solves of every candidate."""

from __future__ import annotations

import numpy as np
import pytest

from barcli.examples import synthetic_extrusion
from barcli.fea import StructuralModel
from barcli.fea.incremental import REFRESH, Additions
from barcli.importers.benchmark import case_names, load_case
from barcli.search.heuristics import stiffness_sequence
from barcli.search.structure import StructureChecker

# relative difference of an estimate from StructuralModel.analyze's max displacement: both solve the
# same reduced system, rounded differently (measured: <= 1e-12 on the extrusion frames, <= 1.1e-6 on
# SP_column and 2e-8 on the other arches, whose stiffness matrices have condition numbers of 1e12)
TOL_EXTRUSION = 1e-10
TOL_ASSEMBLY = 1e-5


def _frontier(net, built: set, todo: set) -> list[int]:
    nb, gr = net.neighbours(), net.grounded_bar_ids()
    return sorted(e for e in todo if e in gr or nb[e] & built) or sorted(todo)


def _compare_along(net, model: StructuralModel, seq: list[int], tol: float) -> tuple[int, int, float]:
    """Estimates of every frontier addition along ``seq`` against ``analyze`` of that structure:
    (candidates estimated, candidates left undecided, largest relative difference)."""
    built: set = set()
    todo = set(seq)
    worst, done, undecided = 0.0, 0, 0
    for e_next in seq:
        frontier = _frontier(net, built, todo)
        est = model.additions(built, frontier)
        assert set(est) == set(frontier)
        for e in frontier:
            r = model.analyze(sorted(built | {e}))
            if est[e] is None:
                undecided += 1
                continue
            done += 1
            assert r.feasible, f"estimated a feasible addition of {e} to {sorted(built)}, analyze: {r.reason}"
            rel = abs(est[e] - r.max_displacement) / r.max_displacement
            worst = max(worst, rel)
            assert rel <= tol, (e, est[e], r.max_displacement)
        built.add(e_next)
        todo.discard(e_next)
    return done, undecided, worst


@pytest.mark.parametrize("case,tol", [("SP_arch", TOL_ASSEMBLY), ("SP_column", TOL_ASSEMBLY),
                                      ("topopt-101_tiny", TOL_EXTRUSION)])
def test_estimates_agree_with_full_solves_on_benchmark_designs(shared_cases, case, tol):
    net = load_case(shared_cases, case).network
    model = StructuralModel.from_network(net)
    seq = stiffness_sequence(net, StructureChecker(model, 1.0).stiffness_only)
    done, undecided, worst = _compare_along(net, model, seq, tol)
    # the estimate decides nearly every addition (undecided: near-mechanisms, handed to analyze)
    assert done > 0.95 * (done + undecided)
    # the state is updated from step to step and factored afresh every REFRESH steps (from an empty start)
    assert model._additions.factorisations == (len(seq) - 1) // REFRESH


def test_estimates_agree_with_full_solves_on_a_frame_with_condensed_nodes():
    net = synthetic_extrusion("shell", 100)
    model = StructuralModel.from_network(net)
    assert len(model.cond.m_nodes) > 0                      # condensed nodes whose variants change
    seq = [b.id for b in net.bars]                          # the generator's build order, printable
    done, undecided, worst = _compare_along(net, model, seq, TOL_EXTRUSION)
    assert done > 0.95 * (done + undecided)


def test_updated_state_agrees_with_a_fresh_factorisation():
    """After REFRESH - 1 updates (no factorisation), the estimates equal those of a fresh model."""
    net = synthetic_extrusion("tower", 100)
    seq = [b.id for b in net.bars]
    model = StructuralModel.from_network(net)
    built: set = set()
    todo = set(seq)
    for e in seq[:REFRESH]:
        est = model.additions(built, _frontier(net, built, todo))
        built.add(e)
        todo.discard(e)
    frontier = _frontier(net, built, todo)
    updated = model.additions(built, frontier)
    assert model._additions.factorisations == 1
    fresh = Additions(StructuralModel.from_network(net)).max_displacements(built, frontier)
    assert fresh.keys() == updated.keys()
    for e in frontier:
        assert updated[e] == pytest.approx(fresh[e], rel=1e-11, abs=0.0)
    assert est  # the last step's estimates were made


def test_floating_and_built_candidates():
    net = synthetic_extrusion("tower", 100)
    model = StructuralModel.from_network(net)
    grounded = sorted(net.grounded_bar_ids())
    base = {grounded[0]}
    far = max(net.bar_ids, key=lambda b: net.bar(b).axis.midpoint[2])   # the top: joined to nothing built
    est = model.additions(base, [far])
    assert est == {far: None}
    assert not model.analyze(sorted(base | {far})).feasible
    with pytest.raises(ValueError):
        model.additions(base, [grounded[0]])


def test_estimates_on_the_superlu_backend():
    net = synthetic_extrusion("tower", 100)
    model = StructuralModel.from_network(net, backend="superlu")
    seq = [b.id for b in net.bars][:40]
    done, undecided, worst = _compare_along(net, model, seq, TOL_EXTRUSION)
    assert done > 0


def _sequences(net):
    full = StructureChecker(StructuralModel.from_network(net), 1.0)
    fast = StructureChecker(StructuralModel.from_network(net), 1.0)
    a = stiffness_sequence(net, full.stiffness_only)
    b = stiffness_sequence(net, fast.stiffness_only, additions=fast.additions)
    return a, b, full, fast


def test_stiffplan_sequence_is_the_full_solves_one_on_every_benchmark_case(shared_cases):
    """Bit for bit the same choice at every step (mirror images within 1e-12 and exact ties
    included), with far fewer full solves; every prefix is in the structure cache for the search."""
    names = case_names(shared_cases)
    assert len(names) >= 15
    for name in names:
        net = load_case(shared_cases, name).network
        a, b, full, fast = _sequences(net)
        assert a == b, name
        assert fast.checks <= full.checks, name
        for k in range(1, len(b) + 1):
            assert frozenset(b[:k]) in fast.cache, (name, k)
        if len(b) >= 60:
            assert fast.checks < 0.2 * full.checks, (name, fast.checks, full.checks)


@pytest.mark.parametrize("kind", ["tower", "shell", "lattice"])
def test_stiffplan_sequence_is_the_full_solves_one_on_synthetic_frames(kind):
    net = synthetic_extrusion(kind, 100)
    a, b, full, fast = _sequences(net)
    assert a == b
    assert fast.checks < 0.2 * full.checks


def test_every_blas_library_runs_one_thread_during_the_estimates(fresh_python) -> None:
    """The estimates' dense algebra runs on one BLAS thread (a second made them 2.5-3x slower on the
    shared 2-core machine): every BLAS library the estimates use, numpy's and scipy.linalg's own, is
    limited, even in a process where nothing loaded scipy.linalg before (a fresh interpreter that has
    imported only the FEA, as ``barcli plan`` does since validation needs no scipy)."""
    code = (
        "import sys\n"
        "from barcli.fea.incremental import _one_blas_thread\n"
        "assert 'scipy.linalg' not in sys.modules\n"
        "from threadpoolctl import threadpool_info\n"
        "with _one_blas_thread():\n"
        "    import scipy.linalg\n"
        "    libs = [(i['filepath'].rsplit('/', 1)[-1], i['num_threads']) for i in threadpool_info() "
        "if i['user_api'] == 'blas']\n"
        "print(libs)\n"
    )
    libs = eval(fresh_python(code).strip().splitlines()[-1])  # noqa: S307 - our own subprocess's list
    assert len(libs) >= 2 and all(n == 1 for _, n in libs), libs
