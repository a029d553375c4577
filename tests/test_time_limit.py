"""The request's time limit bounds the whole plan: the search and the transit/transfer planning after it."""

from __future__ import annotations

import time

from barcli import api
from barcli.examples import tet_chain_arch
from barcli.model import PlanRequest
from barcli.search import planner

CELL = "abb_irb4600_40_255_track"


def test_a_time_limit_that_runs_out_during_connection_planning_is_reported_as_the_search_reports_it(monkeypatch):
    """The limit runs out the moment the motions are joined (the planner's clock jumps past it when the
    motion phase starts, the search's own clock is untouched): a failed plan with the search's time-limit
    report, the search's full sequence as the deepest one, and no step."""
    design = tet_chain_arch(n_tets=1, span=0.5, width=0.12, name="arch_a")
    request = PlanRequest(time_limit=600.0)
    free = api.plan(design, CELL, request)
    assert free.status == "solved" and free.steps

    motion_started: list[float] = []

    def progress(p) -> None:
        if p.phase == "motion" and not motion_started:
            motion_started.append(p.elapsed)

    monkeypatch.setattr(planner, "clock", lambda: time.perf_counter() + (1e6 if motion_started else 0.0))
    late = api.plan(design, CELL, request, progress=progress)
    assert motion_started, "the search never reached the motion phase"
    assert late.status == "failed" and late.steps == []
    assert late.report.reason == "time limit reached before a plan was found"
    # the search had finished (same sequence, as many states) before the connections were stopped
    assert late.sequence == free.sequence
    assert late.statistics.states_expanded == free.statistics.states_expanded
    assert late.statistics.motion_queries < free.statistics.motion_queries

