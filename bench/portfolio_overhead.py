"""The fixed cost of a portfolio race (``barcli plan --workers N``): cluster start, race, shut-down.

    python bench/portfolio_overhead.py [--case 1_exp_tets] [--workers 2] [--repeat 3] [--cases-dir bench/cases]

On a tiny case the plan itself takes a moment, so what ``plan_portfolio`` spends beyond the
winner's own planning time is the fixed cost of the cluster: starting it and checking its
workers (``connect`` up to the yield), racing the members, and shutting it down once the
winner is known (``connect``'s exit). Prints each phase, the whole ``plan_portfolio`` call,
and the default configuration planned alone in this process, with the machine's load.
After each run it checks that no worker process of the cluster is left alive.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path


def load() -> str:
    return f"load average {os.getloadavg()[0]:.1f} (1 min) on {os.cpu_count()} cores"


def children() -> set[int]:
    """Pids of this process's live children (the cluster's worker processes), from /proc."""
    me = str(os.getpid())
    out = set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    parts = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if parts[1] == me and parts[0] != "Z":
                with open(f"/proc/{d}/cmdline", "rb") as f:
                    cmd = f.read()
                if b"resource_tracker" not in cmd:  # multiprocessing's own helper, started once per process
                    out.add(int(d))
    return out


def main() -> int:
    from barcli import api
    from barcli.batch import plan_portfolio
    from barcli.batch.cluster import connect
    from barcli.batch.tasks import Job, warm_up
    from barcli.importers.benchmark import load_case
    from barcli.model import PlanRequest

    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="1_exp_tets")
    ap.add_argument("--cases-dir", type=Path, default=here / "cases")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=60.0)
    args = ap.parse_args()

    warm_up()
    case = load_case(args.cases_dir, args.case)
    req = PlanRequest(process=case.process, tolerance=case.tolerance, time_limit=args.time_limit)
    job = Job(name=args.case, design=case.network, cell=case.cell, request=req, design_name=args.case,
              cell_name=case.cell)
    print(f"portfolio 'default' on {args.workers} workers, case {args.case} ({len(case.network.bars)} bars); "
          f"{load()} at start")
    t0 = time.perf_counter()
    alone = api.plan(case.network, api.load_cell(case.cell), req, design_name=args.case, cell_name=case.cell)
    print(f"  stiffplan alone in this process: {time.perf_counter() - t0:.2f} s ({alone.status})")
    print("| run | start + check (s) | race (s) | shut-down (s) | phases total (s) | plan_portfolio (s) | winner "
          "planning (s) | left alive |")
    print("|---|---|---|---|---|---|---|---|")
    before = children()
    for r in range(args.repeat):
        t0 = time.perf_counter()
        cm = connect(args.workers)
        c = cm.__enter__()
        t1 = time.perf_counter()
        try:
            plan, winner, rows = plan_portfolio(job, "default", client=c)
        finally:
            t2 = time.perf_counter()
            cm.__exit__(None, None, None)
            t3 = time.perf_counter()
        left1 = children() - before
        t4 = time.perf_counter()
        plan, winner, rows = plan_portfolio(job, "default", workers=args.workers)
        t5 = time.perf_counter()
        left2 = children() - before
        won = next(x for x in rows if x["member"] == winner)
        print(f"| {r + 1} | {t1 - t0:.2f} | {t2 - t1:.2f} | {t3 - t2:.2f} | {t3 - t0:.2f} | {t5 - t4:.2f} | "
              f"{winner} {won.get('planning_time') or 0:.2f} | {len(left1) + len(left2)} |", flush=True)
    print(f"({load()} at the end)")
    return 0


if __name__ == "__main__":  # Dask spawns its workers: they re-import this module
    raise SystemExit(main())
