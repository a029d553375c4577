"""What runs on a Dask worker: plan one job and hand the plan back as text.

Workers never write into the output folder (they may not share the client's file system);
the client writes each plan atomically when its result arrives, so a worker that dies
mid-task leaves nothing half-written.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Optional, Union

from ..model import BarNetwork, PlanRequest, RobotCell

# One plan at a time per worker process: the motion planner's PyBullet and OMPL state is
# per process, so a worker started with several threads still plans one design at a time.
_PROCESS_LOCK = threading.Lock()
STOP_POLL_S = 0.5  # how often a running plan asks the scheduler whether it should stop


class WorkerVersionMismatch(Exception):
    """A worker's barcli is not the client's: its plans could differ, so the batch stops at once."""


@dataclass
class Job:
    """One plan to make: the design and cell documents (not paths: workers may be other machines)."""

    name: str
    design: BarNetwork
    cell: Union[str, RobotCell]  # a catalog name is resolved on the worker, a cell file is sent loaded
    request: PlanRequest
    design_name: str
    cell_name: str
    parameters: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)  # merged into plan.meta (portfolio member)
    hashes: tuple = ()  # (design, cell, request) content hashes as api.plan stamps them; --resume compares


def worker_version() -> str:
    """The barcli version this worker imports (the client compares it with its own)."""
    from .. import __version__

    return __version__


# the planner's modules (PyBullet, OMPL, the FEA): imported by warm_up, and by the embedded cluster's
# fork server before it forks the worker processes (barcli.batch.cluster)
WARM_MODULES = ("barcli.api", "barcli.fea", "barcli.motion", "barcli.search.planner", "barcli.export.timing",
                "barcli.batch.tasks")


def warm_up() -> str:
    """Import the planner's modules once, before the first task is timed; returns this worker's barcli version."""
    import importlib

    for name in WARM_MODULES:
        importlib.import_module(name)
    return worker_version()


class StopFlag:
    """``should_stop`` for api.plan: true once the batch's Dask Event is set (polled every STOP_POLL_S s)."""

    def __init__(self, event_name: Optional[str]) -> None:
        self.event = None
        self.last = 0.0
        self.stopped = False
        if event_name:
            from distributed import Event

            self.event = Event(event_name)

    def __call__(self) -> bool:
        if self.stopped or self.event is None:
            return self.stopped
        now = time.monotonic()
        if now - self.last >= STOP_POLL_S:
            self.last = now
            try:
                self.stopped = bool(self.event.is_set())
            except Exception:  # noqa: BLE001 - scheduler gone: nobody waits for this plan any more
                self.stopped = True
        return self.stopped


def zero_wall_clock(plan) -> None:
    """--reproducible: the wall-clock figures are the only bytes that differ between runs."""
    plan.statistics.wall_time = 0.0
    plan.statistics.time_in = {k: 0.0 for k in plan.statistics.time_in}


def plan_job(job: Job, client_version: str, stop_event: Optional[str] = None,
             reproducible: bool = False) -> dict[str, Any]:
    """Plan ``job`` on this worker; returns the plan JSON text and where/how long it took.

    A design barcli refuses (invalid, impossible) comes back as ``status: failed`` with the
    one-line reason; only a version mismatch raises, so the client stops the whole batch.
    """
    from .. import __version__, api
    from ..errors import BarcliError
    from ..model import dumps_document

    if __version__ != client_version:
        raise WorkerVersionMismatch(f"this worker runs barcli {__version__}, the client barcli {client_version}")
    try:
        from distributed import get_worker

        worker = get_worker().address
    except Exception:  # noqa: BLE001 - called outside a worker (tests, sequential runs)
        worker = ""
    should_stop = StopFlag(stop_event)
    with _PROCESS_LOCK:
        t0 = time.perf_counter()
        try:
            plan = api.plan(job.design, job.cell, job.request, should_stop=should_stop,
                            design_name=job.design_name, cell_name=job.cell_name)
        except BarcliError as e:
            findings = getattr(e, "findings", None)
            why = f"invalid design: {findings[0].line()}" if findings else str(e)
            return {"name": job.name, "status": "failed", "failure_reason": why,
                    "plan": None, "worker": worker, "planning_time": time.perf_counter() - t0}
        elapsed = time.perf_counter() - t0
    if job.meta:
        plan.meta = {**plan.meta, **job.meta}
    if reproducible:
        zero_wall_clock(plan)
    return {"name": job.name, "status": plan.status, "failure_reason": plan.report.reason if plan.report else "",
            "plan": dumps_document(plan), "worker": worker, "planning_time": elapsed}
