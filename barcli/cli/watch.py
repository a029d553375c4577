"""``barcli watch DESIGN.json --cell CELL -o PLAN.json``: live feasibility feedback while designing.

Polls the design file (the Grasshopper export rewrites it); on every change re-runs validation and
the fast ``--no-motion`` plan and writes the Plan atomically, so the Plan Import component (with
its file-watch toggle) shows feasibility while the designer edits. An invalid design gives a Plan
with ``status: failed`` and the validation errors as its report.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

from ..errors import BarcliError
from .argtypes import OutputPath, positive_seconds, whole_number


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("watch", help="re-plan (no motion) whenever the design file changes",
                       description="Watch a design file and write a fast --no-motion plan after every change.")
    p.add_argument("design", metavar="DESIGN.json", help="BarNetwork document to watch")
    p.add_argument("--cell", required=True, metavar="CELL.json|NAME", help="robot cell file or catalog name")
    p.add_argument("-o", "--output", action=OutputPath, required=True, metavar="PLAN.json",
                   help="Plan rewritten after every change")
    p.add_argument("--request", metavar="REQUEST.json", help="PlanRequest document (motion is always off)")
    p.add_argument("--interval", type=positive_seconds, default=0.25, metavar="S", help="polling interval, seconds")
    p.add_argument("--max-runs", type=whole_number("a whole number", minimum=0), default=0, metavar="N",
                   help="stop after N plans (0: run until Ctrl-C)")
    p.add_argument("--time-limit", type=positive_seconds, default=30.0, metavar="S", help="per re-plan, seconds")
    p.set_defaults(func=run)


def _fingerprint(path: Path) -> bytes | None:
    try:
        return hashlib.sha256(path.read_bytes()).digest()
    except OSError:
        return None


def replan_once(design: Path, cell, request_path: str | None, output: Path, time_limit: float,
                cell_ref: str = "") -> str:
    """Validate + no-motion plan of the design as it is now; writes ``output``; returns a status line.

    ``cell_ref``: the ``--cell`` argument, recorded in the plan (``barcli.api.cell_reference``)."""
    from ..model import FailureReport, Plan, load_document, save_document
    from ..validate import validate_network
    from .. import api

    t0 = time.perf_counter()
    try:
        network = load_document(design, "BarNetwork")
        errors = [f for f in validate_network(network) if f.severity == "error"]
        if errors:
            raise BarcliError("; ".join(f"{f.path}: {f.message}" for f in errors[:5]))
        # no request file: the design's process, else the request's default
        req = load_document(request_path, "PlanRequest") if request_path else api.load_request(None, network)
        req = req.model_copy(update={"motion": False, "time_limit": time_limit})
        plan = api.plan(network, cell, req, design_name=api.plan_reference(design, output),
                        cell_name=api.cell_reference(cell_ref, output) if cell_ref else cell.name)
    except BarcliError as e:
        plan = Plan(status="failed", design=api.plan_reference(design, output),
                    cell=api.cell_reference(cell_ref, output) if cell_ref else cell.name,
                    report=FailureReport(reason=f"design invalid: {e}"))
    save_document(plan, output)
    worst = max((s.max_deformation or 0.0) for s in plan.steps) if plan.steps else 0.0
    detail = f"worst deformation {worst * 1e3:.2f} mm" if plan.status == "solved" else (plan.report.reason
                                                                                         if plan.report else "")
    return f"{time.strftime('%H:%M:%S')} {plan.status}: {detail} ({time.perf_counter() - t0:.2f} s) -> {output}"


def run(args: argparse.Namespace) -> int:
    from ..robot import load_cell

    design, output = Path(args.design), Path(args.output)
    cell = load_cell(args.cell)
    if not design.exists():
        raise BarcliError("no such file", where=str(design))
    last = None
    runs = 0
    print(f"watching {design} (Ctrl-C to stop)", file=sys.stderr, flush=True)
    try:
        while True:
            fp = _fingerprint(design)
            if fp is not None and fp != last:
                last = fp
                print(replan_once(design, cell, args.request, output, args.time_limit, args.cell), flush=True)
                runs += 1
                if args.max_runs and runs >= args.max_runs:
                    return 0
            time.sleep(args.interval)
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
        return 0
